"""Real robot maps at building scale (issue 16 §4): each stage against its target.

Two maps rendered here, reproducibly, by ``tools/render_floor_plan.py`` (aisles and racks or
buildings and walkways, with single-cell speckle, ragged walls and unknown space outside the
scan) into a temporary folder, each with a scenario file (``occupancy:`` the grid, a start
and a goal):

- ``warehouse``: 1006 x 1674 px at 3 cm (Nav2's warehouse size), seed 16, from the loading
  area up an aisle to the office (a route of about 55 m);
- ``campus``: 2000 x 2000 px at 5 cm (100 x 100 m, the map size of Nav2's planner
  benchmark), from building b00 through two walkways to building b12 (a route of about
  120 m). Seed 19, not the renderer's default 16: at seed 16 two specks in b00's 2.4 m cross
  corridor leave no passage of the 0.99 m the narrowest domain needs (a speck in a 2.4 m
  corridor leaves either side wide enough, two a metre apart across it do not), and no
  route exists. :func:`passable` checks the seed's map before it is timed: a map where the
  route cannot exist would time a failure, not the placer.

Stages, and how each is timed. Every stage is judged on CPU seconds: the machine is shared,
and other users' load stretches the wall time (also printed), not the CPU time.

- ``load``: in this process, ``load_map`` of the scenario (the YAML and the image read, the
  grid classified) and the first distance query, which builds the distance lattice (the
  field every command asks); the compiled kernels are loaded before, on the bundled office.
- ``place``, ``simulate``, ``check-domains``: the command a user runs, ``python -m
  ballbotnav ...`` as a subprocess from this checkout, once (the command's CPU seconds, its
  start-up included; an empty result cache each, as for a new map): ``place --samples 0``,
  ``place`` with its default verification, ``simulate --no-plots`` of the placed run and
  ``check-domains --samples auto``. Before
  them each command runs once, untimed, on the bundled office (:func:`warm_up`): the first
  run after an install compiles the kernels into numba's cache, a minute for ``simulate``.
- ``collision step``: the compiled per-step obstacle test of ``simulate``
  (:func:`~ballbotnav.geometry.obstacle_kernels.distances`, what the loop calls) on 10^5 points
  of the paper map with 10 and with 10 000 square obstacles added beyond its route (its
  bounds widened to hold them); best of three; the ratio is the target (1 at best). Then one
  whole ``simulate`` of the paper placement on both maps, in this process (building the
  index of 10 000 obstacles and screening against them is done once a run, and grows).
- the bundled polygon maps: ``place --samples 0`` of the paper map in this process (best of
  three; 0.2-0.3 s a bundled map before the grids, issue 16, since when issue 17 tries
  alternative routes), and ``plan`` and ``simulate --no-plots`` of the paper scenario as
  commands from this checkout and from ``--before`` (default 1108c65, the commit before the
  one obstacle field), in the same run.

Every time is also given as a ratio to the baseline, measured first in the same process: one
``plan`` of the bundled paper scenario (the least CPU time of five), as in ``bench_place.py``.

Run: ``python benchmarks/bench_real.py [--skip-slow]`` (``--skip-slow`` leaves out the
verified ``place`` and ``check-domains``, several minutes between them). ``check-domains``
runs on the warehouse only, where the issue sets its target; the verified ``place`` on both
(the issue's campus target, "a 100 m route placed in < 60 s", is judged on ``place --samples
0``; the verified one is printed without a target).
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import render_floor_plan as rfp  # noqa: E402

from ballbotnav.execution.scenario import Scenario  # noqa: E402
from ballbotnav.execution.simulation import simulate  # noqa: E402
from ballbotnav.geometry.obstacle_kernels import ObstacleKernel, distances  # noqa: E402
from ballbotnav.geometry.obstacles import moving_kernel  # noqa: E402
from ballbotnav.io.files import data_path  # noqa: E402
from ballbotnav.io.maps import load_map  # noqa: E402
from ballbotnav.io.policies import load_policies  # noqa: E402
from ballbotnav.io.scenario import load_world  # noqa: E402
from ballbotnav.placement.placer import place  # noqa: E402
from ballbotnav.planning.plan import plan_navigation  # noqa: E402

MAPS = {
    # name: (plan, seed, start, goal)
    "warehouse": (rfp.warehouse, 16, (15.5, 4.5), (6.0, 48.0)),
    "campus": (rfp.campus, 19, (12.0, 24.0), (83.0, 66.0)),
}
NARROWEST = 0.99
"""The passage the narrowest domain needs, wall to wall [m] (place's message says so)."""

KERNEL_POINTS = 100_000
ROWS: list[tuple[str, str, str, str]] = []


def timed(fn: Callable[[], Any], repeat: int = 1) -> tuple[float, float, Any]:
    """Wall and CPU seconds of the call of least CPU time of ``repeat``, and its result."""
    best, result = (float("inf"), float("inf")), None
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        result = fn()
        best = min(best, (time.process_time() - c0, time.perf_counter() - w0))
    return best[1], best[0], result


def command(*args: str, root: Path = ROOT) -> tuple[float, float, subprocess.CompletedProcess[str]]:
    """``python -m ballbotnav ARGS`` from the checkout ``root``: wall and CPU seconds, the
    result."""
    # An empty result cache for each command: what a new map costs (check-domains and
    # place's verification would otherwise read each other's results).
    cache = tempfile.mkdtemp(prefix="bench-real-cache-")
    env = {**os.environ, "PYTHONPATH": str(root), "XDG_CACHE_HOME": cache}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "ballbotnav", *args], env=env, capture_output=True, text=True
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    shutil.rmtree(cache, ignore_errors=True)
    last = (done.stdout.strip() or done.stderr.strip()).splitlines()
    print(f"  $ ballbotnav {' '.join(args)}\n    exit {done.returncode}: {last[0] if last else ''}")
    if done.returncode != 0:
        print("    " + done.stderr.strip().replace("\n", "\n    "))
    return wall, cpu, done


def row(stage: str, wall: float, cpu: float, target: float | None, baseline: float) -> None:
    """A row of the table: judged on CPU seconds (the machine is shared: other users' load
    stretches the wall time, not the CPU time), the ratio CPU to the baseline's CPU."""
    verdict = (
        "" if target is None else f"< {target:g} s " + ("pass" if cpu < target else "**miss**")
    )
    ROWS.append((stage, f"CPU {cpu:.2f} s (wall {wall:.2f} s)", verdict, f"{cpu / baseline:.0f}"))


def passable(grid_yaml: Path, start: tuple[float, float], goal: tuple[float, float]) -> bool:
    """Whether the free cells whose centres lie at least half the narrowest passage (and half
    a cell, the distance from a cell's centre to its edge) from every blocked cell join the
    start to the goal: a check of the map on its pixels, independent of the placer."""
    from ballbotnav.geometry.occupancy import Cell
    from ballbotnav.io.map_server import load_occupancy_grid

    grid = load_occupancy_grid(grid_yaml)
    clear = ndimage.distance_transform_edt(grid.cells == Cell.FREE) * grid.resolution
    labels, _ = ndimage.label(clear >= NARROWEST / 2 + grid.resolution / 2, np.ones((3, 3)))
    ends = [labels[grid.transform.cell_of(np.array(p))] for p in (start, goal)]
    return bool(ends[0] > 0 and ends[0] == ends[1])


def write_scenario(folder: Path, name: str) -> Path:
    """Render the map's grid and write its scenario file; returns the scenario's path."""
    plan, seed, start, goal = MAPS[name]
    rfp.write(plan(), folder / name, seed, None, False)
    scenario = folder / f"{name}-scenario.yaml"
    scenario.write_text(
        f"name: {name}\n"
        f"occupancy: {{map: {name}.yaml, unknown: obstacle}}\n"
        f"start: {{position: [{start[0]}, {start[1]}], velocity: [0, 0]}}\n"
        f"goal: {{position: [{goal[0]}, {goal[1]}], tolerance: 0.05}}\n"
    )
    return scenario


def load_stage(scenario: Path) -> tuple[float, float]:
    """load_map and the first distance query (the lattice), in this process: wall and CPU
    seconds."""

    def load() -> None:
        world = load_map(scenario)
        world.field.distance(np.array([world.start_position]))

    return timed(load)[:2]


def real_map(folder: Path, name: str, baseline: float, slow: bool, target_load: float) -> None:
    scenario = write_scenario(folder, name)
    _, _, start, goal = MAPS[name]
    size = "1006 x 1674 px, 3 cm" if name == "warehouse" else "2000 x 2000 px, 5 cm"
    ok = passable(folder / f"{name}.yaml", start, goal)
    print(f"{name} ({size}): a {NARROWEST} m passage joins start and goal on the pixels: {ok}")
    row(f"{name}: load ({size}, in-process)", *load_stage(scenario), target_load, baseline)
    policies = folder / f"{name}-policies.yaml"
    wall, cpu, done = command(
        "place", str(scenario), "-o", str(policies), "--samples", "0", "--force"
    )
    route = done.stdout.split(" along ")[1].split(";")[0] if " along " in done.stdout else "-"
    target_place = 20.0 if name == "warehouse" else 60.0
    row(f"{name}: place --samples 0 ({route})", wall, cpu, target_place, baseline)
    if done.returncode != 0:
        return
    if name == "warehouse":
        wall, cpu, _ = command("simulate", str(scenario), str(policies), "--no-plots", "-o",
                               str(folder / "run"))  # fmt: skip
        row(f"{name}: simulate --no-plots", wall, cpu, 10.0, baseline)
    if slow and name == "warehouse":
        wall, cpu, _ = command("check-domains", str(scenario), str(policies), "--samples",
                               "auto")  # fmt: skip
        row(f"{name}: check-domains --samples auto", wall, cpu, 120.0, baseline)
    if slow:
        verified = folder / f"{name}-verified-policies.yaml"
        wall, cpu, _ = command("place", str(scenario), "-o", str(verified), "--force")
        target = 60.0 if name == "warehouse" else None
        row(f"{name}: place (default verification)", wall, cpu, target, baseline)


def crowded_paper(folder: Path, count: int) -> Path:
    """The paper map with its bounds widened east to x = 112 and ``count`` 0.4 m squares on a
    jittered grid in x 20-110, beyond its route (which stays in x -2 to 12)."""
    rng = np.random.default_rng(count)
    columns = math.ceil(math.sqrt(count * 90 / 13))
    rows_ = math.ceil(count / columns)
    dx, dy = 90 / columns, 13 / rows_
    lines = []
    for k in range(count):
        i, j = divmod(k, rows_)
        x = 20 + (i + 0.5) * dx + rng.uniform(-0.2, 0.2) * dx
        y = -1.5 + (j + 0.5) * dy + rng.uniform(-0.2, 0.2) * dy
        s = 0.2 * min(dx, dy)
        square = ((x - s, y - s), (x + s, y - s), (x + s, y + s), (x - s, y + s))
        points = ", ".join(f"[{px:.3f}, {py:.3f}]" for px, py in square)
        lines.append(f"  - {{id: Q{k}, polygon: [{points}]}}")
    text = data_path("maps", "paper.yaml").read_text(encoding="utf-8")
    text = text.replace("bounds: [-2, -2, 12, 12]", "bounds: [-2, -2, 112, 12]")
    path = folder / f"paper-{count}.yaml"
    path.write_text(text.rstrip("\n") + "\n" + "\n".join(lines) + "\n")
    return path


def collision_step(folder: Path, baseline: float) -> None:
    policies = load_policies(data_path("maps", "paper-policies.yaml"))
    points = np.random.default_rng(0).uniform(-2.0, 12.0, size=(KERNEL_POINTS, 2))
    times = np.zeros(KERNEL_POINTS)
    out = np.empty(KERNEL_POINTS)
    per_step, whole = {}, {}
    for count in (10, 10_000):
        world, _, robot = load_world(str(crowded_paper(folder, count)))
        static = world.field.kernel(robot.body_radius + 0.5)
        kernel = ObstacleKernel(static, moving_kernel(()))
        distances(kernel, points[:10], times[:10], out[:10])  # compiled, loaded
        _, t, _ = timed(lambda k=kernel: distances(k, points, times, out), repeat=3)
        per_step[count] = t / KERNEL_POINTS
        _, whole[count], run = timed(lambda w=world, r=robot: simulate(Scenario(w, policies, r)))
        print(f"paper + {count} obstacles: simulate {run.outcome.name}")
    ratio = per_step[10_000] / per_step[10]
    ROWS.append((
        "collision step, 10 vs 10 000 obstacles (kernel)",
        f"{per_step[10] * 1e9:.0f} ns vs {per_step[10_000] * 1e9:.0f} ns a step",
        f"ratio {ratio:.2f} (same cost) " + ("pass" if ratio < 1.5 else "**miss**"),
        "-",
    ))  # fmt: skip
    ROWS.append((
        "whole simulate of paper, 10 vs 10 000 obstacles (in-process)",
        f"{whole[10]:.2f} s vs {whole[10_000]:.2f} s",
        f"ratio {whole[10_000] / whole[10]:.2f}",
        f"{whole[10] / baseline:.0f} / {whole[10_000] / baseline:.0f}",
    ))  # fmt: skip


def bundled(folder: Path, baseline: float, before: str) -> None:
    """The paper scenario: ``place`` in this process, and ``plan`` and ``simulate`` as
    commands from this checkout and from ``before``'s (a commit before the obstacle field),
    each run twice (the first compiles the kernels into that checkout's cache) and timed on
    the second."""
    world, _, robot = load_world(str(data_path("maps", "paper.yaml")))
    wall, cpu, _ = timed(lambda: place(world, robot, verify=None), repeat=3)
    row("paper: place --samples 0 (in-process)", wall, cpu, 0.3, baseline)
    old = folder / "before"
    old.mkdir()
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", before], capture_output=True, check=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(old)], input=archive, check=True)
    maps = ("maps/paper.yaml", "maps/paper-policies.yaml")
    for name in ("plan", "simulate"):
        times = {}
        for root in (ROOT, old):
            args = [name, *(str(root / m) for m in maps), "--no-plots", "-o", str(folder / name)]
            for _ in range(2):
                _, times[root], _ = command(*args, root=root)
        ratio = times[ROOT] / times[old]
        verdict = "pass" if ratio <= 1.1 else "**miss**"
        ROWS.append((
            f"paper: {name} --no-plots, now vs {before} (before the obstacle field)",
            f"CPU {times[ROOT]:.2f} s vs {times[old]:.2f} s",
            f"ratio {ratio:.2f} (<= 1.1 keeps the speed) {verdict}",
            f"{times[ROOT] / baseline:.0f} / {times[old] / baseline:.0f}",
        ))  # fmt: skip


def warm_up(folder: Path) -> None:
    """Run place, simulate and check-domains once on the bundled office grid, untimed: the
    first run after an install compiles the kernels into numba's cache (a minute for
    simulate's loop), which every later run loads."""
    office = str(data_path("maps", "office.yaml"))
    policies = str(folder / "office-policies.yaml")
    command("place", office, "--samples", "0", "--no-plots", "-o", policies)
    command("simulate", office, policies, "--no-plots", "-o", str(folder / "office"))
    command("check-domains", office, policies, "--samples", "2")


def main(slow: bool, before: str) -> None:
    paper = load_map(data_path("maps", "paper.yaml"))
    policies = load_policies(data_path("maps", "paper-policies.yaml"))
    _, baseline, _ = timed(lambda: plan_navigation(paper, policies), repeat=5)
    print(f"baseline: plan of the paper scenario, CPU {baseline * 1e3:.1f} ms (in-process)")
    office = load_map(data_path("maps", "office.yaml"))
    office.field.distance(np.array([office.start_position]))  # the compiled kernels loaded
    with tempfile.TemporaryDirectory(prefix="bench-real-") as tmp:
        folder = Path(tmp)
        warm_up(folder)
        real_map(folder, "warehouse", baseline, slow, 2.0)
        real_map(folder, "campus", baseline, slow, 3.0)
        collision_step(folder, baseline)
        bundled(folder, baseline, before)
    print()
    print("| stage | measured | target (on CPU) | CPU / baseline |")
    print("|---|---|---|---|")
    for stage, measured, target, ratio in ROWS:
        print(f"| {stage} | {measured} | {target} | {ratio} |")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--skip-slow", action="store_true", help="no verified place, no check-domains"
    )
    parser.add_argument(
        "--before", default="1108c65", help="the commit the paper's plan and simulate are timed at"
    )
    args = parser.parse_args()
    main(not args.skip_slow, args.before)

"""Scale of the discrete planner: generated maps with N = 10^3, 10^4, 10^5 policies.

Times loading and validating the policy file (block-style YAML, and the same document in
JSON), building the domains, collision filtering, building the prepares links (what the
planner builds) and the networkx graph (made on demand), A* (best of three), the whole load +
plan, and prints the 10^5 / 10^4 ratio of graph build (the links) + A*. Targets:
graph build + A* for 10^5 under 30 s, ratio at most 15 (issue 3); loading and validating 10^5
policies under 3 s, load + plan under 10 s end to end (issue 11).

Then the command a user runs: ``ballbotnav plan`` as a subprocess on the same map and policies
written as PyYAML wrote them by default before 5.1 (block style, flow-style leaf lists), with
``--no-plots`` (best of two: the first may compile the kernels) and once with the figures;
its phases come from its ``-vv`` log (``time: PHASE S s``), the startup (Python, imports) is
the rest. Target: under 10 s end to end for 10^5 policies (issue 19). ``--cli-root DIR`` runs
the command from another checkout (e.g. an older commit, for a before/after in one run).

The baseline, run in the same process on the same files: PyYAML's C loader (``yaml.load``
with ``CSafeLoader``; ``json.loads`` for JSON) and one jsonschema pass over the whole
document, as the loader did before issue 11 (without its semantic checks, so the baseline is
the cheaper side).

Each map keeps the same density (policies and obstacles per square metre), so a linear
algorithm takes ten times longer for ten times the policies. A straight chain of flow
policies from the start to a stop policy at the goal guarantees a plan; the rest are placed
at random (random positions and headings), with random circles and squares as obstacles
kept off the chain's corridor.

Run: ``python benchmarks/bench_graph.py [--cli-root DIR] [--no-figures] [N ...]``.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import jsonschema
import numpy as np
import yaml

import ballbotnav
from ballbotnav.geometry.domains import Domain, DomainArrays
from ballbotnav.io.files import _registry, schema
from ballbotnav.io.maps import load_map
from ballbotnav.io.policies import load_policies
from ballbotnav.planning.astar import plan_sequence
from ballbotnav.planning.plan import plan_navigation
from ballbotnav.planning.prepares import prepares_graph, prepares_links, screen_domains

DENSITY = 2.0  # policies per square metre
OBSTACLES_PER_M2 = 0.02
SPACING = 1.1  # between the tips of the guaranteed chain [m]
REPEAT = 3  # graph build and A* are timed as the best of this many runs

T = TypeVar("T")


def generate(n: int, folder: Path, seed: int = 0) -> tuple[Path, Path]:
    """Write a map and a policy file with ``n`` policies; return their paths."""
    rng = np.random.default_rng(seed)
    side = math.sqrt(n / DENSITY)
    margin = 3.0
    y_chain = side / 2
    start, goal = (margin, y_chain), (side - margin, y_chain)
    obstacles = []
    count = int(OBSTACLES_PER_M2 * side * side)
    centres = rng.uniform(margin, side - margin, size=(count, 2))
    centres = centres[np.abs(centres[:, 1] - y_chain) > 3.0]  # keep the chain's corridor free
    for k, (x, y) in enumerate(centres):
        if k % 2:
            obstacles.append(
                f"  - {{id: C{k}, circle: {{center: [{x:.3f}, {y:.3f}], radius: 0.5}}}}"
            )
        else:
            s = 0.4
            square = [[x - s, y - s], [x + s, y - s], [x + s, y + s], [x - s, y + s]]
            points = ", ".join(f"[{px:.3f}, {py:.3f}]" for px, py in square)
            obstacles.append(f"  - {{id: Q{k}, polygon: [{points}]}}")
    map_path = folder / f"map-{n}.yaml"
    map_path.write_text(
        "\n".join(
            [
                f"name: bench-{n}",
                f"bounds: [0, 0, {side:.3f}, {side:.3f}]",
                f"start: {{position: [{start[0]:.3f}, {start[1]:.3f}]}}",
                f"goal: {{position: [{goal[0]:.3f}, {goal[1]:.3f}]}}",
                "obstacles:",
                *obstacles,
                "",
            ]
        )
    )
    defaults = {
        "ellipsoid": [0.6, 0.5, 0.6, 0.45],
        "cone_length": 1.0,
        "outer_scale": 1.25,
        "speed": 0.3,
        "goal_set": [0.05, 0.05],
    }
    chain_x = np.arange(start[0] + 1.2, goal[0] - 0.5, SPACING)
    policies = [
        {
            "id": f"L{k}",
            "type": "flow",
            "goal": [round(float(x), 3), round(y_chain, 3)],
            "heading": 0,
        }
        for k, x in enumerate(chain_x)
    ]
    policies.append(
        {
            "id": "GOAL",
            "type": "stop",
            "goal": [round(float(goal[0]), 3), round(float(goal[1]), 3)],
            "heading": 0,
        }
    )
    rest = n - len(policies)
    xy = np.round(rng.uniform(0, side, size=(rest, 2)), 3).tolist()
    heading = np.round(rng.uniform(-180, 180, size=rest), 1).tolist()
    stop = (rng.random(rest) < 0.1).tolist()
    policies += [
        {"id": f"R{k}", "type": "stop" if stop[k] else "flow", "goal": xy[k], "heading": heading[k]}
        for k in range(rest)
    ]
    # The same document twice: block-style YAML (the slowest YAML to read: one event per
    # key and per number) and JSON (as a program would write it).
    document = {"defaults": defaults, "policies": policies}
    policies_path = folder / f"policies-{n}.yaml"
    policies_path.write_text(yaml.dump(document, Dumper=yaml.CSafeDumper, sort_keys=False))
    (folder / f"policies-{n}.json").write_text(
        json.dumps({"defaults": defaults, "policies": policies})
    )
    # As a user's generator wrote it (PyYAML's default before 5.1): block style, flow lists.
    (folder / f"policies-{n}-lists.yaml").write_text(
        yaml.dump(document, Dumper=yaml.CSafeDumper, sort_keys=False, default_flow_style=None)
    )
    return map_path, policies_path


def _best_of(repeat: int, function: Callable[..., T], *args: Any, **kwargs: Any) -> tuple[float, T]:
    """The shortest of ``repeat`` timings of a call (the least disturbed by other load)."""
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        result = function(*args, **kwargs)
        best = min(best, time.perf_counter() - t)
    return best, result


def _baseline_load(path: Path) -> Any:
    """Load and validate as before issue 11: PyYAML's C loader, one jsonschema pass."""
    text = path.read_text()
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    document = json.loads(text) if path.suffix == ".json" else yaml.load(text, Loader=loader)
    validator = jsonschema.Draft202012Validator(schema("policies"), registry=_registry())
    if any(True for _ in validator.iter_errors(document)):
        raise ValueError(f"{path}: the generated file is invalid")
    return document


_PHASE = re.compile(r"^DEBUG: ballbotnav\.[\w.]+: time: (\S+) ([0-9.]+) s$", re.MULTILINE)


def cli(
    map_path: Path, policies_path: Path, out: Path, *, plots: bool, root: Path
) -> dict[str, float]:
    """``ballbotnav -vv plan`` in a subprocess (the package at ``root``): its wall time
    (``total``), its logged phases and the rest (``startup``: Python, imports, click)."""
    args = [sys.executable, "-m", "ballbotnav", "-vv", "plan", str(map_path), str(policies_path)]
    args += ["-o", str(out), *([] if plots else ["--no-plots"])]
    path = os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "PYTHONPATH": path}
    start = time.perf_counter()
    done = subprocess.run(args, capture_output=True, text=True, cwd=out.parent, env=env)
    total = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"ballbotnav plan failed ({done.returncode}): {done.stderr[-2000:]}")
    phases = {name: float(seconds) for name, seconds in _PHASE.findall(done.stderr)}
    return {**phases, "startup": total - sum(phases.values()), "total": total}


def _phases(times: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.2f}" for k, v in times.items() if k != "total")


def bench(n: int, folder: Path, *, root: Path, figures: bool) -> dict[str, float]:
    map_path, policies_path = generate(n, folder)
    json_path = policies_path.with_suffix(".json")
    lists_path = folder / f"policies-{n}-lists.yaml"
    times: dict[str, float] = {}
    start = time.perf_counter()
    world = load_map(map_path)
    load_policies(policies_path)
    times["load"] = time.perf_counter() - start
    t = time.perf_counter()
    specs = load_policies(json_path)
    times["load_json"] = time.perf_counter() - t
    t = time.perf_counter()
    load_policies(lists_path)
    times["load_lists"] = time.perf_counter() - t
    for key, path in (("base_yaml", policies_path), ("base_json", json_path)):
        t = time.perf_counter()
        _baseline_load(path)
        times[key] = time.perf_counter() - t
    t = time.perf_counter()
    domains = [Domain.from_policy(s) for s in specs]
    times["domains"] = time.perf_counter() - t
    t = time.perf_counter()
    screening = screen_domains(domains, world, 0.185)
    times["filter"] = time.perf_counter() - t
    kept = [d for d, s in zip(domains, screening, strict=True) if not s.removed]
    times["graph"], graph = _best_of(REPEAT, prepares_graph, kept)
    times["links"], _ = _best_of(REPEAT, prepares_links, DomainArrays.from_domains(kept))
    t = time.perf_counter()
    plan = plan_navigation(world, specs)
    times["plan"] = time.perf_counter() - t
    times["end_to_end"] = times["load"] + times["plan"]
    # A* alone, on the graph the planning call built, with its start and goal sets.
    positions = {d.id: d.goal_position for d in kept}
    entry = {p: math.dist(world.start_position, positions[p]) for p in plan.start_domains}
    times["astar"], _ = _best_of(
        REPEAT,
        plan_sequence,
        plan.graph,
        entry,
        plan.goal_domains,
        heuristic=lambda p: max(0.0, math.dist(positions[p], world.goal_position) - 0.05),
    )
    print(
        f"N={n:>6}: load YAML {times['load']:6.2f} s, JSON {times['load_json']:5.2f} s |"
        f" domains {times['domains']:5.2f} s |"
        f" filter {times['filter']:5.2f} s | graph {times['graph']:6.2f} s"
        f" ({graph.number_of_edges()} edges; links alone {times['links']:.2f} s)"
        f" | A* {times['astar']:5.2f} s"
        f" | plan_navigation {times['plan']:6.2f} s"
        f" | kept {len(kept)} | path {len(plan.path)} policies, reason {plan.reason}",
        flush=True,
    )
    print(
        f"  load + validate: YAML {times['load']:.2f} s against {times['base_yaml']:.2f} s"
        f" (baseline, x{times['base_yaml'] / times['load']:.1f}), JSON {times['load_json']:.2f} s"
        f" against {times['base_json']:.2f} s (x{times['base_json'] / times['load_json']:.1f}),"
        f" YAML with flow lists {times['load_lists']:.2f} s"
        f" | load YAML + plan_navigation {times['end_to_end']:.2f} s (with the"
        f" baseline loader {times['end_to_end'] - times['load'] + times['base_yaml']:.2f} s)",
        flush=True,
    )
    out = folder / f"out-{n}"
    runs = [cli(map_path, lists_path, out, plots=False, root=root) for _ in range(2)]
    best = min(runs, key=lambda r: r["total"])
    times["cli"] = best["total"]
    library = times["load_lists"] + times["plan"]
    print(
        f"  ballbotnav plan --no-plots (subprocess, YAML with flow lists): {best['total']:.2f} s"
        f" (target < 10 s) [{_phases(best)}] | the library's load + plan_navigation in this"
        f" process {library:.2f} s (x{best['total'] / library:.2f}) | baseline loader alone"
        f" {times['base_yaml']:.2f} s",
        flush=True,
    )
    if figures:
        drawn = cli(map_path, lists_path, out, plots=True, root=root)
        times["cli_figures"] = drawn["total"]
        print(
            f"  ballbotnav plan with its figures: {drawn['total']:.2f} s [{_phases(drawn)}]",
            flush=True,
        )
    return times


def main(sizes: list[int], *, root: Path, figures: bool) -> None:
    print(f"the command runs the package at {root}")
    results = {}
    with tempfile.TemporaryDirectory() as folder:
        for n in sizes:
            results[n] = bench(n, Path(folder), root=root, figures=figures)
    if 10_000 in results and 100_000 in results:
        build = {n: results[n]["links"] + results[n]["astar"] for n in (10_000, 100_000)}
        ratio = build[100_000] / build[10_000]
        view = {n: results[n]["graph"] for n in (10_000, 100_000)}
        print(
            f"graph build (the planner's links) + A*: 10^4 {build[10_000]:.2f} s, 10^5"
            f" {build[100_000]:.2f} s (target < 30 s); ratio 10^5/10^4 = {ratio:.1f} (target"
            f" <= 15) | as a networkx graph (made on demand): {view[10_000]:.2f} s,"
            f" {view[100_000]:.2f} s, x{view[100_000] / view[10_000]:.1f}"
        )


if __name__ == "__main__":
    argv = sys.argv[1:]
    root = Path(ballbotnav.__file__).resolve().parents[1]
    if "--cli-root" in argv:
        k = argv.index("--cli-root")
        root = Path(argv[k + 1]).resolve()
        del argv[k : k + 2]
    figures = "--no-figures" not in argv
    argv = [a for a in argv if a != "--no-figures"]
    main([int(a) for a in argv] or [1_000, 10_000, 100_000], root=root, figures=figures)

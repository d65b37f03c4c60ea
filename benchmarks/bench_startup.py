"""Start-up of the command line: ``ballbotnav --help``, ``--version``, a usage error, and
whole ``plan`` commands.

Each command runs in a fresh interpreter (``python -m ballbotnav ...``) REPEAT times,
interleaved with the same-run baseline ``python -c pass`` (the interpreter's own start-up on
this machine, now); the best of each is kept, since the machine is shared and noise only
adds time. Prints the best times, the time ballbotnav adds over the bare interpreter and
the ratio, and the same for ``python -c "import numpy, numba, scipy.spatial"`` (what
screening and linking a policy file loads). Targets: ``ballbotnav --help`` under 0.3 s
(issue 11); a whole ``plan`` command under 1 s (issue 18): the paper's, and a query on the
office grid's library between two of its stations (the library placed first, unverified,
in a temporary folder; not timed), and a query off its stations whose goal is linked to it.
Each plan is timed with its cache (the screened prepares
graph read from it: the best run is a cached one, the first fills it) and with
``--no-cache`` (screened and linked every time, numba loaded); the station query also as
the first plan after ``place --cover`` (each run on a fresh copy of the cache the placement
left: the screening and links placing wrote, nothing a plan wrote).

Run: ``python benchmarks/bench_startup.py [REPEAT]``.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET = 0.3  # s, ballbotnav --help
PLAN_TARGET = 1.0  # s, a whole plan command
BETWEEN_STATIONS = ("--start", "10.577,0.888", "--goal", "13.861,11.092")
"""Two rest points of the office library (stations S10 and S13) that it plans between."""
LINKED = ("--start", "5.0,2.8", "--goal", "12.5,8.0")
"""A query off the office library's stations: its goal is linked to the library (placed and
verified on the first run, read from the cache after)."""
PLACED, FIRST = "placed", "first"
"""The cache ``place --cover`` left, and the fresh copy of it each first plan after it runs on."""


def commands(folder: Path) -> dict[str, list[str]]:
    """The commands timed; the plans write into ``folder`` and keep their screened prepares
    graph (and a linked query its links) in ``folder/cache`` (the first run of each fills it:
    the best of several runs is a cached one), or, with ``--no-cache``, screen and link every
    time."""
    office = str(ROOT / "maps" / "office.yaml")
    library = str(folder / "office-library.yaml")
    cache = ["--cache", str(folder / "cache")]

    def plan(world: str, policies: str, query: tuple[str, ...], out: str) -> list[str]:
        return ["-m", "ballbotnav", "plan", world, policies, *query, "--no-plots", "-q", "-o",
                str(folder / out)]  # fmt: skip

    paper = plan("maps/paper.yaml", "maps/paper-policies.yaml", (), "paper")
    stations = plan(office, library, BETWEEN_STATIONS, "office")
    return {
        "python -c pass (baseline)": ["-c", "pass"],
        "ballbotnav --help": ["-m", "ballbotnav", "--help"],
        "ballbotnav --version": ["-m", "ballbotnav", "--version"],
        "ballbotnav simulate --help": ["-m", "ballbotnav", "simulate", "--help"],
        "ballbotnav simulate --seed -1": ["-m", "ballbotnav", "simulate", "--seed", "-1"],
        "import numpy, numba, scipy.spatial": ["-c", "import numpy, numba, scipy.spatial"],
        "ballbotnav plan paper": [*paper, *cache],
        "ballbotnav plan paper --no-cache": [*paper, "--no-cache"],
        "ballbotnav plan office library": [*stations, *cache],
        "ballbotnav plan office library --no-cache": [*stations, "--no-cache"],
        "ballbotnav plan office library, first after place": [
            *stations, "--cache", str(folder / FIRST)],
        "ballbotnav plan office library, linked": [
            *plan(office, library, LINKED, "linked"), *cache],
    }  # fmt: skip


def _time(args: list[str]) -> float:
    """Seconds the command takes; a plan must succeed (else its time would mean nothing). A
    plan on the cache ``place`` left gets a fresh copy of it first (not timed)."""
    if FIRST in {Path(a).name for a in args}:
        fresh = Path(args[args.index("--cache") + 1])
        shutil.rmtree(fresh, ignore_errors=True)
        shutil.copytree(fresh.parent / PLACED, fresh)
    started = time.perf_counter()
    done = subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, check=False)
    seconds = time.perf_counter() - started
    if "plan" in args and done.returncode != 0:
        raise SystemExit(f"{' '.join(args)} exited {done.returncode}: {done.stderr.decode()}")
    return seconds


def main(repeat: int = 10) -> None:
    with tempfile.TemporaryDirectory() as folder:
        library = Path(folder) / "office-library.yaml"
        subprocess.run(
            [sys.executable, "-m", "ballbotnav", "place", "maps/office.yaml", "--cover",
             "--samples", "0", "--no-plots", "-q", "-o", str(library),
             "--cache", str(Path(folder) / PLACED)],
            cwd=ROOT, check=True,
        )  # fmt: skip
        timed = commands(Path(folder))
        best = dict.fromkeys(timed, float("inf"))
        for _ in range(repeat):
            for name, args in timed.items():
                best[name] = min(best[name], _time(args))
    base_name = next(iter(timed))
    baseline = best[base_name]
    print(f"best of {repeat} runs each, interleaved:")
    for name, seconds in best.items():
        extra = (
            ""
            if name == base_name
            else f"  (+{seconds - baseline:.3f} s over python, {seconds / baseline:.1f}x)"
        )
        print(f"  {name:<50} {seconds:.3f} s{extra}")
    verdict = "meets" if best["ballbotnav --help"] < TARGET else "MISSES"
    print(f"ballbotnav --help {verdict} the {TARGET} s target")
    for name in (n for n in best if n.startswith("ballbotnav plan")):
        verdict = "meets" if best[name] < PLAN_TARGET else "MISSES"
        print(f"{name} {verdict} the {PLAN_TARGET} s target")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 10)

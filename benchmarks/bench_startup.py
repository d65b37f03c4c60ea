"""Start-up of the command line: ``ballbotnav --help``, ``--version`` and a usage error.

Each command runs in a fresh interpreter (``python -m ballbotnav ...``) REPEAT times,
interleaved with the same-run baseline ``python -c pass`` (the interpreter's own start-up on
this machine, now); the best of each is kept, since the machine is shared and noise only
adds time. Prints the best times, the time ballbotnav adds over the bare interpreter and
the ratio. Target (issue 11): ``ballbotnav --help`` under 0.3 s.

Run: ``python benchmarks/bench_startup.py [REPEAT]``.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET = 0.3  # s, ballbotnav --help
COMMANDS = {
    "python -c pass (baseline)": ["-c", "pass"],
    "ballbotnav --help": ["-m", "ballbotnav", "--help"],
    "ballbotnav --version": ["-m", "ballbotnav", "--version"],
    "ballbotnav simulate --help": ["-m", "ballbotnav", "simulate", "--help"],
    "ballbotnav simulate --seed -1": ["-m", "ballbotnav", "simulate", "--seed", "-1"],
}


def _time(args: list[str]) -> float:
    started = time.perf_counter()
    subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, check=False)
    return time.perf_counter() - started


def main(repeat: int = 10) -> None:
    best = dict.fromkeys(COMMANDS, float("inf"))
    for _ in range(repeat):
        for name, args in COMMANDS.items():
            best[name] = min(best[name], _time(args))
    base_name = next(iter(COMMANDS))
    baseline = best[base_name]
    print(f"best of {repeat} runs each, interleaved:")
    for name, seconds in best.items():
        extra = (
            ""
            if name == base_name
            else f"  (+{seconds - baseline:.3f} s over python, {seconds / baseline:.1f}x)"
        )
        print(f"  {name:<32} {seconds:.3f} s{extra}")
    verdict = "meets" if best["ballbotnav --help"] < TARGET else "MISSES"
    print(f"ballbotnav --help {verdict} the {TARGET} s target")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 10)

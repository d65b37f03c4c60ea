"""Start-up (issue 11 §5): help, version and usage errors import none of the heavy library
(numpy, numba, scipy, matplotlib, shapely, ...). Speed itself is measured by
``benchmarks/bench_startup.py``, never asserted here."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("numpy", "numba", "scipy", "matplotlib", "shapely", "networkx", "jsonschema", "yaml")

PROBE = """
import sys
sys.argv = ["ballbotnav", *{args!r}]
from ballbotnav.cli import main
try:
    main()
except SystemExit as exc:
    code = exc.code
print("EXIT", code, file=sys.stderr)
print("HEAVY", sorted(m for m in {heavy!r} if m in sys.modules), file=sys.stderr)
"""


def _imports(args: list[str]) -> tuple[int, list[str]]:
    script = PROBE.format(args=args, heavy=HEAVY)
    done = subprocess.run(
        [sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, check=True
    )
    lines = dict(line.split(" ", 1) for line in done.stderr.splitlines() if " " in line)
    return int(lines["EXIT"]), eval(lines["HEAVY"])


@pytest.mark.parametrize(
    ("args", "code"),
    [
        (["--help"], 0),
        (["--version"], 0),
        (["plan", "--help"], 0),
        (["simulate", "--help"], 0),
        (["maps", "--help"], 0),
        (["place", "--help"], 0),
        (["check-domains", "--help"], 0),
        (["check-domains", "m.yaml", "p.yaml", "--samples", "-1"], 2),
        (["place", "", "--samples", "0"], 2),
        (["no-such-command"], 2),
        (["simulate", "--seed", "-1"], 2),
        (["simulate", "--every", "0"], 2),
        (["plan", "", "p.yaml"], 2),
        (["plan", "m.yaml", "p.yaml", "-o", ""], 2),
    ],
)
def test_help_version_and_usage_errors_import_nothing_heavy(args: list[str], code: int) -> None:
    exit_code, heavy = _imports(args)
    assert exit_code == code
    assert heavy == []


def test_the_probe_sees_heavy_imports() -> None:
    """The probe itself works: a command that loads a map imports the library."""
    world = str(ROOT / "maps" / "paper.yaml")
    policies = str(ROOT / "maps" / "paper-policies.yaml")
    under_a_file = str(ROOT / "README.md" / "out")
    exit_code, heavy = _imports(["plan", world, policies, "-o", under_a_file])
    assert exit_code == 2 and heavy == []  # refused before loading anything
    exit_code, heavy = _imports(["maps"])
    assert exit_code == 0 and "yaml" in heavy


@pytest.mark.parametrize("command", ["plan", "simulate", "check-domains", "place"])
def test_a_bad_file_is_reported_before_the_compiled_library_is_imported(
    command: str, tmp_path: Path
) -> None:
    """Bad input is found by the loaders alone (numpy, shapely and yaml are theirs); the
    compiled executor, scipy, networkx and matplotlib are imported only once the files are
    good."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("bounds: [0, 0, 10, 10]\nstart: {position: [1, 1]}\n")
    policies = str(ROOT / "maps" / "paper-policies.yaml")
    args = [command, str(bad)] if command == "place" else [command, str(bad), policies]
    exit_code, heavy = _imports(args)
    assert exit_code == 2
    assert not {"numba", "scipy", "matplotlib", "networkx"} & set(heavy), heavy

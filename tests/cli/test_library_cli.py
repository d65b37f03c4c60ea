"""A policy library on the command line (issue 18): ``place --cover`` on a bare grid needs no
start or goal; plan, simulate and check-domains link any --start and --goal to the library;
and a library place verified is verified by check-domains with its defaults."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from ballbotnav.cli import cli
from ballbotnav.io.files import load_yaml

ROOT = Path(__file__).resolve().parents[2]


def _run(*args: object, cache: Path) -> object:
    return CliRunner().invoke(
        cli, [str(a) for a in args], env={"XDG_CACHE_HOME": str(cache)}, catch_exceptions=False
    )


@pytest.fixture(scope="module")
def ell(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A bare map_server grid of an L of 2 m wide corridors (8 m east, 6 m north), 5 cm."""
    folder = tmp_path_factory.mktemp("ell")
    img = np.zeros((140, 180), dtype=np.uint8)  # 7 m x 9 m, occupied
    img[140 - 60 : 140 - 20, 20 : 180 - 20] = 254  # the hall: y 1-3, x 1-8
    img[20 : 140 - 20, 180 - 60 : 180 - 20] = 254  # the branch: x 6-8, y 1-6
    Image.fromarray(img).save(folder / "ell.pgm")
    (folder / "ell.yaml").write_text(
        "image: ell.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return folder / "ell.yaml"


def test_a_bare_grid_gets_a_library_without_a_start_or_goal_and_queries_on_it(
    ell: Path, tmp_path: Path
) -> None:
    lib = tmp_path / "ell-library.yaml"
    placed = _run("place", ell, "--cover", "--samples", "0", "-o", lib, cache=tmp_path)
    assert placed.exit_code == 0, placed.output
    assert load_yaml(lib)["library"] is True
    assert "stations reach each other" in placed.output
    assert (tmp_path / "ell-library.png").exists()
    planned = _run(
        "plan", ell, lib, "--start", "1.6,1.5", "--goal", "7.0,5.0", "-o", tmp_path / "q",
        "--no-plots", cache=tmp_path,
    )  # fmt: skip
    assert planned.exit_code == 0, planned.output
    path = json.loads((tmp_path / "q" / "plan.json").read_text())["path"]
    ids = [step if isinstance(step, str) else step["id"] for step in path]
    assert ids[-1].startswith("goal.") or ids[-1].startswith("S")
    assert any(pid.startswith("S") for pid in ids)


def test_place_cover_verified_implies_check_domains_verified(tmp_path: Path) -> None:
    """The one-verdict invariant for a library: place --cover exits 0, so check-domains on
    its file with its defaults (the map's start and goal linked) exits 0, and the robot
    reaches the goal through it."""
    doorway = ROOT / "maps" / "doorway.yaml"
    lib = tmp_path / "doorway-library.yaml"
    placed = _run("place", doorway, "--cover", "-o", lib, "--no-plots", cache=tmp_path)
    assert placed.exit_code == 0, placed.output
    assert "verified" in placed.output
    checked = _run("check-domains", doorway, lib, "--samples", "auto", "--json", cache=tmp_path)
    assert checked.exit_code == 0, checked.output
    document = json.loads(checked.output)
    assert document["sequence"]["verdict"] == "verified"
    simulated = _run("simulate", doorway, lib, "-o", tmp_path / "run", "--no-plots", cache=tmp_path)
    assert simulated.exit_code == 0, simulated.output
    assert "linked" in simulated.output
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["outcome"] == "reached"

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


def test_place_cover_takes_no_start_or_goal(tmp_path: Path) -> None:
    doorway = ROOT / "maps" / "doorway.yaml"
    result = _run("place", doorway, "--cover", "--start", "2,2", "-o", tmp_path / "l.yaml",
                  cache=tmp_path)  # fmt: skip
    assert result.exit_code == 2
    assert "--cover" in result.output and not (tmp_path / "l.yaml").exists()


def test_a_map_with_no_corridor_wide_enough_gets_no_library_but_its_drawing(
    tmp_path: Path,
) -> None:
    """A 4 x 4 m room with a 2.6 m square block in it: the ring round the block is 0.7 m
    wide, narrower than the 0.99 m passage the narrowest domain needs."""
    room = tmp_path / "ring.yaml"
    room.write_text(
        "bounds: [0, 0, 4, 4]\nobstacles:\n  - {id: block, polygon: [[0.7, 0.7], [3.3, 0.7], "
        "[3.3, 3.3], [0.7, 3.3]]}\n"
    )
    result = _run("place", room, "--cover", "-o", tmp_path / "ring-library.yaml", cache=tmp_path)
    assert result.exit_code == 1
    assert "no corridor the narrowest domain fits" in result.output
    assert not (tmp_path / "ring-library.yaml").exists()
    assert (tmp_path / "ring-library.png").exists()


def test_via_s_third_part_may_only_be_stop(tmp_path: Path) -> None:
    doorway = ROOT / "maps" / "doorway.yaml"
    result = _run("plan", doorway, doorway, "--via", "6,3,halt", cache=tmp_path)
    assert result.exit_code == 2
    assert "may only be 'stop'" in result.output


def test_a_tour_s_waypoints_are_drawn_numbered() -> None:
    import dataclasses

    from ballbotnav.geometry.world import Waypoint
    from ballbotnav.io.maps import load_map
    from ballbotnav.viz.canvas import new_axes
    from ballbotnav.viz.map_layers import draw_map

    world = dataclasses.replace(
        load_map(ROOT / "maps" / "doorway.yaml"),
        waypoints=(Waypoint((10.0, 4.0), stop=True), Waypoint((6.0, 3.0))),
    )
    ax = new_axes(None, bounds=world.bounds)
    labels = draw_map(ax, world)
    assert [t.get_text() for t in labels[-2:]] == ["1", "2"]
    drawn = {tuple(line.get_xydata()[0]): line.get_markerfacecolor() for line in ax.lines}
    assert (10.0, 4.0) in drawn and (6.0, 3.0) in drawn
    assert drawn[(6.0, 3.0)] == "white" and drawn[(10.0, 4.0)] != "white"


def test_a_query_whose_goal_no_stop_policy_fits_tries_no_station(
    ell: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A goal 0.05 m from the hall's wall: one line saying so, exit 1 and no output, and no
    link placed towards it from any station (each would fail for the same reason)."""
    from ballbotnav.placement import placer

    lib = tmp_path / "ell-library.yaml"
    placed = _run("place", ell, "--cover", "--samples", "0", "-o", lib, cache=tmp_path)
    assert placed.exit_code == 0, placed.output
    goals = []
    real = placer.place

    def recording(query, *args, **kwargs):
        goals.append(tuple(query.goal_position))
        return real(query, *args, **kwargs)

    monkeypatch.setattr(placer, "place", recording)
    goal = (4.0, 1.0 + 0.185 + 0.05)
    out = tmp_path / "q"
    result = CliRunner().invoke(
        cli,
        ["plan", str(ell), str(lib), "--start", "1.6,1.5", "--goal", "4.0,1.235", "-o", str(out),
         "--no-plots"],
        env={"XDG_CACHE_HOME": str(tmp_path)},
    )  # fmt: skip
    assert result.exit_code == 1, result.output
    lines = [line for line in result.output.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and "no goal policy fits at the goal (4.00, 1.2" in lines[0]
    assert "keeps 0.050 m from" in lines[0] and "whatever its heading" in lines[0]
    assert not any(np.allclose(g, goal) for g in goals)
    assert not out.exists()


def test_a_linked_query_asked_again_reads_its_links_and_loads_no_compiler(
    ell: Path, tmp_path: Path, cli_probe
) -> None:
    """The second time, the links come from the cache (and the plan's graph): the same
    plan.json, and neither the placer nor the simulator is loaded."""
    lib = tmp_path / "ell-library.yaml"
    placed = _run("place", ell, "--cover", "--samples", "0", "-o", lib, cache=tmp_path)
    assert placed.exit_code == 0, placed.output
    query = ["plan", ell, lib, "--start", "1.6,1.5", "--goal", "7.0,4.5", "--no-plots", "-q"]
    cache = ["--cache", tmp_path / "cache"]
    first, first_compiled = cli_probe(*query, *cache, "-o", tmp_path / "a")
    again, again_compiled = cli_probe(*query, *cache, "-o", tmp_path / "b")
    assert first.returncode == 0 and again.returncode == 0, first.stderr + again.stderr
    assert first_compiled and not again_compiled
    text = (tmp_path / "a" / "plan.json").read_text()
    assert (tmp_path / "b" / "plan.json").read_text() == text
    ids = json.loads(text)["path"]
    assert any(str(p).startswith(("start.", "goal.")) for p in ids)

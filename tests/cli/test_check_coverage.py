"""``check-domains --coverage`` (issue 18, item 4): the terminal line, the JSON entry, the
figure, and an exit status that coverage never changes."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from ballbotnav.cli import cli
from ballbotnav.io.files import data_path, validate

MAP = str(data_path("maps", "paper.yaml"))
POLICIES = str(data_path("maps", "paper-policies.yaml"))
PNG = b"\x89PNG\r\n\x1a\n"
LINE = re.compile(
    r"^coverage: (\d+\.\d) % of the free space \(([\d ]+) of ([\d ]+) disc centres at "
    r"0\.05 m\) lies at rest in some kept D$",
    re.M,
)


def run(*args: str):
    return CliRunner().invoke(cli, list(args))


def test_json_has_the_coverage_and_the_figure_is_written(tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = run("check-domains", MAP, POLICIES, "--coverage", "--json", "-o", str(out))
    assert result.exit_code == 0, result.output
    document = json.loads(result.stdout)  # nothing but the document on stdout
    assert validate(document, "check", "check.json") == []
    coverage = document["coverage"]
    assert coverage["kept_domains"] == 25  # 28 policies, 3 removed
    assert coverage["spacing"] == 0.05 and coverage["robot_radius"] == document["robot_radius"]
    assert 0 < coverage["covered"] < coverage["free"] < coverage["lattice"] == 280 * 280
    assert coverage["share"] == pytest.approx(coverage["covered"] / coverage["free"])
    assert (out / "coverage.png").read_bytes().startswith(PNG)


def test_the_terminal_line_agrees_with_the_json(tmp_path: Path) -> None:
    out = tmp_path / "out"
    text = run("check-domains", MAP, POLICIES, "--coverage", "-o", str(out), "--no-plots")
    assert text.exit_code == 0, text.output
    document = json.loads(
        run("check-domains", MAP, POLICIES, "--coverage", "--json", "--no-plots").stdout
    )["coverage"]
    match = LINE.search(text.stdout)
    assert match, text.stdout
    share, covered, free = match.groups()
    assert int(covered.replace(" ", "")) == document["covered"]
    assert int(free.replace(" ", "")) == document["free"]
    assert float(share) == round(100 * document["share"], 1)
    assert not out.exists() and "wrote" not in text.stdout  # --no-plots: no figure


def test_without_coverage_the_entry_is_null_and_nothing_is_written(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = run("check-domains", MAP, POLICIES, "--json")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["coverage"] is None
    assert list(tmp_path.iterdir()) == []


def test_the_figure_goes_to_the_default_output_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = run("check-domains", MAP, POLICIES, "--coverage", "-q")
    assert result.exit_code == 0 and result.output == ""
    assert (tmp_path / "ballbotnav-out" / "coverage.png").read_bytes().startswith(PNG)


@pytest.mark.parametrize("strict", [False, True])
def test_coverage_never_changes_the_exit_status(strict: bool) -> None:
    extra = ["--strict"] if strict else []
    plain = run("check-domains", MAP, POLICIES, *extra)
    covered = run("check-domains", MAP, POLICIES, *extra, "--coverage", "--no-plots")
    assert plain.exit_code == covered.exit_code == (1 if strict else 0)
    assert covered.stderr == plain.stderr


def test_no_kept_domain_gives_a_report_not_a_crash(tmp_path: Path) -> None:
    """Every policy collides: no plan (exit 1, as without --coverage), coverage 0 %, every
    free disc centre drawn uncovered."""
    policies = tmp_path / "p.yaml"
    policies.write_text(
        "defaults: {ellipsoid: [0.6, 0.4, 0.6, 0.45], cone_length: 1.0, outer_scale: 2.0}\n"
        "policies:\n"
        "  - {id: inB, type: stop, goal: [6.8, 7.0], heading: 0}\n"
        "  - {id: inA, type: stop, goal: [3.2, 3.4], heading: 0}\n"
    )
    out = tmp_path / "out"
    plain = run("check-domains", MAP, str(policies), "--json")
    result = run("check-domains", MAP, str(policies), "--coverage", "--json", "-o", str(out))
    assert result.exit_code == plain.exit_code == 1
    document = json.loads(result.stdout)
    assert validate(document, "check", "check.json") == []
    assert document["coverage"]["kept_domains"] == 0
    assert document["coverage"]["covered"] == 0 and document["coverage"]["share"] == 0.0
    assert document["coverage"]["free"] > 0
    assert "no plan" in result.stderr and "Traceback" not in result.output
    assert (out / "coverage.png").read_bytes().startswith(PNG)


@pytest.mark.parametrize(
    "option", [["-o", "somewhere"], ["--no-plots"], ["--spacing", "0.1"]], ids=str
)
def test_the_options_of_coverage_need_it(option: list[str], tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = run("check-domains", MAP, POLICIES, *option)
    assert result.exit_code == 2
    assert "go with --coverage" in result.stderr
    assert list(tmp_path.iterdir()) == []


def test_an_output_under_a_file_is_refused_before_any_work(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    result = run("check-domains", MAP, POLICIES, "--coverage", "-o", str(blocker / "out"))
    assert result.exit_code == 2
    assert "not a directory" in result.stderr


def test_spacing_sets_the_lattice(tmp_path: Path) -> None:
    result = run("check-domains", MAP, POLICIES, "--coverage", "--json", "--no-plots")
    coarse = run(
        "check-domains", MAP, POLICIES, "--coverage", "--json", "--no-plots", "--spacing", "0.1"
    )
    fine, rough = (json.loads(r.stdout)["coverage"] for r in (result, coarse))
    assert rough["spacing"] == 0.1 and rough["lattice"] == 140 * 140
    assert rough["share"] == pytest.approx(fine["share"], abs=0.005)


def test_an_occupancy_grid_is_covered_within_its_walls(tmp_path: Path) -> None:
    """A bare map_server grid, 6 x 4 m at 5 cm, walled, a 1 x 1 m block in the middle: the
    free disc centres are the room less the block, each grown by the radius (a grid's
    distances may fall short by a fraction of a cell, never exceed)."""
    image = np.full((80, 120), 254, dtype=np.uint8)
    image[:4], image[-4:], image[:, :4], image[:, -4:] = 0, 0, 0, 0  # walls 0.2 m thick
    image[30:50, 50:70] = 0  # x 2.5 .. 3.5, y 1.5 .. 2.5
    Image.fromarray(image).save(tmp_path / "room.pgm")
    world = tmp_path / "room.yaml"
    world.write_text(
        "image: room.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    policies = tmp_path / "room-policies.yaml"
    policies.write_text(
        "defaults: {ellipsoid: [0.4, 0.3, 0.6, 0.45], cone_length: 0.6, outer_scale: 1.5}\n"
        "policies:\n  - {id: G, type: stop, goal: [5.0, 2.0], heading: 0}\n"
    )
    out = tmp_path / "out"
    query = ["--start", "4.2,2.0", "--goal", "5.0,2.0"]
    plain = run("check-domains", str(world), str(policies), *query, "--json")
    args = ["check-domains", str(world), str(policies), *query, "--coverage", "--json"]
    result = run(*args, "-o", str(out))
    assert result.exit_code == plain.exit_code == 0, result.output
    coverage = json.loads(result.stdout)["coverage"]
    radius = coverage["robot_radius"]
    inner = (6.0 - 0.4 - 2 * radius) * (4.0 - 0.4 - 2 * radius)
    block = (1 + 2 * radius) ** 2 - (4 - np.pi) * radius**2  # rounded corners
    free_area = coverage["free"] * 0.05**2
    assert free_area <= inner - block + 0.05
    assert free_area == pytest.approx(inner - block, rel=0.04)
    at_rest = (0.6 * 0.3 + 0.5 * np.pi * 0.4 * 0.3) / 0.05**2  # triangle and half-ellipse
    assert coverage["covered"] == pytest.approx(at_rest, rel=0.1)
    assert (out / "coverage.png").read_bytes().startswith(PNG)


def test_a_lattice_too_fine_for_the_map_is_bad_input() -> None:
    result = run("check-domains", MAP, POLICIES, "--coverage", "--spacing", "0.001")
    assert result.exit_code == 2
    assert "--spacing" in result.stderr and "196000000 points" in result.stderr

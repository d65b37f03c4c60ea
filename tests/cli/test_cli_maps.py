"""``ballbotnav maps``: the bundled scenarios, listed and copied; loadable from anywhere."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.errors import InputError
from ballbotnav.io.bundled import bundled_scenario, bundled_scenarios
from ballbotnav.io.files import data_path

NAMES = ["moving", "paper", "reroute"]
"""The bundled scenarios with a policy placement (the others are map-only)."""


def run(*args: str):
    return CliRunner().invoke(cli, list(args))


def test_maps_lists_each_bundled_scenario_with_its_paths() -> None:
    result = run("maps")
    assert result.exit_code == 0
    lines = result.stdout.splitlines()
    names = [line.split()[0] for line in lines[::2]]
    maps = sorted(p.stem for p in data_path("maps").glob("*.yaml") if "-policies" not in p.name)
    assert names == maps and set(NAMES) <= set(names)
    listing = dict(zip(names, lines[1::2], strict=True))
    assert (
        lines[2 * names.index("paper")]
        .split(None, 1)[1]
        .startswith("The scenario of the paper's Sec. V (Fig. 4a, 5):")
    )
    for name, paths in listing.items():
        world, policies = paths.split(None, 1)
        assert world == str(data_path("maps", f"{name}.yaml"))
        if name in NAMES:
            assert policies == str(data_path("maps", f"{name}-policies.yaml"))
        else:
            assert policies == "(no policy file)"


def test_maps_copy_writes_every_file_for_editing(tmp_path: Path) -> None:
    target = tmp_path / "my-maps"
    result = run("maps", "--copy", str(target))
    assert result.exit_code == 0
    top = data_path("maps")
    bundled = sorted(p.relative_to(top) for p in top.rglob("*") if p.is_file())
    assert Path("grids/office.yaml") in bundled and Path("grids/office.pgm") in bundled
    count = len(list(top.glob("*.yaml"))) - len(NAMES)
    assert result.stdout == f"copied {count} scenarios ({len(bundled)} files) to {target}/\n"
    copied = sorted(p.relative_to(target) for p in target.rglob("*") if p.is_file())
    assert copied == bundled  # each where the bundle has it: grids/ keeps its files
    for path in bundled:
        assert (target / path).read_bytes() == (top / path).read_bytes()
    # The copies are the scenario: plan runs on them.
    plan = run(
        "plan", str(target / "paper.yaml"), str(target / "paper-policies.yaml"),
        "-o", str(tmp_path / "o"), "--no-plots",
    )  # fmt: skip
    assert plan.exit_code == 0


def test_a_copied_grid_scenario_finds_its_grid(tmp_path: Path) -> None:
    target = tmp_path / "my-maps"
    assert run("maps", "--copy", str(target)).exit_code == 0
    placed = tmp_path / "office-policies.yaml"
    result = run("place", str(target / "office.yaml"), "-o", str(placed), "--samples", "0")
    assert result.exit_code == 0, result.stderr
    assert placed.is_file()


def test_maps_copy_writes_nothing_when_a_grid_folder_is_a_file(tmp_path: Path) -> None:
    (tmp_path / "grids").write_text("mine\n")
    result = run("maps", "--copy", str(tmp_path), "--force")
    assert result.exit_code == 2
    assert result.stderr == (
        f"error: {tmp_path}: cannot copy into {tmp_path / 'grids'}: not a directory\n"
    )
    assert [p.name for p in tmp_path.iterdir()] == ["grids"]


def test_maps_copy_refuses_to_overwrite_without_force(tmp_path: Path) -> None:
    (tmp_path / "paper.yaml").write_text("my edits\n")
    result = run("maps", "--copy", str(tmp_path))
    assert result.exit_code == 2
    assert result.stderr.startswith(f"error: {tmp_path}: would overwrite {tmp_path / 'paper.yaml'}")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["paper.yaml"]  # nothing copied
    assert (tmp_path / "paper.yaml").read_text() == "my edits\n"
    assert run("maps", "--copy", str(tmp_path), "--force").exit_code == 0
    assert (tmp_path / "paper.yaml").read_bytes() == data_path("maps", "paper.yaml").read_bytes()


def test_maps_copy_into_a_file_is_bad_input(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("")
    result = run("maps", "--copy", str(tmp_path / "f"))
    assert result.exit_code == 2 and "not a directory" in result.stderr


def test_the_library_loads_a_bundled_scenario_from_any_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from ballbotnav import load_scenario

    monkeypatch.chdir(tmp_path)
    assert [s.name for s in bundled_scenarios() if s.policies_path is not None] == NAMES
    scenario = load_scenario(*bundled_scenario("moving").paths)
    assert scenario.map.name == "moving" and len(scenario.policies) > 5
    with pytest.raises(InputError, match=r"no bundled scenario of that name \(there are closed"):
        bundled_scenario("nope")
    with pytest.raises(InputError, match="map-only scenario"):
        load_scenario(*bundled_scenario("doorway").paths)

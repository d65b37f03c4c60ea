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


def run(*args: str):
    return CliRunner().invoke(cli, list(args))


def test_maps_lists_each_bundled_scenario_with_its_paths() -> None:
    result = run("maps")
    assert result.exit_code == 0
    lines = result.stdout.splitlines()
    assert [line.split()[0] for line in lines[::2]] == NAMES
    assert lines[2].startswith("paper    The scenario of the paper's Sec. V (Fig. 4a, 5):")
    for name, paths in zip(NAMES, lines[1::2], strict=True):
        world, policies = paths.split()
        assert world == str(data_path("maps", f"{name}.yaml"))
        assert policies == str(data_path("maps", f"{name}-policies.yaml"))


def test_maps_copy_writes_every_file_for_editing(tmp_path: Path) -> None:
    target = tmp_path / "my-maps"
    result = run("maps", "--copy", str(target))
    assert result.exit_code == 0
    assert result.stdout == f"copied 3 scenarios (6 files) to {target}/\n"
    bundled = sorted(data_path("maps").glob("*.yaml"))
    assert sorted(p.name for p in target.iterdir()) == [p.name for p in bundled]
    for path in bundled:
        assert (target / path.name).read_bytes() == path.read_bytes()
    # The copies are the scenario: plan runs on them.
    plan = run(
        "plan", str(target / "paper.yaml"), str(target / "paper-policies.yaml"),
        "-o", str(tmp_path / "o"), "--no-plots",
    )  # fmt: skip
    assert plan.exit_code == 0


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
    assert [s.name for s in bundled_scenarios()] == NAMES
    scenario = load_scenario(*bundled_scenario("moving").paths)
    assert scenario.map.name == "moving" and len(scenario.policies) > 5
    with pytest.raises(InputError, match=r"no bundled scenario of that name \(there are moving"):
        bundled_scenario("nope")

"""A policy file says which map it was placed for (``map: NAME``, written by ``place``): one
placed for another map is refused, and MAP and POLICIES given the wrong way round are told so.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.errors import InputError
from ballbotnav.io.files import data_path
from ballbotnav.io.scenario import load_scenario

MAPS = Path(data_path("maps", "paper.yaml")).parent
OFFICE = """\
name: office
bounds: [-1, -1, 5, 3]
start: {position: [0, 0]}
goal: {position: [3.5, 0]}
"""
POLICIES = """\
defaults: {cone_length: 1}
policies:
  - {id: P01, type: flow, goal: [1.2, 0], heading: 0, speed: 0.35, ellipsoid: [0.6, 0.4, 0.5, 0.45]}
  - {id: G, type: stop, goal: [3.5, 0], heading: 0, ellipsoid: [0.6, 0.4, 0.6, 0.45]}
"""


def _write(tmp_path: Path, name: str, text: str) -> str:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


def test_a_policy_file_placed_for_another_map_is_refused_naming_that_map(tmp_path):
    office = _write(tmp_path, "office.yaml", OFFICE)
    policies = _write(tmp_path, "x-policies.yaml", "map: warehouse\n" + POLICIES)
    with pytest.raises(InputError) as raised:
        load_scenario(office, policies)
    (problem,) = raised.value.problems
    assert (problem.source, problem.field) == (policies, "map")
    assert problem.message.startswith("placed for map 'warehouse', not 'office'")


def test_the_map_name_defaults_to_the_file_name(tmp_path):
    """A map without ``name`` is named after its file, as ``place`` names it."""
    office = _write(tmp_path, "office.yaml", OFFICE.replace("name: office\n", ""))
    same = _write(tmp_path, "a-policies.yaml", "map: office\n" + POLICIES)
    other = _write(tmp_path, "b-policies.yaml", "map: lab\n" + POLICIES)
    assert [s.id for s in load_scenario(office, same).policies] == ["P01", "G"]
    with pytest.raises(InputError, match="placed for map 'lab', not 'office'"):
        load_scenario(office, other)


def test_a_file_without_map_and_one_for_this_map_are_accepted(tmp_path):
    office = _write(tmp_path, "office.yaml", OFFICE)
    hand = _write(tmp_path, "hand-policies.yaml", POLICIES)
    placed = _write(tmp_path, "placed-policies.yaml", "map: office\n" + POLICIES)
    assert len(load_scenario(office, hand).policies) == 2
    assert len(load_scenario(office, placed).policies) == 2


def test_a_map_field_that_is_not_a_name_is_a_schema_problem(tmp_path):
    office = _write(tmp_path, "office.yaml", OFFICE)
    policies = _write(tmp_path, "x-policies.yaml", "map: [office]\n" + POLICIES)
    with pytest.raises(InputError) as raised:
        load_scenario(office, policies)
    assert [p.field for p in raised.value.problems] == ["map"]


def test_swapped_arguments_are_asked_about(tmp_path):
    office = _write(tmp_path, "office.yaml", OFFICE)
    policies = _write(tmp_path, "office-policies.yaml", POLICIES)
    with pytest.raises(InputError) as raised:
        load_scenario(policies, office)
    (problem,) = raised.value.problems
    assert problem.source == policies
    assert "policy file" in problem.message and "swapped" in problem.message
    assert office in problem.message


def test_simulate_with_another_maps_policies_exits_2_and_writes_nothing(tmp_path):
    """The new user's case: a run that never started wrote a whole output set and a goal
    error."""
    doorway = tmp_path / "doorway-policies.yaml"
    placed = CliRunner().invoke(
        cli, ["place", str(MAPS / "doorway.yaml"), "--samples", "0", "--no-plots", "-o", doorway]
    )
    assert placed.exit_code == 0, placed.output
    assert "map: doorway\n" in doorway.read_text()
    out = tmp_path / "out"
    result = CliRunner().invoke(
        cli, ["simulate", str(MAPS / "corridor.yaml"), str(doorway), "-o", str(out), "-q"]
    )
    assert result.exit_code == 2, result.output
    assert result.stderr.startswith(
        f"error: {doorway}: map: placed for map 'doorway', not 'corridor'"
    )
    assert len(result.stderr.splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize("command", ["plan", "check-domains", "simulate"])
def test_swapped_arguments_on_the_command_line_give_one_line(tmp_path, command):
    args = [command, str(MAPS / "paper-policies.yaml"), str(MAPS / "paper.yaml")]
    if command != "check-domains":
        args += ["-o", str(tmp_path / "out")]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 2, result.output
    (line,) = result.stderr.splitlines()
    assert line.startswith(f"error: {MAPS / 'paper-policies.yaml'}: ")
    assert "swapped" in line


def test_a_map_name_that_yaml_would_read_otherwise_is_written_quoted(tmp_path):
    """``place`` names the map so that the file reads back with that very name."""
    text = (MAPS / "doorway.yaml").read_text().replace("name: doorway", 'name: "yes: 1 #"')
    world = _write(tmp_path, "odd.yaml", text)
    policies = tmp_path / "odd-policies.yaml"
    args = ["place", world, "--samples", "0", "--no-plots", "-o", str(policies)]
    placed = CliRunner().invoke(cli, args)
    assert placed.exit_code == 0, placed.output
    assert 'map: "yes: 1 #"\n' in policies.read_text()
    assert load_scenario(world, policies).map.name == "yes: 1 #"

"""File I/O: every problem reported, atomic writes with ordinary permissions."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from ballbotnav.errors import InputError
from ballbotnav.io.files import atomic_write, load_document, load_yaml
from ballbotnav.io.maps import load_map_scenario


def test_every_unknown_and_missing_field_is_reported(tmp_path: Path) -> None:
    path = tmp_path / "m.yaml"
    path.write_text(
        "bounds: [0, 0, 1, 1]\nfoo: 1\nbar: 2\nstart: {position: [0.5, 0.5], spin: 3}\ngoal: {}\n"
    )
    with pytest.raises(InputError) as err:
        load_document(path, "map")
    lines = {(p.field, p.message) for p in err.value.problems}
    assert ("foo", "unknown field") in lines and ("bar", "unknown field") in lines
    assert ("start.spin", "unknown field") in lines
    assert ("goal.position", "missing required field") in lines
    assert all(str(p).startswith(f"{path}: ") for p in err.value.problems)


def test_atomic_write_replaces_whole_files_with_umask_permissions(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "out.txt"
    atomic_write(target, "first")
    atomic_write(target, "second")
    assert target.read_text() == "second"
    assert [p.name for p in target.parent.iterdir()] == ["out.txt"]
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask


def test_a_policy_with_a_schema_error_still_gets_its_other_checks(tmp_path: Path) -> None:
    from ballbotnav.io.policies import load_policies

    path = tmp_path / "p.yaml"
    path.write_text(
        "defaults: {ellipsoid: [0.6, 0.5, 0.6, 0.45], cone_length: 1.0}\n"
        "policies:\n"
        "  - {id: A, type: stop, goal: [1], heading: 0, speed: 0.3}\n"
        "  - {id: A, type: flow, goal: [.nan, 1], heading: 0, speed: 0}\n"
    )
    with pytest.raises(InputError) as err:
        load_policies(path)
    fields = {p.field for p in err.value.problems}
    assert {"policies[0].goal", "policies[1].goal[0]"} <= fields
    assert {"policies[0].speed", "policies[1].speed", "policies[1].id"} <= fields


def test_exponents_without_a_dot_are_numbers(tmp_path: Path) -> None:
    """YAML 1.1 reads ``1e4`` as a string; a map must not fail with "expected number"."""
    path = tmp_path / "map.yaml"
    path.write_text("a: [1e4, -2E-3, 10, 1.5, '1e4']\n")
    assert load_yaml(path) == {"a": [1.0e4, -2.0e-3, 10, 1.5, "1e4"]}
    world = tmp_path / "world.yaml"
    world.write_text(
        "bounds: [0, 0, 1e1, 1e1]\nstart: {position: [1, 1]}\ngoal: {position: [9, 9]}\n"
        "scenario: {pushes: [{t: 1, force: [2e1, 0], duration: 5e-1}]}\n"
    )
    assert load_map_scenario(world)[1].pushes[0].fx == 20.0

"""Map and policy-placement files: loading, defaults, semantic checks, the bundled scenario."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest
import shapely

from ballbotnav.errors import InputError
from ballbotnav.io.files import data_path
from ballbotnav.io.maps import load_map
from ballbotnav.io.policies import load_policies
from ballbotnav.io.scenario import load_scenario


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_bundled_paper_map():
    world = load_map(data_path("maps", "paper.yaml"))
    assert world.name == "paper"
    assert np.array_equal(world.start_state, [0, 0, 0, 0])
    assert np.array_equal(world.goal_position, [10, 10])
    assert [o.id for o in world.obstacles] == ["A", "B"]
    assert [o.kind for o in world.obstacles] == ["polygon", "circle"]
    # Both obstacles block the straight line from the start to the goal.
    line = shapely.LineString([(0, 0), (10, 10)])
    assert all(line.intersects(o.shape) for o in world.obstacles)


def test_bundled_paper_policies():
    specs = load_policies(data_path("maps", "paper-policies.yaml"))
    assert 15 <= len(specs) <= 30
    by_id = {s.id: s for s in specs}
    assert by_id["S2"].ellipsoid == (0.6, 0.4, 0.4, 0.45) and by_id["S2"].cone_length == 1.0
    assert by_id["S2"].outer_scale == 1.75 and by_id["S2"].goal_set == (0.08, 0.08)
    # The start policies hold the start at rest, and stop policies stop: a wider a_du.
    for pid in ("S1", "N1"):
        assert by_id[pid].ellipsoid == (0.6, 0.4, 0.5, 0.45)
    for pid in ("G1", "G2"):
        assert by_id[pid].ellipsoid == (0.6, 0.4, 0.6, 0.45)
    assert by_id["G1"].kind == "stop" and by_id["G1"].speed == 0.0
    assert all(s.speed == 0.35 for s in specs if s.kind == "flow")


def test_map_defaults(tmp_path):
    path = write(
        tmp_path,
        "m.yaml",
        """
        bounds: [0, 0, 5, 5]
        start: {position: [1, 1]}
        goal: {position: [4, 4]}
        obstacles:
          - {polygon: [[2, 2], [3, 2], [3, 3], [2, 2]]}
          - {id: round, circle: {center: [1, 4], radius: 0.5}}
        """,
    )
    world = load_map(path)
    assert world.name == "m"
    assert world.robot_radius is None
    assert world.goal_tolerance == 0.05
    assert np.array_equal(world.start_velocity, [0, 0])
    # The default id is the index; a repeated closing point is dropped.
    assert [o.id for o in world.obstacles] == ["0", "round"]
    assert len(world.obstacles[0].core.exterior.coords) == 4
    circle = world.obstacle("round")
    assert circle.inflation == 0.5
    assert circle.shape.area == pytest.approx(np.pi * 0.25, rel=0.01)


def test_policy_defaults_merge_and_override(tmp_path):
    path = write(
        tmp_path,
        "p.yaml",
        """
        defaults: {ellipsoid: [0.6, 0.5, 0.6, 0.45], cone_length: 1.0, speed: 0.4}
        policies:
          - {id: a, type: flow, goal: [1, 2], heading: 90}
          - {id: b, type: flow, goal: [1, 3], heading: 0, speed: 0.2, outer_scale: 1.5,
             goal_set: [0.1, 0.02], cone_length: 0.7}
          - {id: c, type: stop, goal: [1, 4], heading: 0, speed: 0}
        """,
    )
    a, b, c = load_policies(path)
    assert (a.speed, a.outer_scale, a.goal_set, a.cone_length) == (0.4, 1.75, (0.08, 0.08), 1.0)
    assert (b.speed, b.outer_scale, b.goal_set, b.cone_length) == (0.2, 1.5, (0.1, 0.02), 0.7)
    assert c.speed == 0.0
    assert a.goal == (1.0, 2.0) and a.heading == 90.0


def test_every_problem_of_both_files_is_reported(tmp_path):
    m = write(
        tmp_path,
        "m.yaml",
        """
        bounds: [5, 0, 0, 5]
        start: {position: [1, 1]}
        goal: {position: [4, 4]}
        obstacles:
          - {id: x, circle: {center: [0, 0], radius: 2}}
          - {id: x, polygon: [[0, 0], [1, 1], [1, 0], [0, 1]]}
        """,
    )
    p = write(
        tmp_path,
        "p.yaml",
        """
        policies:
          - {id: a, type: flow, goal: [1, 2], heading: 90}
          - {id: a, type: stop, goal: [1, 2], heading: 90, speed: 0.3}
        """,
    )
    with pytest.raises(InputError) as info:
        load_scenario(m, p)
    found = {(pr.source, pr.field) for pr in info.value.problems}
    assert found == {
        (str(m), "bounds"),
        (str(m), "obstacles[1].id"),
        (str(m), "obstacles[1].polygon"),
        (str(m), "start.position"),
        (str(p), "policies[0].ellipsoid"),
        (str(p), "policies[0].cone_length"),
        (str(p), "policies[0].speed"),
        (str(p), "policies[1].id"),
        (str(p), "policies[1].ellipsoid"),
        (str(p), "policies[1].cone_length"),
        (str(p), "policies[1].speed"),
    }


def test_bundled_data_is_found_by_data_path():
    assert data_path("maps", "paper.yaml").is_file()
    assert data_path("maps", "paper-policies.yaml").is_file()
    for name in ("map", "policies", "plan", "check"):
        assert data_path("schemas", f"{name}.schema.json").is_file()


def test_json_and_yaml_flow_documents_load_alike(tmp_path):
    yaml_path = data_path("maps", "paper-policies.yaml")
    import yaml

    document = yaml.safe_load(yaml_path.read_text())
    as_json = tmp_path / "p.json"
    as_json.write_text(json.dumps(document))
    assert load_policies(as_json) == load_policies(yaml_path)
    # A YAML flow mapping starts like JSON but is not: the YAML parser takes it.
    flow = tmp_path / "flow.yaml"
    flow.write_text(
        "{policies: [{id: a, type: stop, goal: [1, 2], heading: 0,"
        " ellipsoid: [1, 1, 1, 1], cone_length: 1}]}\n"
    )
    (spec,) = load_policies(flow)
    assert spec.id == "a" and spec.goal == (1.0, 2.0)


def test_a_repeated_id_is_reported_even_when_its_obstacle_has_another_problem(tmp_path):
    path = tmp_path / "map.yaml"
    path.write_text(
        "bounds: [0, 0, 10, 10]\nstart: {position: [1, 1]}\ngoal: {position: [9, 9]}\n"
        "obstacles:\n  - {id: a, polygon: [[1, 2], [3, 4]]}\n"
        "  - {id: a, circle: {center: [5, 5], radius: -1}}\n"
    )
    with pytest.raises(InputError) as info:
        load_map(path)
    fields = [p.field for p in info.value.problems]
    assert "obstacles[1].id" in fields and len(fields) == 3, fields


def test_the_builtin_policy_defaults_are_one_frozen_record_loading_and_placement_share(tmp_path):
    """BUILTIN_DEFAULTS was a mutable module dict, and placement repeated its numbers."""
    import dataclasses

    from ballbotnav.geometry.policy_spec import POLICY_DEFAULTS
    from ballbotnav.io import policies
    from ballbotnav.placement.shapes import shape

    with pytest.raises(dataclasses.FrozenInstanceError):
        POLICY_DEFAULTS.outer_scale = 3.0  # type: ignore[misc]
    assert not hasattr(policies, "BUILTIN_DEFAULTS")
    path = write(
        tmp_path,
        "p.yaml",
        """
        policies:
          - {id: A, type: flow, goal: [1, 0], heading: 0, speed: 0.3, ellipsoid: [1, 1, 1, 1],
             cone_length: 1}
        """,
    )
    (spec,) = load_policies(path)
    assert (spec.outer_scale, spec.goal_set) == (
        POLICY_DEFAULTS.outer_scale,
        POLICY_DEFAULTS.goal_set,
    )
    full = shape(0, "flow", 0.35)  # the paper shape, at full size
    assert full.outer_scale == POLICY_DEFAULTS.outer_scale
    assert full.goal_set == POLICY_DEFAULTS.goal_set


def _random_policy_document(rng: np.random.Generator) -> dict:
    """A policy document whose fields come from the defaults or the policy, at random; now
    and then one semantic mistake (a repeated id, a stop with a speed, a flow without one,
    a missing cone length)."""
    defaults = {"ellipsoid": [0.6, 0.5, 0.6, 0.45]}
    if rng.random() < 0.7:
        defaults["cone_length"] = 1
    if rng.random() < 0.5:
        defaults["speed"] = float(rng.choice([0.2, 0.35]))
    if rng.random() < 0.5:
        defaults["goal_set"] = [0.05, 0.04]
    policies = []
    for k in range(30):
        kind = "stop" if rng.random() < 0.3 else "flow"
        item = {"id": f"p{k}", "type": kind, "goal": [int(k), float(rng.uniform(-9, 9))],
                "heading": float(rng.integers(-180, 180))}  # fmt: skip
        for key, value in [("ellipsoid", [0.5, 0.4, 0.5, 0.4]), ("cone_length", 0.8),
                           ("outer_scale", 1.5), ("goal_set", [0.1, 0.1])]:  # fmt: skip
            if rng.random() < 0.3:
                item[key] = value
        if kind == "flow" and ("speed" not in defaults or rng.random() < 0.3):
            item["speed"] = float(rng.choice([0.1, 0.3, 1]))
        if kind == "stop" and rng.random() < 0.2:
            item["speed"] = 0
        policies.append(item)
    mistake = rng.integers(0, 8)
    if mistake == 0:
        policies[5]["id"] = "p3"
    elif mistake == 1:
        policies[7] = {**policies[7], "type": "stop", "speed": 0.3}
    elif mistake == 2 and "speed" not in defaults:
        policies[9] = {k: v for k, v in policies[9].items() if k != "speed"} | {"type": "flow"}
    elif mistake == 3 and "cone_length" not in defaults:
        policies[2].pop("cone_length", None)
    return {"defaults": defaults, "policies": policies}


def test_policies_built_a_field_at_a_time_are_those_built_one_by_one() -> None:
    """The column-wise build of a valid file gives the specs the policy-by-policy pass gives
    (the same values and types), and a file with a semantic mistake gets that pass's
    messages."""
    from ballbotnav.io import policies

    rng = np.random.default_rng(11)
    built = refused = 0
    for _ in range(200):
        document = _random_policy_document(rng)
        fast = policies._build_valid(document)
        try:
            with pytest.MonkeyPatch.context() as patch:  # the policy-by-policy pass alone
                patch.setattr(policies, "_build_valid", lambda document: None)
                slow = policies.policies_from_document(document, "p.yaml")
        except InputError as exc:
            assert fast is None and exc.problems
            refused += 1
            continue
        assert fast is not None
        assert [vars(s) for s in fast] == [vars(s) for s in slow]
        assert [[type(v) for v in vars(s).values()] for s in fast] == [
            [type(v) for v in vars(s).values()] for s in slow
        ]
        built += 1
    assert built > 100 and refused > 20

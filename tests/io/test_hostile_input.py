"""Hostile input, one test per class (issue 12 §1): every failure is an InputError with one
problem per issue, naming the file and the field; nothing hangs, crashes or quotes 100 kB."""

from __future__ import annotations

import json
import os
import signal
import textwrap
import warnings
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.errors import InputError
from ballbotnav.io.files import data_path, load_yaml, validate
from ballbotnav.io.maps import load_map, load_map_scenario
from ballbotnav.io.parsing import MAX_DEPTH
from ballbotnav.io.policies import load_policies
from ballbotnav.io.robot import load_robot
from ballbotnav.io.scenario import load_scenario

MAP = {
    "bounds": [0, 0, 10, 10],
    "start": {"position": [1, 1]},
    "goal": {"position": [9, 9]},
    "obstacles": [{"id": "A", "circle": {"center": [5, 5], "radius": 1}}],
    "scenario": {
        "random_pushes": {"count": 2},
        "pushes": [{"t": 1, "force": [5, 0], "duration": 1}],
    },
}
POLICIES = {
    "defaults": {"ellipsoid": [0.6, 0.5, 0.6, 0.45], "cone_length": 1.0, "speed": 0.3},
    "policies": [
        {"id": "P1", "type": "flow", "goal": [2, 1], "heading": 0},
        {"id": "P2", "type": "stop", "goal": [9, 9], "heading": 90},
    ],
}
HUGE = "1" + "0" * 400  # no float holds it
PAST_INT_LIMIT = "9" * 5000  # past Python's int() digit limit (4300)


def problems_of(call, *args):
    with pytest.raises(InputError) as info:
        call(*args)
    return [(p.source, p.field, p.message) for p in info.value.problems]


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def with_literal(document: dict, keys: list, literal: str, as_json: bool) -> str:
    """The document as text with the number at ``keys`` replaced by a raw literal."""
    doc = json.loads(json.dumps(document))
    target = doc
    for key in keys[:-1]:
        target = target[key]
    target[keys[-1]] = "@@LITERAL@@"
    text = json.dumps(doc) if as_json else yaml.safe_dump(doc, sort_keys=False)
    return text.replace('"@@LITERAL@@"', literal).replace("'@@LITERAL@@'", literal)


NUMBER_FIELDS = [
    ("map", ["bounds", 2], "bounds[2]"),
    ("map", ["obstacles", 0, "circle", "radius"], "obstacles[0].circle.radius"),
    ("map", ["scenario", "random_pushes", "count"], "scenario.random_pushes.count"),
    ("map", ["scenario", "pushes", 0, "t"], "scenario.pushes[0].t"),
    ("policies", ["policies", 1, "heading"], "policies[1].heading"),
    ("policies", ["defaults", "cone_length"], "defaults.cone_length"),
    ("robot", ["body", "mass"], "body.mass"),
    ("robot", ["control", "rate"], "control.rate"),
]


@pytest.mark.parametrize(
    "literal", [HUGE, "-" + HUGE, PAST_INT_LIMIT, "1e400"], ids=["e400", "-e400", "9x5000", "1e400"]
)
@pytest.mark.parametrize("as_json", [False, True], ids=["yaml", "json"])
@pytest.mark.parametrize(
    ("kind", "keys", "field"), NUMBER_FIELDS, ids=[f[2] for f in NUMBER_FIELDS]
)
def test_numbers_too_large_for_a_float(tmp_path, kind, keys, field, literal, as_json):
    base = {
        "map": MAP,
        "policies": POLICIES,
        "robot": {"body": {"mass": 50}, "control": {"rate": 500}},
    }
    path = write(
        tmp_path,
        f"f.{'json' if as_json else 'yaml'}",
        with_literal(base[kind], keys, literal, as_json),
    )
    loader = {"map": load_map_scenario, "policies": load_policies, "robot": load_robot}[kind]
    assert problems_of(loader, path) == [(str(path), field, "must be a finite number")]


def test_a_huge_integer_where_a_string_belongs_is_a_type_error(tmp_path):
    path = write(tmp_path, "p.yaml", with_literal(POLICIES, ["policies", 0, "id"], HUGE, False))
    assert problems_of(load_policies, path) == [
        (str(path), "policies[0].id", "expected string, got number")
    ]


def test_recursive_alias(tmp_path):
    path = write(tmp_path, "m.yaml", "bounds: &a [0, 0, *a, 1]\nstart: {position: [1, 1]}\n")
    (problem,) = problems_of(load_map, path)
    assert problem[:2] == (str(path), "bounds[2]") and "recursive alias *a" in problem[2]


def test_alias_bomb_is_refused_before_it_is_expanded(tmp_path):
    lines = ['a: &a ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for level in range(1, 12):  # 10^12 strings once expanded
        prev, name = chr(ord("a") + level - 1), chr(ord("a") + level)
        lines.append(f"{name}: &{name} [{', '.join(['*' + prev] * 10)}]")
    path = write(tmp_path, "bomb.yaml", "\n".join(lines) + "\n")
    (problem,) = problems_of(load_map, path)
    assert problem[0] == str(path) and "alias bomb" in problem[2]


def test_ordinary_aliases_and_merge_keys_still_work(tmp_path):
    path = write(
        tmp_path,
        "p.yaml",
        textwrap.dedent("""\
            shape: &shape {ellipsoid: [0.6, 0.5, 0.6, 0.45], cone_length: 1.0}
            policies:
              - {<<: *shape, id: a, type: stop, goal: [1, 2], heading: 0}
              - {<<: *shape, id: b, type: stop, goal: [1, 3], heading: 0, cone_length: 2}
            """),
    )
    doc = load_yaml(path)
    assert doc["policies"][0]["ellipsoid"] == [0.6, 0.5, 0.6, 0.45]
    assert doc["policies"][1]["cone_length"] == 2  # an explicit key wins over the merged one
    doc.pop("shape")
    path.write_text(json.dumps(doc))
    a, b = load_policies(path)
    assert (a.cone_length, b.cone_length) == (1.0, 2.0)


@pytest.mark.parametrize(
    "text",
    [
        "[" * 100_000 + "]" * 100_000,
        "bounds: " + "[" * 100_000 + "]" * 100_000,
        "- " * 100_000 + "x\n",
        "".join(f"{'  ' * i}k{i}:\n" for i in range(200)) + "  " * 200 + "v\n",
    ],
    ids=["flow", "in-a-field", "block-sequence", "block-mapping"],
)
@pytest.mark.parametrize("suffix", ["yaml", "json"])
def test_deep_nesting(tmp_path, text, suffix):
    path = write(tmp_path, f"deep.{suffix}", text)
    (problem,) = problems_of(load_map, path)
    assert problem[0] == str(path)
    assert problem[2] in (f"nested deeper than {MAX_DEPTH} levels",) or "syntax error" in problem[2]


def test_json_nested_just_under_the_parsers_limit_is_refused_by_the_schema(tmp_path):
    path = write(tmp_path, "m.json", json.dumps({**MAP, "bounds": [[[[[[[[[0]]]]]]]]] * 4}))
    assert problems_of(load_map, path) == [
        (str(path), f"bounds[{i}]", "expected number, got list") for i in range(4)
    ]


@pytest.fixture
def alarm():
    """Fail, instead of hanging the run, when a call blocks for 10 s (e.g. opening a FIFO)."""

    def ring(signum, frame):
        raise TimeoutError("the call blocked")

    previous = signal.signal(signal.SIGALRM, ring)
    signal.alarm(10)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs and SIGALRM")
def test_paths_that_are_not_regular_files(tmp_path, alarm):
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    policies = str(data_path("maps", "paper-policies.yaml"))
    kinds = ((fifo, "a FIFO"), ("/dev/zero", "a character device"), (tmp_path, "a directory"))
    for path, kind in kinds:
        result = CliRunner().invoke(cli, ["check-domains", str(path), policies])
        assert result.exit_code == 2, result.output
        assert result.stderr == f"error: {path}: not a regular file ({kind})\n"
        assert problems_of(load_map, path) == [(str(path), "", f"not a regular file ({kind})")]


@pytest.mark.parametrize(
    ("args", "role"),
    [(["", "P"], "MAP"), (["M", ""], "POLICIES"), (["M", "P", "--robot", ""], "--robot")],
)
def test_an_empty_path_names_its_argument(args, role):
    paths = {
        "M": str(data_path("maps", "paper.yaml")),
        "P": str(data_path("maps", "paper-policies.yaml")),
    }
    result = CliRunner().invoke(cli, ["check-domains", *[paths.get(a, a) for a in args]])
    assert result.exit_code == 2
    # The CLI refuses it as a usage error naming the argument, before reading any file; the
    # library's own message is tested below.
    assert f"Invalid value for '{role}': empty path" in result.stderr


@pytest.mark.parametrize("role", ["MAP", "POLICIES", "--robot"])
def test_the_library_names_an_empty_path_s_argument(role):
    paths = [str(data_path("maps", "paper.yaml")), str(data_path("maps", "paper-policies.yaml"))]
    paths.append(None)
    paths[["MAP", "POLICIES", "--robot"].index(role)] = ""
    with pytest.raises(InputError) as info:
        load_scenario(*paths)
    assert [str(p) for p in info.value.problems] == [f"{role}: empty path: give a file name"]


def test_library_roles_are_the_callers_names():
    with pytest.raises(InputError) as info:
        load_scenario("", "", "", roles=("map_path", "policies_path", "robot_path"))
    assert [p.source for p in info.value.problems] == ["map_path", "policies_path", "robot_path"]


@pytest.mark.parametrize("suffix", ["yaml", "json"])
def test_duplicate_keys(tmp_path, suffix):
    if suffix == "yaml":
        text = textwrap.dedent("""\
            bounds: [0, 0, 10, 10]
            start: {position: [1, 1]}
            goal: {position: [9, 9]}
            bounds: [0, 0, 5, 5]
            obstacles:
              - {id: A, circle: {center: [5, 5], radius: 1}, id: B}
            """)
    else:
        text = (
            '{"bounds": [0, 0, 10, 10], "start": {"position": [1, 1]},'
            ' "goal": {"position": [9, 9]}, "bounds": [0, 0, 5, 5],'
            ' "obstacles": [{"id": "A", "circle": {"center": [5, 5], "radius": 1}, "id": "B"}]}'
        )
    path = write(tmp_path, f"m.{suffix}", text)
    assert problems_of(load_map, path) == [
        (str(path), "bounds", "duplicate key 'bounds'"),
        (str(path), "obstacles[0].id", "duplicate key 'id'"),
    ]


def test_duplicate_keys_in_a_policy_among_many(tmp_path):
    items = [
        f'{{"id": "P{i}", "type": "stop", "goal": [{i}, 0], "heading": 0}}' for i in range(300)
    ]
    items[250] = '{"id": "X", "type": "stop", "goal": [1, 0], "heading": 0, "heading": 5}'
    text = (
        '{"defaults": {"ellipsoid": [1, 1, 1, 1], "cone_length": 1}, "policies": ['
        + ", ".join(items)
        + "]}"
    )
    path = write(tmp_path, "p.json", text)
    assert problems_of(load_policies, path) == [
        (str(path), "policies[250].heading", "duplicate key 'heading'")
    ]


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("5", "expected mapping, got number"),
        ("x" * 100_000, "expected mapping, got string"),
        ("[1, 2]", "expected mapping, got list"),
        ("null", "expected mapping, got null"),
    ],
    ids=["number", "100kB-string", "list", "null"],
)
def test_a_non_mapping_where_a_mapping_belongs_gets_one_line(tmp_path, value, message):
    head = "bounds: [0, 0, 10, 10]\nstart: {position: [1, 1]}\ngoal: {position: [9, 9]}\n"
    text = f"{head}obstacles:\n  - {value}\n"
    path = write(tmp_path, "m.yaml", text)
    assert problems_of(load_map, path) == [(str(path), "obstacles[0]", message)]
    start = write(
        tmp_path,
        "s.yaml",
        text.replace("{position: [1, 1]}", value).replace("obstacles:\n  - " + value + "\n", ""),
    )
    assert problems_of(load_map, start) == [(str(start), "start", message)]


def test_messages_never_quote_a_huge_value(tmp_path):
    big = "y" * 100_000
    policies = json.loads(json.dumps(POLICIES))
    policies["policies"][0]["type"] = big
    policies["policies"][1]["id"] = policies["policies"][0]["id"] = big
    path = write(tmp_path, "p.json", json.dumps(policies))
    problems = problems_of(load_policies, path)
    assert {(p[1], p[2][:20]) for p in problems} == {
        ("policies[0].id", "must be at most 100 "),
        ("policies[0].type", "must be one of flow,"),
        ("policies[1].id", "must be at most 100 "),
    }
    assert all(len(message) < 200 for _, _, message in problems)
    map_doc = {**MAP, "bounds": [0, 0, 10, big]}
    path = write(tmp_path, "m.json", json.dumps(map_doc))
    assert all(len(p[2]) < 200 for p in problems_of(load_map, path))


def test_validate_keeps_the_old_messages_for_a_large_file():
    """The fast path (a compiled predicate, jsonschema only for what it refuses) reports
    what jsonschema reports, at the right indices."""
    doc = {
        "defaults": POLICIES["defaults"],
        "policies": [dict(POLICIES["policies"][0], id=f"P{i}") for i in range(5000)],
    }
    doc["policies"][1234]["goal"] = [1]
    doc["policies"][4321]["type"] = "hover"
    doc["policies"][4999]["colour"] = "red"
    assert [(p.field, p.message) for p in validate(doc, "policies", "f")] == [
        ("policies[1234].goal", "needs exactly 2 values, got 1"),
        ("policies[4321].type", "must be one of flow, stop, got 'hover'"),
        ("policies[4999].colour", "unknown field"),
    ]


@pytest.mark.parametrize(
    ("robot", "field", "message"),
    [
        ("ball: {mass: 1e300}", "ball.mass", "must be <= 1000, got 1e+300"),
        ("ball: {mass: 0}", "ball.mass", "must be >= 0.01, got 0"),
        ("body: {inertia: [1, -1, 1]}", "body.inertia[1]", "must be >= 1e-06, got -1"),
        ("control: {gains: {balance: {p: 1e12}}}", "control.gains.balance.p", "must be <= 1000000"),
        ("friction: {enabled: true, viscous: 1e9}", "friction.viscous", "must be <= 10000"),
        ("control: {rate: 100000}", "control.rate", "must be <= 10000, got 100000"),
        ("control: {gains: {balance: {p: 1e5}}}", "control.gains.balance.p", "too fast for RK4"),
        ("friction: {enabled: true, viscous: 5000}", "friction.viscous", "too fast for RK4"),
        ("control: {rate: 10, gains: {balance: {d: 5000}}}", "control.gains.balance.d", "too fast"),
        ("body: {mass: 5, com_height: 3}", "body", "does not balance this robot"),
        ("control: {gains: {balance: {p: 5}}}", "control.gains.balance.p", "unstable pole"),
        ("control: {gains: {tracking: {p: -1}}}", "control.gains.tracking.p", "unstable pole"),
        (  # the flipped sign is the cause, not the 10 % larger balance gain
            "control: {gains: {balance: {p: 550}, tracking: {p: 0.2}}}",
            "control.gains.tracking.p",
            "unstable pole",
        ),
    ],
)
def test_robot_parameters_that_make_the_model_meaningless(tmp_path, robot, field, message):
    path = write(tmp_path, "robot.yaml", robot + "\n")
    ((source, got_field, got),) = problems_of(load_robot, path)
    assert (source, got_field) == (str(path), field)
    assert message in got


def test_the_rk4_check_matches_rk4_on_the_closed_loop():
    """The check's limit is RK4's: on the linearized closed loop it diverges just past it."""
    from dataclasses import replace

    import numpy as np

    from ballbotnav.dynamics.params import RobotParams
    from ballbotnav.io.robot import _closed_loop_matrix, fastest_pole

    base = RobotParams()
    stiff = replace(base, friction=True, viscous_friction=3000.0)
    pole = fastest_pole(stiff)
    a = _closed_loop_matrix(stiff, "xz")
    values, vectors = np.linalg.eig(a)
    fast = vectors[:, np.argmax(abs(values))]  # the mode the check is about
    assert abs(values).max() == pytest.approx(pole)
    for factor, grows in ((0.98, False), (1.02, True)):
        dt = factor * 2.785 / pole
        step, term = np.eye(5), np.eye(5)
        for k in range(1, 5):  # one RK4 step of x' = A x is the 4th-order Taylor polynomial
            term = term @ a * dt / k
            step = step + term
        growth = np.linalg.norm(step @ fast) / np.linalg.norm(fast)
        assert (growth > 1.0) == grows
    # The default robot's poles are those its gains were designed for (ControllerGains).
    poles = np.sort_complex(np.linalg.eigvals(_closed_loop_matrix(base, "xz")))
    assert np.allclose(poles, [-17.1, -3.32 - 1.39j, -3.32 + 1.39j, -1.88, -0.04], atol=0.02)


def test_bad_input_through_the_cli_is_exit_2_without_traceback(tmp_path):
    path = write(
        tmp_path, "m.yaml", with_literal(MAP, ["bounds", 2], HUGE, False) + "name: x\nname: y\n"
    )
    result = CliRunner().invoke(
        cli, ["check-domains", str(path), str(data_path("maps", "paper-policies.yaml"))]
    )
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert result.stderr.splitlines() == [
        f"error: {path}: bounds[2]: must be a finite number",
        f"error: {path}: name: duplicate key 'name'",
    ]


def test_finite_but_absurd_coordinates_are_refused_without_warnings(tmp_path):
    """1e308 m is finite, but the geometry overflows on it (shapely warns): the schema bounds
    every coordinate, length and time to 10^6."""
    doc = json.loads(json.dumps(MAP))
    doc["obstacles"][0]["circle"] = {"center": [1e308, 0], "radius": 1e308}
    doc["scenario"]["pushes"][0]["t"] = 1e308
    path = write(tmp_path, "m.json", json.dumps(doc))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        problems = problems_of(load_map_scenario, path)
    assert [(field, message) for _, field, message in problems] == [
        ("obstacles[0].circle.center[0]", "must be <= 1000000, got 1e+308"),
        ("obstacles[0].circle.radius", "must be <= 1000000, got 1e+308"),
        ("scenario.pushes[0].t", "must be <= 1000000, got 1e+308"),
    ]


def test_a_huge_unknown_key_is_cut_in_the_field(tmp_path):
    doc = {**MAP, "k" * 100_000: 1}
    path = write(tmp_path, "m.json", json.dumps(doc))
    assert problems_of(load_map, path) == [(str(path), "k" * 37 + "...", "unknown field")]


@pytest.mark.parametrize(
    ("text", "field"),
    [
        ("bounds: !!set {a, b}\n", "bounds"),
        ("start: !!python/object:os.system {position: [1, 1]}\n", "start"),
        ("start: {position: !!python/name:os.system [1, 1]}\n", "start.position"),
        ("name: !!binary aGVsbG8=\n", "name"),
    ],
)
def test_tags_other_than_the_standard_ones_are_refused(tmp_path, text, field):
    path = write(tmp_path, "m.yaml", text)
    ((source, got_field, message),) = problems_of(load_map, path)
    assert (source, got_field) == (str(path), field) and message.startswith("unsupported YAML tag")

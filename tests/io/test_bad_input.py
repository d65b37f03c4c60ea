"""Bad input never crashes: exit 2, one ``error: FILE: FIELD: message`` line per problem,
no traceback, no output files — for ``plan`` and ``check-domains`` alike."""

from __future__ import annotations

import re
import textwrap

import pytest
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.io.files import data_path

GOOD_MAP = """\
bounds: [0, 0, 10, 10]
start: {position: [1, 1]}
goal: {position: [9, 9]}
obstacles:
  - {id: A, polygon: [[4, 4], [6, 4], [6, 6]]}
"""
GOOD_POLICIES = """\
defaults: {ellipsoid: [0.6, 0.5, 0.6, 0.45], cone_length: 1.0, speed: 0.3}
policies:
  - {id: P1, type: flow, goal: [2, 1], heading: 0}
  - {id: P2, type: stop, goal: [9, 9], heading: 90}
"""

# (case id, which file is bad, its text, [(field, part of the message)])
CASES = [
    ("yaml-syntax", "map", "bounds: [0, 0, 10\n", [("", "YAML syntax error at line 2")]),
    ("not-a-mapping", "map", "- 1\n- 2\n", [("", "expected mapping, got list")]),
    ("empty-file", "policies", "", [("", "expected mapping, got null")]),
    (
        "missing-start",
        "map",
        GOOD_MAP.replace("start: {position: [1, 1]}\n", ""),
        [("start", "missing: give it in the map file (start: position) or --start X,Y")],
    ),
    (
        "bounds-type",
        "map",
        GOOD_MAP.replace("[0, 0, 10, 10]", "big"),
        [("bounds", "expected list, got string")],
    ),
    (
        "bounds-count",
        "map",
        GOOD_MAP.replace("[0, 0, 10, 10]", "[0, 0, 10]"),
        [("bounds", "needs exactly 4 values, got 3")],
    ),
    (
        "bounds-order",
        "map",
        GOOD_MAP.replace("[0, 0, 10, 10]", "[10, 0, 0, 10]"),
        [("bounds", "xmin < xmax")],
    ),
    (
        "two-point-polygon",
        "map",
        GOOD_MAP.replace("[[4, 4], [6, 4], [6, 6]]", "[[4, 4], [6, 4]]"),
        [("obstacles[0].polygon", "needs at least 3 points, got 2")],
    ),
    (
        "self-intersecting",
        "map",
        GOOD_MAP.replace("[[4, 4], [6, 4], [6, 6]]", "[[4, 4], [6, 6], [6, 4], [4, 6]]"),
        [("obstacles[0].polygon", "not a simple polygon: self-intersection at (5, 5)")],
    ),
    (
        "flat-polygon",
        "map",
        GOOD_MAP.replace("[[4, 4], [6, 4], [6, 6]]", "[[4, 4], [5, 5], [6, 6]]"),
        [("obstacles[0].polygon", "not a simple polygon")],
    ),
    (
        "negative-radius",
        "map",
        GOOD_MAP.replace(
            "{id: A, polygon: [[4, 4], [6, 4], [6, 6]]}",
            "{id: A, circle: {center: [5, 5], radius: -1}}",
        ),
        [("obstacles[0].circle.radius", "must be > 0, got -1")],
    ),
    (
        "nan",
        "map",
        GOOD_MAP.replace("position: [1, 1]", "position: [.nan, 1]"),
        [("start.position[0]", "must be a finite number")],
    ),
    (
        "infinite",
        "policies",
        GOOD_POLICIES.replace("goal: [2, 1]", "goal: [.inf, 1]"),
        [("policies[0].goal[0]", "must be a finite number")],
    ),
    (
        "duplicate-obstacle-id",
        "map",
        GOOD_MAP + "  - {id: A, circle: {center: [2, 8], radius: 1}}\n",
        [("obstacles[1].id", "duplicate id 'A' (also obstacles[0])")],
    ),
    (
        "start-outside-bounds",
        "map",
        GOOD_MAP.replace("position: [1, 1]", "position: [-1, 1]"),
        [("start.position", "lies outside the bounds")],
    ),
    (
        "goal-inside-obstacle",
        "map",
        GOOD_MAP.replace("position: [9, 9]", "position: [5.8, 4.5]"),
        [("goal.position", "lies inside obstacle A")],
    ),
    (
        "velocity-nan",
        "map",
        GOOD_MAP.replace("[6, 6]]}", "[6, 6]], velocity: [.nan, 0]}"),
        [("obstacles[0].velocity[0]", "must be a finite number")],
    ),
    (
        "velocity-three-numbers",
        "map",
        GOOD_MAP.replace("[6, 6]]}", "[6, 6]], velocity: [0.1, 0, 0]}"),
        [("obstacles[0].velocity", "needs exactly 2 values, got 3")],
    ),
    (
        "velocity-string",
        "map",
        GOOD_MAP.replace("[6, 6]]}", "[6, 6]], velocity: fast}"),
        [("obstacles[0].velocity", "expected list, got string")],
    ),
    (
        "start-inside-moving-obstacle",
        "map",
        GOOD_MAP.replace(
            "{id: A, polygon: [[4, 4], [6, 4], [6, 6]]}",
            "{id: A, circle: {center: [1.2, 1], radius: 0.5}, velocity: [0.3, 0]}",
        ),
        [("start.position", "lies inside obstacle A")],
    ),
    ("unknown-map-key", "map", GOOD_MAP + "colour: red\n", [("colour", "unknown field")]),
    (
        "scenario-problems",
        "map",
        GOOD_MAP
        + "scenario:\n"
        + "  pushes: [{t: -1, force: [20, 0], duration: 0.5}, {t: 3, force: [1, 2]}]\n"
        + "  random_pushes: {count: 2, force: [40, 10]}\n"
        + "  sensor_noise: {angle: 0.001}\n"
        + "  model_error: 1.5\n"
        + "  wind: 3\n",
        [
            ("scenario.model_error", "must be <= 0.9, got 1.5"),
            ("scenario.pushes[0].t", "must be >= 0, got -1"),
            ("scenario.pushes[1].duration", "missing required field"),
            ("scenario.sensor_noise.rate", "missing required field"),
            ("scenario.wind", "unknown field"),
            ("scenario.random_pushes.force", "needs lo <= hi, got [40, 10]"),
        ],
    ),
    (
        "polygon-and-circle",
        "map",
        GOOD_MAP.replace(
            "polygon: [[4, 4], [6, 4], [6, 6]]",
            "polygon: [[4, 4], [6, 4], [6, 6]], circle: {center: [1, 1], radius: 1}",
        ),
        [("obstacles[0]", "needs exactly one of polygon, circle")],
    ),
    (
        "zero-tolerance",
        "map",
        GOOD_MAP.replace("{position: [9, 9]}", "{position: [9, 9], tolerance: 0}"),
        [("goal.tolerance", "must be > 0, got 0")],
    ),
    (
        "policies-not-a-list",
        "policies",
        "policies: {id: P1}\n",
        [("policies", "expected list, got mapping")],
    ),
    (
        "stop-with-speed",
        "policies",
        GOOD_POLICIES.replace("heading: 90}", "heading: 90, speed: 0.3}"),
        [("policies[1].speed", "a stop policy ends at rest")],
    ),
    (
        "flow-speed-zero",
        "policies",
        GOOD_POLICIES.replace("heading: 0}", "heading: 0, speed: 0}"),
        [("policies[0].speed", "a flow policy needs an exit speed > 0, got 0")],
    ),
    (
        "negative-semi-axis",
        "policies",
        GOOD_POLICIES.replace("ellipsoid: [0.6, 0.5,", "ellipsoid: [0.6, -0.5,"),
        [("defaults.ellipsoid[1]", "must be > 0, got -0.5")],
    ),
    (
        "outer-scale-below-one",
        "policies",
        GOOD_POLICIES.replace("heading: 0}", "heading: 0, outer_scale: 0.9}"),
        [("policies[0].outer_scale", "must be >= 1, got 0.9")],
    ),
    (
        "duplicate-policy-id",
        "policies",
        GOOD_POLICIES.replace("id: P2", "id: P1"),
        [("policies[1].id", "duplicate id 'P1' (also policies[0])")],
    ),
    (
        "unknown-type",
        "policies",
        GOOD_POLICIES.replace("type: stop", "type: hover"),
        [("policies[1].type", "must be one of flow, stop, got 'hover'")],
    ),
    (
        "heading-string",
        "policies",
        GOOD_POLICIES.replace("heading: 0}", "heading: east}"),
        [("policies[0].heading", "expected number, got string")],
    ),
    (
        "integer-id",
        "policies",
        GOOD_POLICIES.replace("id: P1", "id: 1"),
        [("policies[0].id", "expected string, got number")],
    ),
    (
        "no-ellipsoid-anywhere",
        "policies",
        GOOD_POLICIES.replace("ellipsoid: [0.6, 0.5, 0.6, 0.45], ", ""),
        [
            ("policies[0].ellipsoid", "missing (give it here or in defaults)"),
            ("policies[1].ellipsoid", "missing (give it here or in defaults)"),
        ],
    ),
    (
        "unknown-policy-key",
        "policies",
        GOOD_POLICIES.replace("heading: 0}", "heading: 0, colour: red}"),
        [("policies[0].colour", "unknown field")],
    ),
    (
        "goal-three-numbers",
        "policies",
        GOOD_POLICIES.replace("goal: [2, 1]", "goal: [2, 1, 0]"),
        [("policies[0].goal", "needs exactly 2 values, got 3")],
    ),
    ("no-policies", "policies", "policies: []\n", [("policies", "must not be empty")]),
    ("missing-file", "policies", None, [("", "cannot read file")]),
]
LINE = re.compile(r"^error: (?P<file>[^:]+): (?:(?P<field>[\w.\[\]]+): )?(?P<message>.+)$")


def run(tmp_path, map_text, policies_text, command="plan"):
    paths = {}
    for kind, text in (("map", map_text), ("policies", policies_text)):
        paths[kind] = tmp_path / f"{kind}.yaml"
        if text is not None:
            paths[kind].write_text(textwrap.dedent(text))
    out = tmp_path / "out"
    args = [command, str(paths["map"]), str(paths["policies"])]
    if command == "plan":
        args += ["-o", str(out)]
    return CliRunner().invoke(cli, args), paths, out


def parse(stderr):
    lines = stderr.splitlines()
    parsed = [LINE.match(line) for line in lines]
    assert all(parsed), f"malformed error lines: {lines}"
    return [(m["file"], m["field"] or "", m["message"]) for m in parsed]


def test_there_are_at_least_twenty_distinct_cases():
    assert len({c[0] for c in CASES}) == len(CASES) >= 20


@pytest.mark.parametrize(("case", "bad", "text", "expected"), CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("command", ["plan", "check-domains"])
def test_bad_input(tmp_path, command, case, bad, text, expected):
    texts = {"map": GOOD_MAP, "policies": GOOD_POLICIES, bad: text}
    result, paths, out = run(tmp_path, texts["map"], texts["policies"], command)
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert "Traceback" not in result.output
    assert result.stdout == ""
    problems = parse(result.stderr)
    assert len(problems) == len(expected), problems
    for (file, field, message), (want_field, want_message) in zip(problems, expected, strict=True):
        assert file == str(paths[bad])
        assert field == want_field
        assert want_message in message
    assert not out.exists()


def test_every_problem_of_every_file_is_reported(tmp_path):
    bad_map = textwrap.dedent("""\
        bounds: [0, 0, 10]
        start: {position: [1, 1], speed: 2}
        goal: {position: [9, .nan]}
        obstacles:
          - {polygon: [[1, 1], [2, 2]]}
          - {circle: {center: [5, 5], radius: 0}}
          - {polygon: [[4, 4], [6, 6], [6, 4], [4, 6]]}
        """)
    bad_policies = textwrap.dedent("""\
        policies:
          - {id: P1, type: stop, goal: [2, 1], heading: 0, speed: 1, ellipsoid: [1, 1, 1, 1],
             cone_length: 1}
          - {id: P1, type: flow, goal: [2, 1], heading: 0, speed: 0, ellipsoid: [1, 1, 1, 1],
             cone_length: 1}
        """)
    result, paths, out = run(tmp_path, bad_map, bad_policies)
    assert result.exit_code == 2
    problems = {(f, field) for f, field, _ in parse(result.stderr)}
    m, p = str(paths["map"]), str(paths["policies"])
    assert problems == {
        (m, "bounds"),
        (m, "start.speed"),
        (m, "goal.position[1]"),
        (m, "obstacles[0].polygon"),
        (m, "obstacles[1].circle.radius"),
        (m, "obstacles[2].polygon"),
        (p, "policies[0].speed"),
        (p, "policies[1].id"),
        (p, "policies[1].speed"),
    }
    assert not out.exists()


def test_bad_robot_file(tmp_path):
    robot = tmp_path / "robot.yaml"
    robot.write_text("body: {radius: -1}\n")
    result = CliRunner().invoke(
        cli,
        [
            "plan",
            str(data_path("maps", "paper.yaml")),
            str(data_path("maps", "paper-policies.yaml")),
            "-o",
            str(tmp_path / "out"),
            "--robot",
            str(robot),
        ],
    )
    assert result.exit_code == 2
    assert parse(result.stderr) == [(str(robot), "body.radius", "must be > 0, got -1")]
    assert not (tmp_path / "out").exists()

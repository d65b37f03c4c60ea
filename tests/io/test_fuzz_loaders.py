"""The loaders fuzzed as an attacker would: the bundled maps and policy files, mutated (huge
numbers, aliases, deep nesting, duplicate keys, wrong types, garbage), through the loaders.

Whatever the mutation, loading either succeeds or raises an InputError whose problems each
name the file, fit on one short line and are distinct; never another exception, never a hang.
"""

from __future__ import annotations

import json
import shutil
import signal
import warnings
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ballbotnav.errors import InputError
from ballbotnav.io.files import data_path, load_yaml
from ballbotnav.io.maps import load_map_scenario
from ballbotnav.io.policies import load_policies
from ballbotnav.io.robot import load_robot

BUNDLED = sorted(data_path("maps").glob("*.yaml"))
ROBOT = {
    "ball": {"radius": 0.1, "mass": 2.4, "inertia": 0.02},
    "body": {"mass": 50, "inertia": [12, 12, 0.6], "com_height": 0.7},
    "friction": {"enabled": True, "viscous": 3},
    "control": {"rate": 500, "gains": {"balance": {"p": 500, "d": 160}, "tracking": {"p": -0.2}}},
}

LITERALS = [
    "1" + "0" * 400,
    "-" + "9" * 400,
    "9" * 5000,
    "1e400",
    "-.inf",
    ".nan",
    "0x" + "f" * 300,
    "1:2:3:4:5:6:7:8:9:10:11:12:13:14:15",
    "0",
    "-1",
    "1e-400",
    "true",
    "null",
    "~",
    "'" + "x" * 100_000 + "'",
    "2024-01-01",
    "[" * 60 + "]" * 60,
    "{a: 1, a: 2}",
    "&x [*x]",
    "!!python/object:os.system ls",
    "!!binary aGVsbG8=",
    "*undefined",
    "{<<: 5}",
    "'$\\\\alpha$'",
]
PLACEHOLDER = "@@HOSTILE@@"


def _paths(node, path=()):
    """Every path into a document (the node itself included)."""
    yield path
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*path, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _paths(value, (*path, index))


def _replace(document, path, value):
    if not path:
        return value
    copy = json.loads(json.dumps(document))
    target = copy
    for part in path[:-1]:
        target = target[part]
    target[path[-1]] = value
    return copy


@st.composite
def mutated(draw):
    """(file name, text): a bundled (or robot) document with one node made hostile, written
    as YAML (block or flow) or JSON, then perhaps damaged as text."""
    choice = draw(st.sampled_from([*BUNDLED, "robot"]))
    if choice == "robot":
        name, document = "robot", ROBOT
    else:
        name, document = choice.stem, load_yaml(choice)
    paths = list(_paths(document))
    path = draw(st.sampled_from(paths))
    literal = draw(st.sampled_from(LITERALS))
    as_json = draw(st.booleans()) and not literal.startswith(("&", "*", "!", "{<<", "~", "'"))
    text_value = literal
    if as_json:
        text_value = {"true": "true", "null": "null", "1e400": "1e400"}.get(literal, literal)
        if not text_value.lstrip("-").replace("e", "").isdigit() and text_value not in (
            "true",
            "null",
            "0",
            "-1",
        ):
            text_value = json.dumps(literal)
    doc = _replace(document, path, PLACEHOLDER)
    if as_json:
        text = json.dumps(doc).replace(json.dumps(PLACEHOLDER), text_value)
    else:
        flow = draw(st.booleans())
        text = yaml.safe_dump(doc, default_flow_style=flow, sort_keys=False, width=1 << 20)
        text = text.replace(PLACEHOLDER, text_value)
    damage = draw(st.sampled_from(["none", "duplicate", "cut", "insert", "alias-bomb"]))
    if damage == "duplicate" and not as_json:
        first = text.splitlines()[0] if text else ""
        text = text + first + "\n"
    elif damage == "cut" and text:
        start = draw(st.integers(0, len(text) - 1))
        text = text[:start] + text[start + draw(st.integers(1, 50)) :]
    elif damage == "insert" and text:
        start = draw(st.integers(0, len(text)))
        junk = draw(
            st.sampled_from(["&a ", "*a ", "- ", ": ", "{", "]", "\t", "\x00", "\ufeff", "\n  "])
        )
        text = text[:start] + junk + text[start:]
    elif damage == "alias-bomb" and not as_json:
        rows = ['z0: &z0 ["x", "x", "x", "x", "x", "x", "x", "x", "x", "x"]']
        rows += [f"z{i}: &z{i} [{', '.join([f'*z{i - 1}'] * 10)}]" for i in range(1, 10)]
        text = "\n".join(rows) + "\n" + text
    return name, ("json" if as_json else "yaml"), text


def _loader(name):
    if name == "robot":
        return load_robot
    return load_policies if name.endswith("-policies") else load_map_scenario


def _with_grids(folder: Path) -> Path:
    """A folder holding the bundled occupancy grids where the bundled maps name them."""
    shutil.copytree(data_path("maps") / "grids", folder / "grids")
    return folder


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return _with_grids(tmp_path_factory.mktemp("fuzz"))


def _ring(signum, frame):
    raise TimeoutError("a loader blocked for 10 s")


@settings(
    max_examples=150,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(case=mutated())
def test_mutated_bundled_files_fail_only_as_input_errors(folder: Path, case):
    name, suffix, text = case
    path = folder / f"{name}.{suffix}"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    previous = signal.signal(signal.SIGALRM, _ring)
    signal.alarm(10)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no stray RuntimeWarning either
            _loader(name)(path)
    except InputError as exc:
        lines = [str(p) for p in exc.problems]
        assert lines, "an InputError names at least one problem"
        assert all(p.source == str(path) for p in exc.problems), lines
        assert all("\n" not in line and len(line) < 400 for line in lines), lines
        assert len(set(lines)) == len(lines), lines
        assert not any("is valid under each of" in line for line in lines), lines
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


@pytest.mark.parametrize("path", BUNDLED, ids=[p.name for p in BUNDLED])
def test_the_bundled_files_load_the_same_as_json(tmp_path, path):
    loader = _loader(path.stem)
    as_json = _with_grids(tmp_path) / f"{path.stem}.json"
    as_json.write_text(json.dumps(load_yaml(path)))
    assert load_yaml(as_json) == yaml.load(path.read_text(), Loader=yaml.CSafeLoader)
    from ballbotnav.io.files import _checker

    # The fast path is taken for the bundled files (else the predicate test proves little).
    assert _checker("policies" if path.stem.endswith("-policies") else "map").accepts(
        load_yaml(path)
    )
    if path.stem.endswith("-policies"):
        assert loader(as_json) == loader(path)
    else:
        assert loader(as_json)[1] == loader(path)[1]


def _robot_numbers():
    """Every number field of the robot schema with its bounds, as (path, low, high)."""
    from ballbotnav.io.files import schema

    def walk(node, path):
        if node.get("type") == "object":
            for key, sub in node["properties"].items():
                yield from walk(sub, (*path, key))
        elif node.get("type") in ("number", ["number", "null"]):
            low = node.get("minimum", node.get("exclusiveMinimum", -1e6))
            high = node.get("maximum", node.get("exclusiveMaximum", 1e6))
            yield path, low, high

    return list(walk(schema("robot"), ()))


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_schema_valid_robot_files_load_or_are_refused_cleanly(tmp_path_factory, data):
    """Any robot within the schema's ranges (extremes included): loads, or is refused with
    one clean line; never a numpy error or warning."""
    document: dict = {}
    for path, low, high in _robot_numbers():
        if data.draw(st.booleans()):
            value = data.draw(st.sampled_from([low, high, (low + high) / 2, low * 1.001 + 1e-9]))
            value = min(max(value, low), high)
            target = document
            for key in path[:-1]:
                target = target.setdefault(key, {})
            target[path[-1]] = value
    if data.draw(st.booleans()):
        document.setdefault("friction", {})["enabled"] = True
    file = tmp_path_factory.mktemp("robot") / "robot.json"
    file.write_text(json.dumps(document))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            load_robot(file)
        except InputError as exc:
            assert all(p.source == str(file) and "\n" not in p.message for p in exc.problems)


@st.composite
def _near_valid(draw):
    """A bundled document with one node replaced by a plain value of another kind."""
    choice = draw(st.sampled_from([*BUNDLED, "robot"]))
    document = ROBOT if choice == "robot" else load_yaml(choice)
    name = (
        "robot"
        if choice == "robot"
        else ("policies" if choice.stem.endswith("-policies") else "map")
    )
    path = draw(st.sampled_from(list(_paths(document))))
    value = draw(
        st.one_of(
            st.none(),
            st.booleans(),
            st.integers(-(10**7), 10**7),
            st.floats(allow_nan=True, allow_infinity=True),
            st.text(max_size=5),
            st.lists(st.integers(-3, 3), max_size=5),
            st.dictionaries(
                st.sampled_from(["id", "type", "p", "x"]), st.integers(0, 2), max_size=2
            ),
        )
    )
    return name, _replace(document, path, value)


@settings(max_examples=150, deadline=None)
@given(case=_near_valid())
def test_the_fast_predicate_accepts_only_what_jsonschema_accepts(case):
    """The compiled predicate (validate's fast path) must never accept an invalid document:
    whenever it says yes, jsonschema finds nothing and the document holds only finite
    numbers."""
    import math

    import jsonschema

    from ballbotnav.io.files import _checker, _registry, schema

    name, document = case
    if _checker(name).accepts(document):
        validator = jsonschema.Draft202012Validator(schema(name), registry=_registry())
        assert not list(validator.iter_errors(document))
        numbers = [v for _, v in _leaves(document) if isinstance(v, float)]
        assert all(math.isfinite(v) for v in numbers)


def _leaves(node, path=()):
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _leaves(value, (*path, key))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _leaves(value, (*path, index))
    else:
        yield path, node

"""Policy-placement files: where the control policies' domains sit in the 4D state space.

A policy-placement file (YAML, ``schemas/policies.schema.json``) lists policies, each of type
``stop`` (comes to rest at its goal, paper Sec. IV-C (i)) or ``flow`` (passes through its goal
at ``speed`` along ``heading``, Sec. IV-C (ii)). Every field of ``defaults`` can be overridden
per policy. After the schema, the semantic checks: unique ids, a stop policy gives no speed,
a flow policy has a speed > 0, and every domain parameter is given somewhere. A file written
by ``ballbotnav place`` names the map it was placed for (``map``), which
:func:`~ballbotnav.io.scenario.load_scenario` checks against the map it is loaded with.
"""

from __future__ import annotations

import dataclasses
import os
from typing import Any, NamedTuple

from ballbotnav.errors import InputError, Problem
from ballbotnav.geometry.policy_spec import POLICY_DEFAULTS, PolicySpec
from ballbotnav.io.files import blocked_by, duplicate_ids, load_yaml, validate
from ballbotnav.io.parsing import collector_paused

__all__ = [
    "PolicyDocument",
    "load_policies",
    "policies_from_document",
    "read_policies_document",
]

_REQUIRED = ("ellipsoid", "cone_length")


def _speed(kind: str, item: dict[str, Any], default: float | None) -> float | str:
    """The exit speed of a policy (``default``: the file's default speed, if any), or what is
    wrong with it."""
    if kind == "stop":
        if item.get("speed", 0) != 0:
            return "a stop policy ends at rest: remove speed (or make it a flow policy)"
        return 0.0
    speed = item.get("speed", default)
    if speed is None:
        return "missing: a flow policy needs an exit speed (here or in defaults)"
    if speed <= 0:
        return f"a flow policy needs an exit speed > 0, got {speed!r}"
    return float(speed)


def _converted(key: str, value: Any) -> Any:
    """A schema-valid field in the types of :class:`PolicySpec`."""
    if key in ("ellipsoid", "goal_set"):
        return tuple(map(float, value))
    return float(value)


def _build(item: dict[str, Any], speed: float, defaults: dict[str, Any]) -> PolicySpec:
    """The spec of a checked policy; ``defaults`` are already converted (and shared)."""
    goal = item["goal"]
    ellipsoid, cone_length = item.get("ellipsoid"), item.get("cone_length")
    outer_scale, goal_set = item.get("outer_scale"), item.get("goal_set")
    return PolicySpec(
        id=item["id"],
        kind=item["type"],
        goal=(float(goal[0]), float(goal[1])),
        heading=float(item["heading"]),
        speed=speed,
        ellipsoid=defaults["ellipsoid"] if ellipsoid is None else tuple(map(float, ellipsoid)),
        cone_length=defaults["cone_length"] if cone_length is None else float(cone_length),
        outer_scale=defaults["outer_scale"] if outer_scale is None else float(outer_scale),
        goal_set=defaults["goal_set"] if goal_set is None else tuple(map(float, goal_set)),
    )


def _with_builtin(given: dict[str, Any]) -> dict[str, Any]:
    """The file's defaults over the built-in ones, which apply when neither the policy nor
    the file's defaults give a field."""
    return {**dataclasses.asdict(POLICY_DEFAULTS), **given}


def _build_valid(doc: dict[str, Any]) -> tuple[PolicySpec, ...] | None:
    """The specs of a schema-valid document that passes every semantic check, built a field
    at a time over all policies (10^5 of them in a fraction of a second); None when a check
    fails (the caller's policy-by-policy pass then says which and where)."""
    defaults = _with_builtin(doc.get("defaults", {}))
    converted = {k: _converted(k, v) for k, v in defaults.items() if k != "speed"}
    items = doc["policies"]
    for key in _REQUIRED:
        if key not in defaults and not all(key in item for item in items):
            return None
    ids = [item["id"] for item in items]
    if len(set(ids)) != len(ids):
        return None
    kinds = [item["type"] for item in items]
    default_speed = defaults.get("speed")
    speeds = []
    for kind, given in zip(kinds, [item.get("speed") for item in items], strict=True):
        if kind == "stop":
            if given is not None and given != 0:
                return None
            speeds.append(0.0)
        else:
            speed = default_speed if given is None else given
            if speed is None or speed <= 0:
                return None
            speeds.append(float(speed))

    def column(key: str, convert: Any) -> list[Any]:
        default = converted.get(key)
        return [
            default if value is None else convert(value)
            for value in [item.get(key) for item in items]
        ]

    def floats(value: list[float]) -> tuple[float, ...]:
        return tuple(map(float, value))

    return tuple(
        map(
            PolicySpec,
            ids,
            kinds,
            [(float(g[0]), float(g[1])) for g in [item["goal"] for item in items]],
            [float(item["heading"]) for item in items],
            speeds,
            column("ellipsoid", floats),
            column("cone_length", float),
            column("outer_scale", float),
            column("goal_set", floats),
        )
    )


class PolicyDocument(NamedTuple):
    """A policy-placement file read: its policies, the map it was placed for (its ``map``
    field; None when it names none, as a hand-written file may not) and whether it is a
    policy library (``library: true``: queries link their start and goal to it)."""

    policies: tuple[PolicySpec, ...]
    map: str | None
    library: bool


def read_policies_document(doc: Any, source: str) -> PolicyDocument:
    """Validate a parsed policy-placement document, merge the defaults into each policy and
    say which map it was placed for and whether it is a library.

    The semantic checks run on every policy the schema accepted, so one pass reports every
    problem.

    Raises
    ------
    InputError
        Listing every problem, each naming ``source`` and the field.
    """
    return PolicyDocument(_policies(doc, source), doc.get("map"), doc.get("library") is True)


def policies_from_document(doc: Any, source: str) -> tuple[PolicySpec, ...]:
    """The policies of a parsed policy-placement document (see
    :func:`read_policies_document`).

    Raises
    ------
    InputError
        Listing every problem, each naming ``source`` and the field.
    """
    return _policies(doc, source)


def _policies(doc: Any, source: str) -> tuple[PolicySpec, ...]:
    """The checked policies of a document (:func:`read_policies_document`)."""
    with collector_paused():
        problems = validate(doc, "policies", source)
        if not problems:
            specs = _build_valid(doc)
            if specs is not None:
                return specs
    blocked = blocked_by(problems)
    if blocked("policies", inner=False):
        raise InputError(problems)
    given = {} if blocked("defaults", inner=False) else doc.get("defaults", {})
    defaults = _with_builtin({k: v for k, v in given.items() if not blocked(f"defaults.{k}")})
    converted = {k: _converted(k, v) for k, v in defaults.items() if k != "speed"}
    # A default that is itself wrong has been reported; its absence is no news.
    needed = [k for k in _REQUIRED if k not in defaults and not blocked(f"defaults.{k}")]
    specs: list[PolicySpec] = []
    ids: list[tuple[str, str]] = []
    for index, item in enumerate(doc["policies"]):
        field = f"policies[{index}]"
        if blocked(field, inner=False):
            continue
        # Each check runs on the fields it needs, so a bad goal does not hide a bad speed.
        if not blocked(f"{field}.id"):
            ids.append((field, item["id"]))
        for key in needed:
            if key not in item:
                message = "missing (give it here or in defaults)"
                problems.append(Problem(source, f"{field}.{key}", message))
        if blocked(f"{field}.type") or blocked(f"{field}.speed"):
            continue
        speed = _speed(item["type"], item, defaults.get("speed"))
        if isinstance(speed, str) and not ("speed" not in item and blocked("defaults.speed")):
            problems.append(Problem(source, f"{field}.speed", speed))
        if problems or blocked(field):
            continue  # the file is rejected: only the checks matter from here on
        specs.append(_build(item, speed, converted))
    problems.extend(duplicate_ids(ids, source))
    if problems:
        raise InputError(problems)
    return tuple(specs)


def load_policies(path: str | os.PathLike[str], role: str = "POLICIES") -> tuple[PolicySpec, ...]:
    """Load and validate a policy-placement file, in file order; ``role`` names the argument
    in the message about an empty path.

    Raises
    ------
    InputError
        Every problem found, each naming the file and the field.
    """
    return policies_from_document(load_yaml(path, role), str(path))

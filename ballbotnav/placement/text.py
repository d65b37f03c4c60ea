"""The text of a placed policy file: a header saying what was placed and measured, the map
it was placed for (``map: NAME``, checked when the file is loaded with a map), then one line
per policy, every field written out (no defaults), numbers as rounded when placed.

The same placement always gives the same bytes: policies in route order, fields in a fixed
order, floats in their shortest round-trip form.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence

from ballbotnav.execution.verification import Verification
from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.placement.report import LibraryReport, PlacementReport
from ballbotnav.version import __version__

__all__ = ["library_yaml", "placement_yaml"]


def _num(value: float) -> str:
    text = repr(round(float(value), 6) + 0.0)
    return text[:-2] if text.endswith(".0") else text


_PLAIN = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*")
_SPECIAL = {"y", "n", "yes", "no", "on", "off", "true", "false", "null", "nan", "inf"}
"""Words YAML 1.1 reads as something other than a string (in any letter case)."""


def _text(value: str) -> str:
    """A string as a YAML scalar that reads back as the same string: plain when it is a
    plain word, else double-quoted (JSON's quoting is YAML's)."""
    if _PLAIN.fullmatch(value) and value.lower() not in _SPECIAL:
        return value
    return json.dumps(value, ensure_ascii=False)


def _list(values: Sequence[float]) -> str:
    return "[" + ", ".join(_num(v) for v in values) + "]"


def policy_line(p: PolicySpec) -> str:
    """One policy as a YAML flow mapping."""
    fields = [f"id: {p.id}", f"type: {p.kind}", f"goal: {_list(p.goal)}"]
    fields.append(f"heading: {_num(p.heading)}")
    if p.kind == "flow":
        fields.append(f"speed: {_num(p.speed)}")
    fields += [
        f"ellipsoid: {_list(p.ellipsoid)}",
        f"cone_length: {_num(p.cone_length)}",
        f"outer_scale: {_num(p.outer_scale)}",
        f"goal_set: {_list(p.goal_set)}",
    ]
    return "  - {" + ", ".join(fields) + "}"


def _header(report: PlacementReport) -> list[str]:
    r = report
    tried = "" if r.routes_tried == 1 else f" (route {r.routes_tried} of those tried)"
    lines = [
        f"Policy placement for map '{r.map_name}', written by `ballbotnav place`",
        f"(ballbotnav {__version__}). Headings in degrees.",
        "",
        f"Route{tried}: {r.route_length:.2f} m along the medial axis of the free space of the "
        f"robot's centre (radius {r.robot_radius:g} m),",
        f"  pulled taut and smoothed; narrowest passage {r.narrowest.text()}.",
        f"Placed: {r.count} policies ({r.flows} flow, {r.stops} stop, the goal's included), "
        f"shapes scaled {r.scales[0]:g}-{r.scales[1]:g}",
        "  from the paper's (h 1 m, ellipsoid [0.6, 0.4, 0.4, 0.45], 0.35 m/s), exit speeds "
        f"{r.speeds[0]:g}-{r.speeds[1]:g} m/s",
        f"  ({r.nominal_time:.0f} s at those speeds); each goal set lies in the next inner domain.",
    ]
    if r.min_clearance is not None:
        lines.append(
            f"  Every outer footprint, grown by the robot radius, clears the obstacles and walls "
            f"by >= {r.min_clearance:.3f} m."
        )
    v = r.verification
    if v is None:
        lines.append("Verified: no (placed with --samples 0).")
        return lines
    lines += _checked(v, r.rounds)
    if v.sequence is not None:
        lines.append(f"  {v.sequence.text()[0].upper()}{v.sequence.text()[1:]}.")
    return lines


def placement_yaml(policies: Sequence[PolicySpec], report: PlacementReport) -> str:
    """The policy-placement file of ``policies`` with the header of ``report``."""
    header = [("# " + line).rstrip() for line in _header(report)]
    body = [f"map: {_text(report.map_name)}", "policies:", *(policy_line(p) for p in policies)]
    return "\n".join([*header, *body]) + "\n"


def _checked(v: Verification, rounds: int) -> list[str]:
    """The header lines of a verification: how, and the worst policy."""
    w = v.worst
    verified = sum(c.verdict == "verified" for c in v.mc.values())
    samples = "auto" if v.settings.samples is None else v.settings.samples
    return [
        f"Checked as `check-domains --samples {samples} --seed {v.settings.seed}` checks, in "
        f"{rounds} round(s):",
        f"  {v.describe()};",
        f"  {verified} of {len(v.mc)} policies verified (worst {w.id}: "
        f"{w.converged}/{w.samples}, lower bound {w.lower:.3f}).",
    ]


def library_yaml(policies: Sequence[PolicySpec], report: LibraryReport) -> str:
    """The policy-placement file of a policy library (``library: true``: queries link their
    start and goal to it), with the header of ``report``."""
    r = report
    lines = [
        f"Policy library for map '{r.map_name}', written by `ballbotnav place --cover`",
        f"(ballbotnav {__version__}). Headings in degrees.",
        "",
        f"Stations: {r.stations} (junctions and dead ends of the medial axis of the free space "
        f"of the robot's centre, radius {r.robot_radius:g} m);",
        f"  ways placed: {r.placed} of {r.ways} (both directions of each corridor, "
        f"{r.length:.1f} m); {r.connected} stations reach each other.",
        f"Placed: {r.count} policies ({r.flows} flow, {r.stops} stop); policy S<a>-S<b>.<k> is",
        "  the k-th of the way from station a to station b, from rest to rest.",
    ]
    if r.min_clearance is not None:
        lines.append(
            f"  Every outer footprint, grown by the robot radius, clears the obstacles and walls "
            f"by >= {r.min_clearance:.3f} m."
        )
    lines += [f"Left out: {why}" for why in r.left_out]
    if r.verification is None:
        lines.append("Verified: no (placed with --samples 0).")
    else:
        lines += _checked(r.verification, r.rounds)
    header = [("# " + line).rstrip() for line in lines]
    body = [
        f"map: {_text(r.map_name)}",
        "library: true",
        "policies:",
        *(policy_line(p) for p in policies),
    ]
    return "\n".join([*header, *body]) + "\n"

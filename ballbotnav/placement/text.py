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

from ballbotnav.geometry.policy_spec import PolicySpec
from ballbotnav.placement.report import PlacementReport
from ballbotnav.version import __version__

__all__ = ["placement_yaml"]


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
    x, y = r.narrowest_at
    lines = [
        f"Policy placement for map '{r.map_name}', written by `ballbotnav place`",
        f"(ballbotnav {__version__}). Headings in degrees.",
        "",
        f"Route: {r.route_length:.2f} m along the medial axis of the free space of the "
        f"robot's centre (radius {r.robot_radius:g} m),",
        f"  pulled taut and smoothed; narrowest passage {r.narrowest_width:.2f} m wide at "
        f"({x:.2f}, {y:.2f}).",
        f"Placed: {r.count} policies ({r.flows} flow, {r.stops} stop, the goal's included), "
        f"shapes scaled {r.scales[0]:g}-{r.scales[1]:g}",
        "  from the paper's (h 1 m, ellipsoid [0.6, 0.4, 0.4, 0.45], 0.35 m/s), exit speeds "
        f"{r.speeds[0]:g}-{r.speeds[1]:g} m/s;",
        "  each goal set lies in the next inner domain.",
    ]
    if r.min_clearance is not None:
        lines.append(
            f"  Every outer footprint, grown by the robot radius, clears the obstacles by "
            f">= {r.min_clearance:.3f} m."
        )
    if r.samples == 0 or r.worst is None:
        lines.append("Verified: no (placed with --verify 0).")
        return lines
    w = r.worst
    lines.append(
        f"Checked: each policy run alone from {r.samples} states drawn uniformly in its D, upright"
    )
    lines.append(
        f"  (seed {r.seed}, `check-domains --samples {r.samples} --seed {r.seed} --upright`), "
        f"{r.rounds} round(s); worst rate {w.rate:.3f} ({w.converged}/{w.samples}, {w.id})"
        + (f"; FAILED: {', '.join(r.unverified)}." if r.unverified else ".")
    )
    counts = {s: sum(v.status == s for v in r.verdicts) for s in ("verified", "undecided")}
    lines.append(
        f"  At 95 % confidence against a rate of 0.95 (exact bounds): {counts['verified']} "
        f"verified, {counts['undecided']} undecided at {r.samples} samples (worst lower bound "
        f"{min(v.lower for v in r.verdicts):.3f}); `check-domains --samples auto` decides them."
    )
    return lines


def placement_yaml(policies: Sequence[PolicySpec], report: PlacementReport) -> str:
    """The policy-placement file of ``policies`` with the header of ``report``."""
    header = [("# " + line).rstrip() for line in _header(report)]
    body = [f"map: {_text(report.map_name)}", "policies:", *(policy_line(p) for p in policies)]
    return "\n".join([*header, *body]) + "\n"

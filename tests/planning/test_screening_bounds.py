"""A domain removed for leaving the workspace bounds shows its overshoot as a negative
clearance (issue 12 §4), and a kept one its gap to the nearest wall when no obstacle is nearer
(the bounds are walls: issue 19 §2)."""

from __future__ import annotations

import pytest

from ballbotnav.geometry.domains import Domain
from ballbotnav.io.scenario import load_scenario
from ballbotnav.planning.prepares import screen_domains


@pytest.mark.parametrize("obstacles", ["[]", "[{id: O, circle: {center: [2, 1.5], radius: 0.2}}]"])
def test_out_of_bounds_domain_has_minus_its_overshoot_as_clearance(tmp_path, obstacles) -> None:
    world = tmp_path / "w.yaml"
    world.write_text(
        "name: w\nbounds: [-2, -2, 6, 2]\nstart: {position: [0, 0]}\n"
        f"goal: {{position: [2.2, 0]}}\nobstacles: {obstacles}\n"
    )
    policies = tmp_path / "p.yaml"
    policies.write_text(
        "defaults: {ellipsoid: [0.6, 0.4, 0.4, 0.45], cone_length: 1.0, outer_scale: 1.75}\n"
        "policies:\n"
        "  - {id: IN, type: stop, goal: [1.0, 0], heading: 0}\n"
        "  - {id: OUT, type: stop, goal: [5.8, 0], heading: 0}\n"
    )
    scenario = load_scenario(str(world), str(policies))
    domains = [Domain.from_policy(p) for p in scenario.policies]
    radius = 0.185
    inside, out = screen_domains(domains, scenario.map, radius)
    assert inside.in_bounds and not out.in_bounds and out.removed
    reach = domains[1].footprint().bounds[2] + radius
    assert out.clearance == pytest.approx(-(reach - 6.0))
    box = domains[0].footprint().bounds
    walls = min(box[0] + 2.0, box[1] + 2.0, 6.0 - box[2], 2.0 - box[3]) - radius
    if obstacles == "[]":
        assert inside.clearance == pytest.approx(walls)
    else:
        assert 0 < inside.clearance <= walls

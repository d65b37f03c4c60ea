"""Automatic placement (``ballbotnav.placement.placer``) without simulation: free space,
route, chain links, sizing to the free space, the written file and the failures."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import shapely
import yaml

from ballbotnav.geometry.domains import Domain
from ballbotnav.geometry.obstacles import Obstacle
from ballbotnav.geometry.world import Map
from ballbotnav.io.files import data_path
from ballbotnav.io.maps import load_map
from ballbotnav.io.policies import policies_from_document
from ballbotnav.placement.placer import END_SPARE, SPARE, PlacementError, place
from ballbotnav.planning.freespace import free_space
from ballbotnav.planning.plan import plan_navigation
from ballbotnav.planning.prepares import prepares, screen_domains

RADIUS = 0.185


def bundled(name: str) -> Map:
    return load_map(data_path("maps", f"{name}.yaml"))


def box_map(obstacles, start=(1.0, 2.0), goal=(11.0, 2.0), bounds=(0.0, 0.0, 12.0, 4.0)):
    polygons = tuple(
        Obstacle(f"O{k}", "polygon", shapely.Polygon(p)) for k, p in enumerate(obstacles)
    )
    return Map(
        name="test",
        bounds=bounds,
        start_position=np.array(start, dtype=float),
        start_velocity=np.zeros(2),
        goal_position=np.array(goal, dtype=float),
        obstacles=polygons,
    )


@pytest.fixture(scope="module")
def placements():
    return {
        name: place(bundled(name), verify=None)
        for name in ("paper", "doorway", "corridor", "uturn")
    }


def test_free_space_clearance_is_the_distance_to_the_disc_less_the_radius():
    world = bundled("paper")
    space = free_space(world, RADIUS)
    b = world.obstacle("B")
    points = np.array([[6.8, 9.0], [8.0, 7.0], [10.0, 11.0]])
    expected = np.minimum(
        np.hypot(*(points - [6.8, 7.0]).T) - b.inflation,
        np.array([3.0, 5.0, 1.0]),  # to the nearest bound
    )
    assert np.allclose(space.clearance(points), expected - RADIUS)
    # The region holds no point where the disc would touch an obstacle.
    assert not space.contains(np.array([6.8, 7.0 + b.inflation + RADIUS - 0.01]))
    assert space.contains(np.array([6.8, 7.0 + b.inflation + RADIUS + 0.02]))


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper", "doorway", "corridor", "uturn"])
def test_placement_is_a_chain_plan_keeps_everything_and_finds_it(placements, name):
    placement = placements[name]
    world = bundled(name)
    domains = [Domain.from_policy(p) for p in placement.policies]
    for first, second in itertools.pairwise(domains):
        assert prepares(first, second), (first.id, second.id)
    assert domains[0].contains(world.start_state)
    assert domains[-1].kind == "stop"
    assert np.linalg.norm(domains[-1].goal_position - world.goal_position) <= world.goal_tolerance
    plan = plan_navigation(world, placement.policies)
    assert plan.success, plan.message
    assert plan.removed == ()
    # Placed with room to spare: the removal test passes with a larger robot too.
    assert not any(s.removed for s in screen_domains(domains, world, RADIUS + SPARE - 1e-6))
    assert placement.report.count == len(domains)


@pytest.mark.slow
def test_narrow_passages_get_narrower_slower_domains(placements):
    policies = placements["corridor"].policies
    inside = [p for p in policies if 4.5 < p.goal[0] < 13.5]
    halls = [p for p in policies if p.goal[0] < 3.0 and p.kind == "flow"]
    assert inside and halls
    assert max(p.ellipsoid[1] * p.outer_scale for p in inside) + RADIUS + SPARE <= 0.6
    assert max(p.speed for p in inside) < min(p.speed for p in halls)


@pytest.mark.slow
def test_sharp_turn_gets_stop_policies(placements):
    policies = placements["uturn"].policies
    stops = [p for p in policies[:-1] if p.kind == "stop"]
    assert stops and all(p.goal[0] > 7.5 for p in stops)


@pytest.mark.slow
def test_same_inputs_give_the_same_file_and_the_file_is_what_was_checked(placements):
    again = place(bundled("doorway"), verify=None)
    text = placements["doorway"].to_yaml()
    assert again.to_yaml() == text
    assert text.startswith("# Policy placement for map 'doorway'")
    assert "narrowest passage 1.20 m wide" in text
    loaded = policies_from_document(yaml.safe_load(text), "doorway-policies.yaml")
    assert loaded == placements["doorway"].policies


def test_goal_in_a_closed_room_is_unreachable():
    with pytest.raises(PlacementError) as info:
        place(bundled("closed"), verify=None)
    assert info.value.reason == "goal-unreachable"
    assert info.value.where == (7.0, 5.0)
    assert "not reachable in free space" in str(info.value)


def test_a_gap_narrower_than_the_smallest_domain_is_reported_where_it_is():
    # Two rooms joined by a 0.7 m gap at x = 6, y 1.65-2.35.
    world = box_map(
        [
            [(5.9, 0.0), (6.1, 0.0), (6.1, 1.65), (5.9, 1.65)],
            [(5.9, 2.35), (6.1, 2.35), (6.1, 4.0), (5.9, 4.0)],
        ]
    )
    with pytest.raises(PlacementError) as info:
        place(world, verify=None)
    assert info.value.reason == "too-narrow"
    x, y = info.value.where
    assert math.hypot(x - 6.0, y - 2.0) < 0.2
    message = str(info.value)
    assert "no way from the start to the goal is wide enough" in message
    assert "a passage 0.70 m wide at (" in message and "between O0 and O1" in message
    assert "a passage 0.99 m wide with the robot's 0.37 m" in message  # what is needed
    assert info.value.attempts and info.value.space is not None  # for the drawing


@pytest.mark.slow
def test_posts_and_an_s_bend_are_placed_and_linked():
    posts = [
        [(x - 0.15, y - 0.15), (x + 0.15, y - 0.15), (x + 0.15, y + 0.15), (x - 0.15, y + 0.15)]
        for x, y in ((4.0, 1.2), (6.0, 2.8), (8.0, 1.2))
    ]
    s_bend = [
        [(3.0, 0.0), (4.0, 0.0), (4.0, 2.8), (3.0, 2.8)],
        [(7.0, 1.2), (8.0, 1.2), (8.0, 4.0), (7.0, 4.0)],
    ]
    for obstacles in (posts, s_bend):
        world = box_map(obstacles)
        placement = place(world, verify=None)
        plan = plan_navigation(world, placement.policies)
        assert plan.success and plan.removed == ()


def _fake_check(judge):
    """A stand-in for the verification of a chain: ``judge(link, first)`` says whether a
    policy is verified (``first``: it has the shape it was first placed with); the loop is
    tested here, the physics elsewhere."""
    from ballbotnav.execution.convergence import ConvergenceCheck
    from ballbotnav.execution.verification import Verification
    from ballbotnav.placement import placer as module

    first_shape: dict = {}

    def check(job, chain):
        mc = {}
        for link in chain:
            shape = (link.spec.cone_length, link.spec.ellipsoid)
            first = first_shape.setdefault(link.spec.goal, shape) == shape
            ok = judge(link, first)
            mc[link.spec.id] = ConvergenceCheck(
                link.spec.id, 100, 100 if ok else 60, 0 if ok else 40, 0, 1.0 if ok else 0.6,
                10.0, 0.97 if ok else 0.5, 1.0 if ok else 0.7, "verified" if ok else "refuted",
            )  # fmt: skip
        return Verification(module.DEFAULT_CHECK, mc, None)

    return check


@pytest.mark.slow
def test_a_failing_policy_is_replaced_by_a_smaller_one_and_checked_again(monkeypatch):
    from ballbotnav.placement import placer as module

    world = bundled("paper")
    before = {p.id: p for p in place(world, verify=None).policies}
    failing = before["P05"].goal
    monkeypatch.setattr(
        module,
        "_check",
        _fake_check(
            lambda link, first: (
                not (first and link.s > 0 and math.dist(link.spec.goal, failing) < 0.05)
            )
        ),
    )
    after = place(world)
    assert after.report.rounds == 2 and after.report.verification.verified
    near = [p for p in after.policies if math.dist(p.goal, failing) < 1.0]
    assert near and min(p.cone_length for p in near) < before["P05"].cone_length
    assert "in 2 round(s)" in after.to_yaml()


@pytest.mark.slow
def test_a_policy_that_never_passes_is_reported(monkeypatch):
    from ballbotnav.placement import placer as module

    monkeypatch.setattr(module, "_check", _fake_check(lambda link, first: link.spec.kind == "flow"))
    with pytest.raises(PlacementError) as info:
        place(bundled("paper"))
    assert info.value.reason == "unverified"
    assert "G refuted, 60/100 converged, lower bound 0.500, 40 left D'" in str(info.value)


@pytest.mark.slow
def test_verification_is_check_domains_own(bot):
    """place checks as check-domains does: the same streams, bounds and verdicts."""
    from ballbotnav.execution.convergence import CheckSettings, verify_domains

    # 8 of 8 bound the rate above 0.69 at 95 %: a 0.5 floor lets 8 samples verify.
    settings = CheckSettings(samples=8, seed=1, min_rate=0.5)
    placement = place(bundled("doorway"), verify=settings, target=None)
    report = placement.report
    assert report.worst is not None and report.worst.samples == 8
    assert f"{report.worst.id}: {report.worst.converged}/8" in placement.to_yaml()
    domains = [Domain.from_policy(p) for p in placement.policies]
    checks = verify_domains(bot, domains, **settings.kwargs())
    assert checks == [report.verification.mc[d.id] for d in domains]


@pytest.mark.slow
def test_a_placed_file_s_first_plan_reads_its_graph_from_the_cache(tmp_path, monkeypatch):
    """The verification screens and links the chain through the cache, so planning the
    written file computes neither, and plans as a fresh screening does."""
    from ballbotnav.execution.convergence import CheckSettings
    from ballbotnav.io.cache import ResultCache
    from ballbotnav.planning import prepares as module

    store = ResultCache(tmp_path)
    settings = CheckSettings(samples=8, seed=1, min_rate=0.5)
    placement = place(bundled("doorway"), verify=settings, target=None, cache=store)
    policies = policies_from_document(yaml.safe_load(placement.to_yaml()), "placed")
    fresh = plan_navigation(bundled("doorway"), policies)

    def fail(*_args, **_kwargs):
        raise AssertionError("screened or linked again")

    monkeypatch.setattr(module, "screen_arrays", fail)
    monkeypatch.setattr(module, "prepares_links", fail)
    hits = store.hits
    first = plan_navigation(bundled("doorway"), policies, store=store)
    assert store.hits == hits + 1
    assert first.success and first.to_document("m", "p") == fresh.to_document("m", "p")


@pytest.mark.parametrize("speed, hinted", [(None, False), (0.5, True)])
def test_an_unverified_placement_faster_than_the_measured_shapes_says_so(
    monkeypatch, speed, hinted
):
    """Above the 0.35 m/s the shapes are measured at, the failure says a slower exit speed
    converges more often (at 0.5 m/s the doorway's flows converge in 0.85-0.93 of runs)."""
    from ballbotnav.placement import placer as module

    monkeypatch.setattr(module, "_check", _fake_check(lambda link, first: link.spec.kind == "flow"))
    with pytest.raises(PlacementError) as info:
        place(bundled("doorway"), speed=speed)
    assert info.value.reason == "unverified"
    assert ("a slower exit speed converges more often" in str(info.value)) == hinted


def test_the_summary_counts_the_verified_policies(monkeypatch):
    from ballbotnav.cli.place import describe_placement
    from ballbotnav.placement import placer as module

    monkeypatch.setattr(module, "_check", _fake_check(lambda link, first: True))
    placement = place(bundled("doorway"))
    text = "\n".join(describe_placement(placement))
    assert f"{placement.report.count} of {placement.report.count} verified" in text


def test_the_passage_width_is_wall_to_wall_not_twice_the_gap_to_the_nearest_wall():
    hall = free_space(box_map([]), RADIUS)  # 12 x 4 m, no obstacles
    assert hall.passage_width(np.array([[6.0, 0.5], [6.0, 2.0]])) == pytest.approx([4.0, 4.0])
    wall = [
        [[5.9, 0.0], [6.1, 0.0], [6.1, 1.4], [5.9, 1.4]],
        [[5.9, 2.6], [6.1, 2.6], [6.1, 4.0], [5.9, 4.0]],
    ]
    door = free_space(box_map(wall), RADIUS)  # a 1.2 m gap in a wall across the hall
    assert door.passage_width(np.array([[6.0, 2.0], [6.0, 1.8]])) == pytest.approx(
        [1.2, 1.2], abs=0.01
    )


def test_the_chain_ends_with_the_candidate_whose_role_is_the_goal():
    """The search told the goal's stop policy by its temporary id "goal"; it has a role."""
    from ballbotnav.placement.chain import ChainSearch, Role
    from ballbotnav.placement.placer import DEFAULT_SPEED
    from ballbotnav.planning.roadmap import Route, build_roadmap
    from ballbotnav.planning.routes import ways

    world = bundled("doorway")
    space = free_space(world, RADIUS)
    (points,) = ways(build_roadmap(space), world.start_position, world.goal_position, count=1)
    chain = ChainSearch(world, Route(points), RADIUS, SPARE, END_SPARE, DEFAULT_SPEED).run()
    assert [link.role for link in chain] == [Role.STEP] * (len(chain) - 1) + [Role.GOAL]
    goal = chain[-1]
    assert goal.spec.kind == "stop" and goal.spec.goal == tuple(world.goal_position)
    assert all(link.spec.id != "goal" for link in chain)  # ids are only names

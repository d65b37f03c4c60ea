"""The policy library (issue 18): stations where the free space branches and ends, flows both
ways along every way between them, stops that prepare every way out of their station, links
that join any query to it, and verification cached per policy."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import shapely

from ballbotnav.execution.convergence import CheckSettings
from ballbotnav.execution.montecarlo import InProcessEngine
from ballbotnav.execution.verification import verify_policies
from ballbotnav.geometry.domains import Domain
from ballbotnav.geometry.obstacles import Obstacle
from ballbotnav.geometry.world import Map
from ballbotnav.io.cache import ResultCache
from ballbotnav.io.files import load_yaml
from ballbotnav.io.policies import read_policies_document
from ballbotnav.placement.chain import STATION_SET
from ballbotnav.placement.library import place_library
from ballbotnav.placement.links import link_query
from ballbotnav.placement.placer import need_clearance
from ballbotnav.placement.stations import stations
from ballbotnav.planning.freespace import free_space
from ballbotnav.planning.library import PolicyLibrary
from ballbotnav.planning.plan import plan_navigation
from ballbotnav.planning.prepares import prepares
from ballbotnav.planning.roadmap import build_roadmap

RADIUS = 0.185


def _map(obstacles: list[shapely.Geometry], bounds: tuple[float, ...], **query) -> Map:
    return Map(
        name="lib",
        bounds=bounds,
        start_position=query.get("start"),
        start_velocity=np.zeros(2),
        goal_position=query.get("goal"),
        obstacles=tuple(Obstacle(f"O{k}", "polygon", shape) for k, shape in enumerate(obstacles)),
        robot_radius=RADIUS,
    )


def tee() -> Map:
    """A T of 2 m wide corridors: a hall 14 m long (y 0-2) and a branch 6 m long north from
    its middle (x 6-8)."""
    return _map(
        [shapely.box(0.0, 2.0, 6.0, 8.0), shapely.box(8.0, 2.0, 14.0, 8.0)],
        (0.0, 0.0, 14.0, 8.0),
    )


def _stations(world: Map):
    space = free_space(world, RADIUS)
    return stations(build_roadmap(space), need_clearance(0.35))


def test_a_tee_has_a_station_at_its_junction_and_at_each_dead_end() -> None:
    found = _stations(tee())
    points = found.positions
    assert len(found.stations) == 4
    assert len(found.ways) == 3
    # The junction lies where the branch meets the hall; each dead end near its wall.
    junction = points[np.argmin(np.linalg.norm(points - [7.0, 1.0], axis=1))]
    assert np.linalg.norm(junction - [7.0, 1.0]) < 1.0
    for end in ([0.0, 1.0], [14.0, 1.0], [7.0, 8.0]):
        gap = np.min(np.linalg.norm(points - end, axis=1))
        assert 0.5 < gap < 2.5, (end, gap)
    # Every way joins the junction to a dead end, along the corridor's middle.
    centre = int(np.argmin(np.linalg.norm(points - [7.0, 1.0], axis=1)))
    assert all(centre in (w.a, w.b) for w in found.ways)


def test_a_room_s_corners_are_no_stations() -> None:
    """The medial axis of a 10 x 4 m room sends a branch into each corner; none is a way."""
    found = _stations(_map([], (0.0, 0.0, 10.0, 4.0)))
    corners = np.array([[0, 0], [0, 4], [10, 0], [10, 4]], dtype=float)
    for p in found.positions:
        assert np.min(np.linalg.norm(corners - p, axis=1)) > 1.5
    assert len(found.stations) == 2 and len(found.ways) == 1


@pytest.fixture(scope="module")
def library():
    return place_library(tee(), verify=None)


def test_every_way_is_placed_both_ways_and_nothing_placed_is_removed(library) -> None:
    report = library.report
    assert report.ways == 6 and report.placed == 6 and not report.left_out
    plan = plan_navigation(
        dataclasses.replace(tee(), start_position=np.array([1.0, 1.0]), goal_position=np.ones(2)),
        library.policies,
    )
    assert not plan.removed
    ways = {p.id.split(".")[0] for p in library.policies}
    assert len(ways) == 6
    for way in ways:
        a, b = way.split("-")
        assert f"{b}-{a}" in ways


def test_every_stop_at_a_station_prepares_every_way_out_of_it(library) -> None:
    """The prepares graph joins the ways at the stations: each way's stop policy, whichever
    way it arrives, holds its goal set in the first policy of every way leaving there."""
    chains = library.chains
    assert library.report.connected == library.report.stations == 4
    for name, chain in chains.items():
        stop = chain[-1].domain
        assert stop.kind == "stop" and max(stop.goal_set) <= STATION_SET
        station = name.split("-")[1]
        leaving = [c[0].domain for n, c in chains.items() if n.split("-")[0] == station]
        assert leaving
        for first in leaving:
            assert prepares(stop, first), (name, first.id)


def test_the_library_file_is_a_policy_file_that_says_it_is_a_library(library, tmp_path) -> None:
    path = tmp_path / "lib.yaml"
    path.write_text(library.to_yaml())
    document = read_policies_document(load_yaml(path), str(path))
    assert document.library is True and document.map == "lib"
    assert document.policies == library.policies


def test_a_placed_library_s_first_query_reads_its_graph_from_the_cache(
    library, tmp_path, monkeypatch
) -> None:
    """Placing a library screens and links its file's policies through the cache, so the
    first plan of the written file computes neither, and plans as a fresh screening does."""
    from ballbotnav.planning import prepares as module

    store = ResultCache(tmp_path)
    placed = place_library(tee(), verify=None, cache=store)
    assert placed.policies == library.policies and store.misses == 1
    path = tmp_path / "lib.yaml"
    path.write_text(placed.to_yaml())
    policies = read_policies_document(load_yaml(path), str(path)).policies
    query = dataclasses.replace(
        tee(), start_position=np.array([1.0, 1.0]), goal_position=np.array([7.0, 7.0])
    )
    fresh = plan_navigation(query, policies)

    def fail(*_args, **_kwargs):
        raise AssertionError("screened or linked again")

    monkeypatch.setattr(module, "screen_arrays", fail)
    monkeypatch.setattr(module, "prepares_links", fail)
    first = plan_navigation(query, policies, store=store)
    assert store.hits == 1
    assert first.success and first.path == fresh.path and first.cost == fresh.cost
    assert first.to_document("m", "p") == fresh.to_document("m", "p")


def test_a_query_follows_its_goal_s_tree_at_the_cost_a_star_finds(library) -> None:
    world = tee()
    lib = PolicyLibrary(world, library.policies)
    rests = np.array(sorted({tuple(c[-1].domain.goal_position) for c in library.chains.values()}))
    for a in rests:
        for b in rests:
            if np.allclose(a, b):
                continue
            query = lib.query(np.r_[a, 0.0, 0.0], b)
            plan = plan_navigation(
                dataclasses.replace(world, start_position=a, goal_position=b), library.policies
            )
            assert plan.success
            assert query.cost == pytest.approx(plan.cost, abs=1e-9)
            assert query.path[-1] in plan.goal_domains
            assert lib.tree(b) is lib.tree(b)  # built once per goal


def test_a_query_the_library_does_not_hold_is_linked_to_it(library) -> None:
    world = dataclasses.replace(
        tee(), start_position=np.array([6.5, 4.0]), goal_position=np.array([2.5, 1.0])
    )
    before = plan_navigation(world, library.policies)
    assert not before.success
    links = link_query(world, library.policies, verify=None)
    assert links.start and links.goal
    assert all(p.id.startswith("start.") for p in links.start)
    assert all(p.id.startswith("goal.") for p in links.goal)
    assert max(links.start[-1].goal_set) <= STATION_SET
    plan = plan_navigation(world, library.policies + links.policies)
    assert plan.success
    assert plan.path[0].startswith("start.") and plan.path[-1].startswith("goal.")
    assert any(not pid.startswith(("start.", "goal.")) for pid in plan.path)


def test_a_link_placed_once_is_read_from_the_cache_for_its_end_alone(
    library, tmp_path, monkeypatch
) -> None:
    """A query asked again places nothing and builds no roadmap; a new start with the same
    goal places only its start link (the goal link does not depend on the start); an entry
    that does not hold a link is placed again."""
    from ballbotnav.placement import links as links_module
    from ballbotnav.placement import placer

    world = dataclasses.replace(
        tee(), start_position=np.array([6.5, 4.0]), goal_position=np.array([2.5, 1.0])
    )
    cache = ResultCache(tmp_path)
    first = link_query(world, library.policies, verify=None, cache=cache)
    placed = []
    real_place = placer.place

    def counting(query, *args, **kwargs):
        placed.append((tuple(query.start_position), tuple(query.goal_position)))
        return real_place(query, *args, **kwargs)

    monkeypatch.setattr(placer, "place", counting)
    again = link_query(world, library.policies, verify=None, cache=cache)
    assert again == first and placed == []
    monkeypatch.setattr(
        links_module, "_roadmap", lambda *_: pytest.fail("a roadmap was built for cached links")
    )
    assert link_query(world, library.policies, verify=None, cache=cache) == first
    monkeypatch.undo()
    monkeypatch.setattr(placer, "place", counting)
    moved = dataclasses.replace(world, start_position=np.array([7.5, 5.0]))
    other = link_query(moved, library.policies, verify=None, cache=cache)
    assert other.goal == first.goal and other.start != first.start
    assert placed and all(goal != (2.5, 1.0) for _, goal in placed)
    for entry in tmp_path.rglob("*.json"):  # every entry a result that is no link
        stored = load_yaml(entry)
        cache.put(stored["key"], {"specs": "none"})
    placed.clear()
    assert link_query(world, library.policies, verify=None, cache=cache) == first
    assert placed


class _Counting(InProcessEngine):
    def __init__(self) -> None:
        super().__init__()
        self.tasks = 0

    def submit(self, fn, tasks):
        self.tasks += len(tasks)
        super().submit(fn, tasks)


def test_verification_is_cached_per_policy(library, tmp_path) -> None:
    """Checked again after one policy changed, only that policy's samples run again."""
    from ballbotnav.dynamics.params import RobotParams

    settings = CheckSettings(samples=20)
    cache = ResultCache(tmp_path)
    chain = next(iter(library.chains.values()))
    specs = [link.spec for link in chain]
    domains = [link.domain for link in chain]
    first = _Counting()
    verify_policies(RobotParams.default(), domains, settings, engine=first, cache=cache)
    assert first.tasks == len(domains)
    x, y = specs[0].goal
    edited = [Domain.from_policy(dataclasses.replace(specs[0], goal=(x + 0.01, y))), *domains[1:]]
    again = _Counting()
    verify_policies(RobotParams.default(), edited, settings, engine=again, cache=cache)
    assert again.tasks == 1


def test_a_stop_into_a_station_left_by_an_end_shape_gets_a_goal_set_it_holds() -> None:
    """At a dead end by a wall (the office grid's station S0) the only way out begins with a
    k 0.2 end shape, too small to hold a station stop's 0.02 goal set turned 180 degrees; the
    stop's goal set shrinks until it does, and the way out is left as it is."""
    from ballbotnav.geometry.policy_spec import PolicySpec
    from ballbotnav.placement import library as placing
    from ballbotnav.placement.shapes import shape

    def link(spec: PolicySpec):
        return placing.Link(spec, Domain.from_policy(spec), shape(0, "flow", 0.35), 0.0)

    stop = PolicySpec(
        "S1-S0.13", "stop", (0.903, 6.346), -175.32, 0.0, (0.18, 0.12, 0.18, 0.135), 0.3, 2.0,
        (0.02, 0.02),
    )  # fmt: skip
    out = PolicySpec(
        "S0-S1.01", "flow", (1.121, 6.366), 5.2, 0.07, (0.04, 0.04, 0.12, 0.09), 0.2, 4.0,
        (0.02, 0.02),
    )  # fmt: skip
    assert not prepares(Domain.from_policy(stop), Domain.from_policy(out))
    legs = [
        placing._Leg("S1-S0", None, 1, 0, np.zeros(2), np.zeros(2), np.zeros((2, 2))),
        placing._Leg("S0-S1", None, 0, 1, np.zeros(2), np.zeros(2), np.zeros((2, 2))),
    ]
    chains = {"S1-S0": (link(stop),), "S0-S1": (link(out),)}
    ways = placing._Ways(tee(), None, 0.35, legs, chains)
    assert ways.fit_stations() == {"S1-S0"}
    fitted = chains["S1-S0"][-1]
    assert max(fitted.spec.goal_set) < 0.02
    assert prepares(fitted.domain, chains["S0-S1"][0].domain)
    assert chains["S0-S1"][0].spec == out

"""A plan's screening and prepares links kept in a result store (issue 18: a library screened
and linked once, every later query reading them), and what lets a cached plan run without
the compiled code: the numpy form of the domain test and the grid's lattice-free point check.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import shapely
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from ballbotnav.dynamics.params import RobotParams
from ballbotnav.geometry.domain_kernels import inside_kernel
from ballbotnav.geometry.domains import DomainArrays, inside_local
from ballbotnav.geometry.polygon_field import PolygonField
from ballbotnav.io.cache import ResultCache
from ballbotnav.io.maps import load_map
from ballbotnav.io.policies import load_policies
from ballbotnav.planning import prepares
from ballbotnav.planning.plan import plan_navigation

ROOT = Path(__file__).parents[2]
MAPS = ROOT / "maps"


@pytest.fixture(scope="module")
def paper():
    return load_map(MAPS / "paper.yaml"), load_policies(MAPS / "paper-policies.yaml")


def _same_plan(a, b) -> None:
    assert a.path == b.path and a.cost == b.cost and a.step_costs == b.step_costs
    assert a.start_domains == b.start_domains and a.goal_domains == b.goal_domains
    assert a.to_document("m", "p") == b.to_document("m", "p")


def _forbid_recomputing(monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(*_args, **_kwargs):
        raise AssertionError("recomputed what the store holds")

    monkeypatch.setattr(prepares, "screen_arrays", fail)
    monkeypatch.setattr(prepares, "prepares_links", fail)


def test_a_stored_screening_gives_the_same_plan_without_recomputing(
    paper, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    world, policies = paper
    store = ResultCache(tmp_path)
    fresh = plan_navigation(world, policies)
    first = plan_navigation(world, policies, store=store)
    assert store.misses == 1 and store.hits == 0
    _forbid_recomputing(monkeypatch)
    again = plan_navigation(world, policies, store=store)
    assert store.hits == 1
    for plan in (first, again):
        _same_plan(fresh, plan)
        assert plan.removed == fresh.removed
        np.testing.assert_array_equal(plan.links.source, fresh.links.source)
        np.testing.assert_array_equal(plan.links.target, fresh.links.target)
        assert plan.links.weight.tobytes() == fresh.links.weight.tobytes()
        assert plan.links.candidates == fresh.links.candidates
        assert [s.clearance for s in plan.screening] == [s.clearance for s in fresh.screening]
        assert [s.collides for s in plan.screening] == [s.collides for s in fresh.screening]


def test_another_map_radius_or_policy_set_is_screened_again(paper, tmp_path: Path) -> None:
    world, policies = paper
    store = ResultCache(tmp_path)
    plan_navigation(world, policies, store=store)
    # One obstacle moved by a micrometre, the robot a millimetre wider, one policy moved.
    first = world.obstacles[0]
    nudged = dataclasses.replace(first, core=shapely.affinity.translate(first.core, 1e-6))
    moved = dataclasses.replace(world, obstacles=(nudged, *world.obstacles[1:]))
    wider = dataclasses.replace(world, robot_radius=(world.robot_radius or 0.2) + 1e-3)
    shifted = [dataclasses.replace(policies[0], goal=(9.0, 9.0)), *policies[1:]]
    for w, p in ((moved, policies), (wider, policies), (world, shifted)):
        misses = store.misses
        _same_plan(plan_navigation(w, p), plan_navigation(w, p, store=store))
        assert store.misses == misses + 1


@pytest.mark.parametrize(
    "damage",
    [
        lambda r: r.update(gap=r["gap"][:-1]),  # written for another number of domains
        lambda r: r.update(source=[10**6, *r["source"][1:]]),  # a link to no row
        lambda r: r.update(touches=7),  # not a list
        lambda r: r.pop("target"),
    ],
)
def test_an_entry_that_does_not_fit_is_recomputed(paper, tmp_path: Path, damage) -> None:
    world, policies = paper
    store = ResultCache(tmp_path)
    fresh = plan_navigation(world, policies, store=store)
    (entry,) = tmp_path.rglob("*.json")
    stored = json.loads(entry.read_text())
    damage(stored["result"])
    key = stored["key"]
    store.put(key, stored["result"])  # a valid checksum over a result that does not fit
    _same_plan(fresh, plan_navigation(world, policies, store=store))


def test_field_digests_follow_the_field(paper) -> None:
    world, _ = paper
    field = world.field
    assert PolygonField(world.static_obstacles, world.bounds).digest == field.digest
    assert PolygonField(world.static_obstacles[1:], world.bounds).digest != field.digest
    bounds = (*world.bounds[:3], world.bounds[3] + 1e-9)
    assert PolygonField(world.static_obstacles, bounds).digest != field.digest


def test_grid_digest_follows_the_cells_and_the_unknown_choice() -> None:
    office = load_map(MAPS / "office.yaml")
    free = load_map(MAPS / "office.yaml", unknown="free")
    again = load_map(MAPS / "office.yaml")
    assert office.field.digest == again.field.digest
    assert office.field.blocked.sum() != free.field.blocked.sum()
    assert office.field.digest != free.field.digest


def test_domain_digest_is_over_the_numbers_not_the_ids(paper) -> None:
    _, policies = paper
    arrays = DomainArrays.from_specs(policies)
    renamed = dataclasses.replace(arrays, ids=tuple(f"x{k}" for k in range(len(arrays))))
    assert renamed.digest == arrays.digest
    nudged = arrays.cone_length.copy()
    nudged[3] = np.nextafter(nudged[3], np.inf)
    changed = dataclasses.replace(arrays, cone_length=nudged)
    assert changed.digest != arrays.digest


_local = st.floats(-3.0, 3.0, allow_nan=False)
_axis = st.floats(0.01, 2.0)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(st.tuples(_local, _local, _local, _local), min_size=1, max_size=40),
    st.tuples(_axis, _axis, _axis, _axis),
    st.floats(0.05, 2.0),
)
def test_numpy_and_compiled_domain_tests_agree(states, axes, h) -> None:
    """The one formula, evaluated by numpy on arrays and compiled for one state, says the
    same of every state, boundaries included (the cap's and the cone's surfaces): numba's
    ``&`` and ``|`` on scalars and numpy's on arrays agree. Whether the formula is the
    paper's is for tests/geometry/test_domains.py."""
    local = np.array(states, dtype=float)
    # States on the surfaces: on the tip's axis at the cap's end, and on the cone's rim.
    local = np.vstack(
        [local, [-h - axes[0], 0, 0, 0], [-h, axes[1], 0, 0], [-0.5 * h, 0.5 * axes[1], 0, 0]]
    )
    numpy_says = inside_local(local, np.array(axes), h)
    compiled = [bool(inside_kernel(*row, *axes, h)) for row in local.tolist()]
    assert numpy_says.tolist() == compiled


@pytest.fixture(scope="module")
def office():
    return load_map(MAPS / "office.yaml")


def test_grid_point_check_is_the_lattice_distance_near_obstacles(office) -> None:
    """:meth:`GridField.near` (exact, from the cells nearby) agrees with the lattice's
    distance within its rounding where the distance is within reach, and says inf beyond."""
    field = office.field
    rng = np.random.default_rng(3)
    xmin, ymin, xmax, ymax = office.bounds
    points = rng.uniform([xmin, ymin], [xmax, ymax], size=(300, 2))
    reach = 0.5
    gap, names = field.near(points, reach)
    lattice = field.distance(points)
    nearest = field.nearest(points).names
    within = lattice <= reach - 1e-5
    assert within.sum() > 50 and (~within).sum() > 50
    np.testing.assert_allclose(gap[within], lattice[within], atol=2e-6)
    assert all(names[k] == nearest[k] for k in np.flatnonzero(within & (lattice > 0)).tolist())
    beyond = lattice > reach + 1e-5
    assert np.isinf(gap[beyond]).all() and all(names[k] == "" for k in np.flatnonzero(beyond))


_FLOW = {"type": "flow", "speed": 0.175, "cone_length": 0.5, "outer_scale": 1.75}
OFFICE_WAY = [
    {"id": "W.01", **_FLOW, "goal": [1.629, 4.199], "heading": 2.25,
     "ellipsoid": [0.3, 0.2, 0.3, 0.225], "goal_set": [0.04, 0.04]},
    {"id": "W.02", **_FLOW, "goal": [2.252, 4.162], "heading": -10.45,
     "ellipsoid": [0.3, 0.2, 0.2, 0.225], "goal_set": [0.04, 0.04]},
    {"id": "W.03", **_FLOW, "goal": [2.759, 3.905], "heading": -33.26,
     "ellipsoid": [0.3, 0.2, 0.2, 0.225], "goal_set": [0.04, 0.04]},
    {"id": "W.04", "type": "stop", "goal": [3.59, 3.36], "heading": -33.26,
     "ellipsoid": [0.42, 0.28, 0.42, 0.315], "cone_length": 0.7, "outer_scale": 2,
     "goal_set": [0.02, 0.02]},
]  # fmt: skip
"""A way of the office grid's library, as ``place --cover`` placed it."""


@pytest.mark.parametrize("scenario", ["paper", "office grid"])
def test_a_cached_plan_reads_its_graph_and_loads_no_compiler(
    tmp_path: Path, scenario, cli_probe
) -> None:
    if scenario == "paper":
        args = ["plan", str(MAPS / "paper.yaml"), str(MAPS / "paper-policies.yaml")]
    else:
        way = tmp_path / "way.yaml"
        way.write_text(yaml.safe_dump({"policies": OFFICE_WAY}))
        args = ["plan", str(MAPS / "office.yaml"), str(way), "--start", "1.23,4.18"]
        args += ["--goal", "3.59,3.36"]
    args += ["--no-plots", "-q"]
    cache = ["--cache", str(tmp_path / "cache")]
    cold, cold_compiled = cli_probe(*args, *cache, "-o", tmp_path / "a")
    warm, warm_compiled = cli_probe(*args, *cache, "-o", tmp_path / "b")
    bare, bare_compiled = cli_probe(*args, "--no-cache", "-o", tmp_path / "c")
    for run in (cold, warm, bare):
        assert run.returncode == 0, run.stderr
    assert cold_compiled  # it screened and linked: compiled code
    assert not warm_compiled
    assert bare_compiled  # --no-cache reads nothing
    text = {d: (tmp_path / d / "plan.json").read_text() for d in "abc"}
    assert text["a"] == text["b"] == text["c"]
    assert json.loads(text["a"])["path"]


def test_cache_and_no_cache_exclude_each_other(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "ballbotnav", "plan", str(MAPS / "paper.yaml"),
         str(MAPS / "paper-policies.yaml"), "--no-cache", "--cache", str(tmp_path), "-o",
         str(tmp_path / "out")],
        capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 2
    assert "--no-cache and --cache exclude each other" in done.stderr
    assert not (tmp_path / "out").exists()


def test_a_point_off_a_rotated_grid_is_inside_occupied_cells() -> None:
    """A rotated grid's bounds are its image's bounding box: a point within them but off the
    image lies in no free cell, and the lattice-free check says so as the lattice did."""
    from ballbotnav.geometry.grid_field import GridField
    from ballbotnav.geometry.occupancy import Cell, GridTransform, OccupancyGrid
    from ballbotnav.io.maps import point_problems

    cells = np.full((40, 60), Cell.FREE, dtype=np.uint8)
    field = GridField(OccupancyGrid(cells, GridTransform(0.05, (0.0, 0.0), 0.7, (40, 60)), "r"))
    xmin, ymin, xmax, ymax = field.bounds
    off = [(xmin + 0.05, ymax - 0.05), (xmax - 0.05, ymin + 0.05)]
    inside = [(0.6, 1.2)]
    points = np.array(off + inside)
    np.testing.assert_array_equal(field.distance(points)[:2], 0.0)
    gap, names = field.near(points, 0.0)
    assert gap[:2].tolist() == [0.0, 0.0] and names[:2] == ("occupied cells",) * 2
    for point in off:
        (problem,) = point_problems({"start": point}, field.bounds, field, (), "r.yaml")
        assert problem.message == "lies inside occupied cells"
    assert point_problems({"start": inside[0]}, field.bounds, field, (), "r.yaml") == []


def test_a_policy_library_reads_its_graph_from_the_store(
    paper, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from ballbotnav.planning.library import PolicyLibrary

    world, policies = paper
    store = ResultCache(tmp_path)
    built = PolicyLibrary(world, policies, store=store)
    _forbid_recomputing(monkeypatch)
    read = PolicyLibrary(world, policies, store=store)
    assert read.ids == built.ids and store.hits == 1
    a, b = world.start_position, world.goal_position
    assert read.query(np.r_[a, 0.0, 0.0], b) == built.query(np.r_[a, 0.0, 0.0], b)


def _screened_equal(a, b) -> None:
    (ca, ka, la), (cb, kb, lb) = a, b
    assert ca.touches == cb.touches
    assert ca.gap.tobytes() == cb.gap.tobytes()
    np.testing.assert_array_equal(ca.in_bounds, cb.in_bounds)
    np.testing.assert_array_equal(ka, kb)
    np.testing.assert_array_equal(la.source, lb.source)
    np.testing.assert_array_equal(la.target, lb.target)
    assert la.weight.tobytes() == lb.weight.tobytes() and la.candidates == lb.candidates


def _library_and_links(paper):
    """The paper scenario's map and policies, their arrays, the robot radius and their
    screening and links done whole (the first policies stand for a library, the last four for
    a query's links)."""
    world, policies = paper
    arrays = DomainArrays.from_specs(policies)
    radius = world.disc_radius(RobotParams.default())
    return world, policies, arrays, radius, prepares.screened_links(arrays, world, radius)


def test_a_library_and_its_query_links_are_kept_apart_and_give_the_same_graph(
    paper, tmp_path: Path
) -> None:
    """The first rows (a library) read as their own set, the rest (a query's links) in an
    entry holding only their screening and the links that involve them: the same screening
    and links, to the bit, as the set screened and linked whole; a second query on the same
    library adds another small entry, not a copy of the library's."""
    world, policies, arrays, radius, whole = _library_and_links(paper)
    store = ResultCache(tmp_path)
    base = len(arrays) - 4
    made = prepares.screened_links(arrays, world, radius, store, base)
    read = prepares.screened_links(arrays, world, radius, store, base)
    _screened_equal(made, whole)
    _screened_equal(read, whole)
    sizes = {p: len(json.loads(p.read_text())["result"]["gap"]) for p in tmp_path.rglob("*.json")}
    assert sorted(sizes.values()) == [4, base]
    other = DomainArrays.from_specs([*policies[:base], *policies[base + 1 :]])
    _screened_equal(
        prepares.screened_links(other, world, radius, store, base),
        prepares.screened_links(other, world, radius),
    )
    sizes = [len(json.loads(p.read_text())["result"]["gap"]) for p in tmp_path.rglob("*.json")]
    assert sorted(sizes) == [3, 4, base]


def test_a_query_extension_that_does_not_fit_is_recomputed(paper, tmp_path: Path) -> None:
    world, _, arrays, radius, whole = _library_and_links(paper)
    store = ResultCache(tmp_path)
    base = len(arrays) - 4
    prepares.screened_links(arrays, world, radius, store, base)
    for entry in tmp_path.rglob("*.json"):
        stored = json.loads(entry.read_text())
        result = stored["result"]
        if len(result["gap"]) == 4:  # the extension: a link among the library's rows
            result["source"], result["target"] = [0], [1]
            store.put(stored["key"], result)
    _screened_equal(prepares.screened_links(arrays, world, radius, store, base), whole)

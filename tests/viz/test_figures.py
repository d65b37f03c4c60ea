"""What the figures show (issue 12 §3), checked on their artists, not their pixels: the
colour key and the policy names at their tips, the tracking-error panel, the lean limit,
the map's aspect ratio, legible obstacle names and ids drawn literally."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from matplotlib import cbook
from matplotlib.collections import LineCollection, PathCollection

from ballbotnav.execution.modes import Outcome
from ballbotnav.geometry.domains import Domain
from ballbotnav.io.bundled import bundled_scenario
from ballbotnav.io.scenario import load_scenario
from ballbotnav.planning.plan import plan_navigation
from ballbotnav.viz import canvas, paths_figure, plan_figure, prepares_figure, time_plots

ROOM_IDS = ["$F_1$", "F2", "$\\frac", "S"]


@pytest.fixture(scope="module")
def room_plan(tmp_path_factory: pytest.TempPathFactory, make_room):
    scenario = make_room(tmp_path_factory.mktemp("room"))
    return plan_navigation(scenario.map, scenario.policies, scenario.robot)


@pytest.fixture(scope="module")
def room_run(tmp_path_factory: pytest.TempPathFactory, make_room):
    from ballbotnav.execution.simulation import simulate

    sim = simulate(make_room(tmp_path_factory.mktemp("run")))
    assert sim.outcome is Outcome.REACHED
    return sim


def _texts(figure) -> list:
    figure.canvas.draw()  # renders every text: a mathtext parse error would raise here
    return [t for t in figure.findobj(lambda a: hasattr(a, "get_text")) if t.get_text()]


def _assert_literal(figure) -> None:
    for text in _texts(figure):
        assert not cbook.is_math_text(text.get_text()), text.get_text()


def test_literal_escapes_every_dollar() -> None:
    assert canvas.literal("$x$") == r"\$x\$"
    assert not cbook.is_math_text(canvas.literal("$\\frac$ and $y$"))
    assert canvas.literal("plain") == "plain"


def test_map_figures_take_the_maps_aspect_ratio(room_plan) -> None:
    for figure in (plan_figure.plot_plan(room_plan), prepares_figure.plot_prepares(room_plan)):
        figure.canvas.draw()
        (ax,) = figure.axes
        box = ax.get_window_extent()
        assert box.width / box.height == pytest.approx(12 / 8, rel=0.03)
        # No white bands: the map fills the figure's height but for the title and labels.
        assert box.height / (figure.get_figheight() * figure.dpi) > 0.8
        legends = [legend.get_window_extent() for legend in figure.legends]
        assert legends and all(legend.x0 >= box.x1 for legend in legends)  # beside the map


def test_obstacle_names_are_legible_on_thin_walls_and_small_posts(room_plan) -> None:
    figure = plan_figure.plot_plan(room_plan)
    texts = {t.get_text(): t for t in _texts(figure)}
    wall, post, upright, block = (
        texts[canvas.literal(i)] for i in ("$W_1$", "post", "$\\frac$", "block")
    )
    ax = figure.axes[0]
    to_data = ax.transData.inverted()
    # Beside the thin ones (above a lying wall, right of a post or an upright wall) ...
    wall_box = to_data.transform(wall.get_window_extent())
    assert wall_box[0, 1] >= 6.1 - 1e-9 and wall_box[0, 0] < 6 < wall_box[1, 0]
    assert to_data.transform(post.get_window_extent())[0, 0] >= 9.6 - 1e-9
    assert to_data.transform(upright.get_window_extent())[0, 0] >= 11.1 - 1e-9
    # ... on a block that holds them; dark on a white halo, above the footprints and paths.
    assert block.get_position() == pytest.approx((1.75, 1.0), abs=0.3)
    for text in (wall, post, upright, block):
        assert text.get_color() == "black" and text.get_path_effects()
        assert text.get_zorder() > 8


def test_ids_are_drawn_literally(room_plan, tmp_path: Path) -> None:
    for figure in (plan_figure.plot_plan(room_plan), prepares_figure.plot_prepares(room_plan)):
        _assert_literal(figure)
        shown = {t.get_text() for t in _texts(figure)}
        assert any(text.endswith(canvas.literal("$\\frac")) for text in shown)
    canvas.save_figure(plan_figure.plot_plan(room_plan), tmp_path / "plan.png")
    assert (tmp_path / "plan.png").read_bytes().startswith(b"\x89PNG")


def test_prepares_tells_stop_and_flow_policies_apart(tmp_path: Path, make_room) -> None:
    scenario = make_room(tmp_path, "  - {id: T, type: stop, goal: [5, 3.2], heading: 90}\n")
    plan = plan_navigation(scenario.map, scenario.policies, scenario.robot)
    assert not plan.removed
    figure = prepares_figure.plot_prepares(plan)
    labels = [t.get_text() for legend in figure.legends for t in legend.get_texts()]
    assert "flow policy" in labels and "stop policy" in labels
    groups = [c for c in figure.axes[0].collections if isinstance(c, PathCollection)]
    sizes = sorted(len(c.get_offsets()) for c in groups)
    kinds = [d.kind for d in plan.domains]
    assert sizes == sorted([kinds.count("flow"), kinds.count("stop")])
    paths = {tuple(map(tuple, c.get_paths()[0].vertices.round(3))) for c in groups}
    assert len(paths) == 2  # two marker shapes
    title = figure.axes[0].get_title()
    assert "removed" not in title and title.startswith("prepares graph: 5 kept domains, ")


def test_prepares_says_how_many_were_removed() -> None:
    paper = load_scenario(*bundled_scenario("paper").paths)
    plan = plan_navigation(paper.map, paper.policies, paper.robot)
    title = prepares_figure.plot_prepares(plan).axes[0].get_title()
    assert "(3 removed, not shown)" in title


@pytest.mark.slow
def test_paths_has_a_colour_key_and_names_each_policy_at_its_tip(room_run) -> None:
    figure = paths_figure.plot_paths(room_run)
    _assert_literal(figure)
    (key,) = [legend for legend in figure.legends if legend.get_title().get_text()]
    assert key.get_title().get_text() == "active policy"
    executed = room_run.execution.executed[0]
    assert executed == ROOM_IDS
    assert [t.get_text() for t in key.get_texts()] == [canvas.literal(i) for i in ROOM_IDS]
    colour = {
        t.get_text(): tuple(line.get_color())
        for t, line in zip(key.get_texts(), key.get_lines(), strict=True)
    }
    ax = figure.axes[0]
    tips = {a.get_text(): a for a in ax.texts if a.get_text() in colour}
    for pid in ROOM_IDS:  # the first one included, at its domain's tip, in its colour
        domain: Domain = room_run.plan.domain(pid)
        assert tips[canvas.literal(pid)].xy == pytest.approx(tuple(domain.goal_position))
        assert tuple(tips[canvas.literal(pid)].get_color()) == colour[canvas.literal(pid)]
    # The path's colours are the key's: each step in its active policy's colour.
    (path,) = [c for c in ax.collections if isinstance(c, LineCollection) and c.get_zorder() == 8]
    sequence = room_run.execution.sequence
    active = room_run.execution.policy[0, : int(room_run.execution.steps[0])][:-1]
    expected = np.array([colour[canvas.literal(sequence[k])] for k in active])
    assert np.allclose(path.get_colors(), expected)
    # Inner domains are visible: filled, in their policy's colour.
    inner = [c for c in ax.collections if type(c).__name__ == "PolyCollection" and c.get_alpha()]
    assert len(inner) == len(ROOM_IDS)


@pytest.mark.slow
def test_positions_has_a_tracking_error_panel(room_run) -> None:
    figure = time_plots.plot_positions(room_run)
    top, middle, error = figure.axes
    assert (top.get_ylabel(), middle.get_ylabel()) == ("x [m]", "y [m]")
    assert error.get_ylabel() == "tracking error [m]" and error.get_xlabel() == "t [s]"
    (line,) = [line for line in error.get_lines() if line.get_label() == "|p - p_des|"]
    x_actual = top.get_lines()[0].get_ydata()
    x_desired = top.get_lines()[1].get_ydata()
    y_actual = middle.get_lines()[0].get_ydata()
    y_desired = middle.get_lines()[1].get_ydata()
    expected = np.hypot(x_actual - x_desired, y_actual - y_desired)
    assert np.allclose(line.get_ydata(), expected) and expected.max() > 0


@pytest.mark.slow
def test_body_angles_draw_the_lean_limit(room_run) -> None:
    figure = time_plots.plot_body_angles(room_run)
    limit = np.degrees(room_run.robot.lean_limit)
    for ax in figure.axes:
        levels = sorted(
            line.get_ydata()[0] for line in ax.get_lines() if line.get_linestyle() == ":"
        )
        assert levels == pytest.approx([-limit, limit])
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert f"lean limit ±{limit:g}°" in labels


def _lab(rgb) -> np.ndarray:
    """CIELAB (D65) of sRGB colours, for colour differences as seen (CIE76)."""
    c = np.asarray(rgb, float)[..., :3]
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    xyz = linear @ np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722],
                             [0.0193, 0.1192, 0.9505]]).T / [0.95047, 1.0, 1.08883]  # fmt: skip
    f = np.where(xyz > (6 / 29) ** 3, np.cbrt(xyz), xyz / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[:, 1] - 16, 500 * (f[:, 0] - f[:, 1]), 200 * (f[:, 1] - f[:, 2])], 1)


def test_every_policy_gets_a_colour_told_apart_however_many_there_are():
    """Past 18 policies the golden-ratio hues of one colour map came round to nearly the
    same colour (the corridor's P01 and P14, P04 and P17: a difference of 5.8 in CIELAB,
    where 2.3 is barely seen): every pair of the key must differ clearly (>= 15)."""
    from ballbotnav.viz.canvas import distinct_colors

    grey = _lab([[0.5, 0.5, 0.5]])  # station keeping's
    for count in (5, 18, 19, 22, 30, 40):
        colours = distinct_colors(count)
        assert len(colours) == count and len(set(colours)) == count, count
        lab = _lab(colours)
        gaps = np.linalg.norm(lab[:, None] - lab[None], axis=-1)
        np.fill_diagonal(gaps, np.inf)
        assert gaps.min() >= 15, (count, gaps.min())
        assert np.linalg.norm(lab - grey, axis=-1).min() >= 15, count
    assert distinct_colors(5) == distinct_colors(40)[:5]  # a colour does not depend on the count
    assert len(set(distinct_colors(1000))) == 1000


@pytest.fixture(scope="module")
def entering(tmp_path_factory: pytest.TempPathFactory, make_room):
    """The room with a cart that enters it from below the map: at t = 0 it is outside the
    bounds, 2.5 m below them."""
    from ballbotnav.execution.simulation import simulate

    folder = tmp_path_factory.mktemp("entering")
    room = make_room(folder)
    text = (folder / "room.yaml").read_text()
    cart = "  - {id: cart, circle: {center: [6, -2.5], radius: 0.3}, velocity: [0, 0.05]}\n"
    (folder / "room.yaml").write_text(text + cart)
    scenario = load_scenario(folder / "room.yaml", folder / "room-policies.yaml")
    assert scenario.map.moving_obstacles and room.map.bounds == scenario.map.bounds
    return simulate(scenario)


def _inside(ax, box) -> bool:
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    return x0 <= box[0] and box[2] <= x1 and y0 <= box[1] and box[3] <= y1


def test_a_moving_obstacle_is_on_the_plot_where_it_starts(entering) -> None:
    from ballbotnav.viz.animation import _Scene

    sim = entering
    (cart,) = sim.scenario.map.moving_obstacles
    start = cart.shape_at(0.0).bounds
    figures = [plan_figure.plot_plan(sim.plan), paths_figure.plot_paths(sim)]
    for figure in [*figures, _Scene(sim).figure]:
        ax = figure.axes[0]
        assert _inside(ax, start), ax.get_ylim()
        label = next(t for t in _texts(figure) if t.get_text() == "cart")
        box = label.get_window_extent()
        frame = ax.get_window_extent()
        assert frame.x0 <= box.x0 and box.x1 <= frame.x1 and frame.y0 <= box.y0, "cart's label"
        # The map keeps its aspect: the figure grows with the view.
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        assert frame.width / frame.height == pytest.approx((x1 - x0) / (y1 - y0), rel=0.03)
    # paths.png shows where it came closest too.
    ax = figures[1].axes[0]
    t = np.arange(int(sim.execution.steps[0])) * sim.robot.control_dt
    xy = paths_figure.run_signals(sim)["ext"][:, :2]
    k = int(np.argmin(cart.distance(xy, t)))
    assert _inside(ax, cart.shape_at(t[k]).bounds)


CLUTTER = """\
name: clutter
bounds: [-1, 0, 11, 6]
start: {position: [1, 3]}
goal: {position: [8, 3]}
obstacles:
  - {id: roomB, circle: {center: [5, 5.0], radius: 0.04}}
  - {id: pillarB1, circle: {center: [5, 5.1], radius: 0.04}}
  - {id: all, circle: {center: [5.02, 5.2], radius: 0.04}}
  - {id: crate, polygon: [[3, 0.4], [3.6, 0.4], [3.6, 0.9], [3, 0.9]]}
  - {id: box2, polygon: [[3.1, 0.95], [3.7, 0.95], [3.7, 1.3], [3.1, 1.3]]}
  - {id: cart, circle: {center: [9.6, -1.5], radius: 0.3}, velocity: [0, 0.3]}
"""
CLUTTER_POLICIES = """\
defaults: {ellipsoid: [0.6, 0.5, 0.6, 0.45], cone_length: 1.0, speed: 0.3,
           goal_set: [0.05, 0.05]}
policies:
  - {id: F1, type: flow, goal: [2.2, 3], heading: 0}
  - {id: F2, type: flow, goal: [3.7, 3], heading: 0}
  - {id: F3, type: flow, goal: [5.2, 3], heading: 0}
  - {id: F4, type: flow, goal: [6.7, 3], heading: 0}
  - {id: S, type: stop, goal: [8, 3], heading: 0, cone_length: 0.5,
     ellipsoid: [1.1, 0.5, 1.5, 1.0]}
"""


@pytest.fixture(scope="module")
def cluttered(tmp_path_factory: pytest.TempPathFactory):
    """A map made to crowd labels: three posts 10 cm apart (their ids drawn beside them, on
    top of one another: 'roomBpillarB1all'), two blocks touching, a cart entering the map,
    and three pushes 0.1 s apart at one spot, which the robot recovers from there."""
    from ballbotnav.execution.disturbances import Disturbances, Push
    from ballbotnav.execution.simulation import simulate

    folder = tmp_path_factory.mktemp("clutter")
    (folder / "clutter.yaml").write_text(CLUTTER)
    (folder / "clutter-policies.yaml").write_text(CLUTTER_POLICIES)
    scenario = load_scenario(folder / "clutter.yaml", folder / "clutter-policies.yaml")
    pushes = tuple(Push(t, 40.0, 0.0, 0.5) for t in (4.0, 4.1, 4.2))
    sim = simulate(scenario, disturbances=Disturbances(pushes=pushes))
    assert sim.outcome is Outcome.REACHED
    events = [e.t for e in sim.execution.events[0] if e.kind in ("recover", "replan")]
    assert len(events) >= 3
    return sim


def _worst_overlap(figure) -> tuple[float, str, str]:
    """The largest area [px^2] two drawn labels of the map share, and which."""
    figure.canvas.draw()
    ax = figure.axes[0]
    renderer = figure.canvas.get_renderer()
    texts = [t for t in ax.texts if t.get_visible() and t.get_text()]
    boxes = [t.get_window_extent(renderer) for t in texts]
    worst = (0.0, "", "")
    for i, a in enumerate(boxes):
        for j in range(i):
            b = boxes[j]
            w = min(a.x1, b.x1) - max(a.x0, b.x0)
            h = min(a.y1, b.y1) - max(a.y0, b.y0)
            if w > 0 and h > 0 and w * h > worst[0]:
                worst = (w * h, texts[i].get_text(), texts[j].get_text())
    return worst


def test_labels_do_not_overlap_on_a_crowded_map(cluttered) -> None:
    """Obstacle ids, policy ids, push, recovery and replan times: every label is read."""
    from ballbotnav.placement.placer import place
    from ballbotnav.viz.animation import _Scene
    from ballbotnav.viz.placement import plot_placement

    sim = cluttered
    figures = {
        "plan": plan_figure.plot_plan(sim.plan),
        "paths": paths_figure.plot_paths(sim),
        "placement": plot_placement(place(sim.scenario.map, verify=None)),
        "animation": _Scene(sim).figure,
    }
    for name, figure in figures.items():
        area, a, b = _worst_overlap(figure)
        assert area < 1.0, f"{name}: {a!r} and {b!r} share {area:.0f} px^2"
    # Each label stays near what it names: within a few label heights.
    ax = figures["paths"].axes[0]
    post = next(t for t in ax.texts if t.get_text() == "all")
    box = post.get_window_extent()
    anchor = ax.transData.transform((5.06, 5.2))
    assert abs((box.y0 + box.y1) / 2 - anchor[1]) < 5 * box.height
    assert box.x0 - 5 * box.height < anchor[0] < box.x1 + 5 * box.height

"""``simulate --animate``: what each frame shows, the playback speed, size and format."""

from __future__ import annotations

import io
import os
import stat
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib.colors import to_rgb
from PIL import Image

from ballbotnav.cli import cli
from ballbotnav.execution.disturbances import Disturbances, Push
from ballbotnav.execution.modes import Outcome
from ballbotnav.viz import animation
from ballbotnav.viz.animation import FPS, MAX_SECONDS, animate_run, frame_timing

PUSH = Push(6.0, 12.0, 0.0, 0.5)


@pytest.fixture(scope="module")
def pushed_run(tmp_path_factory: pytest.TempPathFactory, make_room):
    from ballbotnav.execution.simulation import simulate

    scenario = make_room(tmp_path_factory.mktemp("anim"))
    return simulate(scenario, disturbances=Disturbances(pushes=(PUSH,)))


@pytest.mark.parametrize(
    ("duration", "speed"), [(5.0, 1), (18.0, 1), (18.1, 2), (43.4, 3), (300.0, 17), (1e5, 5556)]
)
def test_playback_is_sped_up_to_last_under_20_s(duration: float, speed: int) -> None:
    timing = frame_timing(duration)
    assert timing.speed == speed
    assert timing.playback <= MAX_SECONDS + 1 / FPS < 20
    gaps = np.diff(timing.times)
    assert np.allclose(gaps[:-1], speed / FPS) and speed / FPS / 2 <= gaps[-1] < 1.5 * speed / FPS
    assert timing.times[0] == 0.0
    assert timing.times[-1] == duration  # the last frame shows the end of the run


@pytest.mark.slow
def test_each_frame_shows_the_state_at_its_time(pushed_run) -> None:
    sim = pushed_run
    scene = animation._Scene(sim)
    sig = animation.run_signals(sim)
    xy, policy = sig["ext"][:, :2], sig["policy"]
    dt = sim.robot.control_dt
    for t in (0.0, 3.0, PUSH.t + 0.2, 12.0):
        k = round(t / dt)
        scene._place(t, k, xy, sig["phi"], policy[k], speed=2)
        pid = sim.execution.sequence[policy[k]]
        assert scene.disc.center == pytest.approx(tuple(xy[k]))
        assert np.allclose(scene.trail.get_xydata(), xy[: k + 1])
        outer = np.asarray(sim.plan.domain(pid).footprint(outer=True).exterior.coords)
        assert np.allclose(scene.active_outer.get_xy(), outer) and scene.active_outer.get_visible()
        title = scene.title.get_text()
        assert f"t = {t:5.1f} s" in title and animation.literal(f"policy {pid}") in title
        assert "played 2x real time" in title
        (push,) = scene.pushes
        assert push.get_visible() == (PUSH.t <= t <= PUSH.t + 1.0)
        # The lean arrow starts at the robot and points the way the body leans.
        lean = sig["phi"][k]
        start, end = (np.asarray(p) for p in scene.lean._posA_posB)
        assert np.allclose(start, xy[k])
        if np.hypot(*lean) > 1e-4:
            direction = (end - start) / np.hypot(*(end - start))
            assert np.allclose(direction, lean / np.hypot(*lean))


@pytest.mark.slow
def test_the_gif_lasts_under_20_s_is_small_and_reproducible(pushed_run) -> None:
    first = animate_run(pushed_run)
    assert set(first) <= {"run.gif", "run.mp4"}
    gif = Image.open(io.BytesIO(first["run.gif"]))
    timing = frame_timing(float(pushed_run.execution.end_time[0]))
    assert gif.format == "GIF" and gif.n_frames == len(timing.times)
    assert gif.info["duration"] == 1000 / FPS and gif.info["loop"] == 0
    assert gif.n_frames * gif.info["duration"] / 1000 < 20
    assert len(first["run.gif"]) < 10 * 2**20
    scene = animation._Scene(pushed_run)
    assert gif.size == scene.figure.canvas.get_width_height()
    box = scene.ax.get_window_extent()
    assert box.width / box.height == pytest.approx(12.48 / 8.48, rel=0.02)  # the room's view
    gif.seek(0)
    start = np.asarray(gif.convert("RGB"))
    gif.seek(gif.n_frames - 1)
    assert not np.array_equal(start, np.asarray(gif.convert("RGB")))
    assert animate_run(pushed_run)["run.gif"] == first["run.gif"]


def _fake_ffmpeg(folder: Path) -> None:
    """An ``ffmpeg`` that writes what it was given (frame bytes) to its output file."""
    script = folder / "ffmpeg"
    script.write_text('#!/bin/sh\nfor last; do :; done\ncat > "$last"\n')
    script.chmod(script.stat().st_mode | stat.S_IEXEC)


@pytest.mark.slow
def test_simulate_animate_writes_the_gif_and_an_mp4_with_ffmpeg(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, make_room
) -> None:
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    _fake_ffmpeg(bin_dir)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    make_room(tmp_path)
    out = tmp_path / "out"
    args = ["simulate", str(tmp_path / "room.yaml"), str(tmp_path / "room-policies.yaml")]
    result = CliRunner().invoke(cli, [*args, "-o", str(out), "--animate", "--no-plots", "-q"])
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in out.iterdir()) == [
        "run.gif",
        "run.mp4",
        "summary.json",
        "trajectory.csv",
    ]
    gif = Image.open(out / "run.gif")
    w, h = gif.size
    # The fake ffmpeg kept the raw frames it was fed: every frame, RGB, the GIF's size.
    assert (out / "run.mp4").stat().st_size == gif.n_frames * w * h * 3


@pytest.mark.slow
def test_a_failing_animation_leaves_no_partial_output(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, make_room
) -> None:
    def broken(sim):
        raise MemoryError("no room for the frames")

    monkeypatch.setattr(animation, "animate_run", broken)
    make_room(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "summary.json").write_text("previous run\n")
    args = ["simulate", str(tmp_path / "room.yaml"), str(tmp_path / "room-policies.yaml")]
    result = CliRunner().invoke(cli, [*args, "-o", str(out), "--animate", "-q"])
    assert result.exit_code == 1
    assert result.stderr == (
        "error: unexpected MemoryError: no room for the frames (run with -vv for details)\n"
    )
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert (out / "summary.json").read_text() == "previous run\n"
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


@pytest.mark.slow
def test_the_animation_has_a_key_of_what_it_draws(pushed_run) -> None:
    """The GIF said nothing of what its colours and markers mean."""
    scene = animation._Scene(pushed_run)
    (key,) = scene.figure.legends
    labels = [t.get_text() for t in key.get_texts()]
    for entry in ("robot", "lean", "trail", "active policy", "planned", "push", "start", "goal"):
        assert any(entry in label for label in labels), (entry, labels)
    box, frame = key.get_window_extent(), scene.ax.get_window_extent()
    assert box.x0 >= frame.x1  # beside the map, hiding none of it
    width, height = scene.figure.canvas.get_width_height()
    assert width % 2 == 0 and height % 2 == 0  # a video's frame


@pytest.mark.slow
def test_the_goal_stays_visible_under_the_robot_at_the_end(pushed_run) -> None:
    """At the end the robot stands on the goal: the goal's star is drawn above its disc."""
    sim = pushed_run
    assert sim.outcome is Outcome.REACHED
    scene = animation._Scene(sim)
    timing = frame_timing(float(sim.execution.end_time[0]))
    *_, last = scene.frames(timing)
    x, y = scene.ax.transData.transform(sim.scenario.map.goal_position)
    height = last.shape[0]
    pixel = last[round(height - y), round(x)] / 255

    assert np.allclose(pixel, to_rgb(animation.COLORS["goal"]), atol=0.06), pixel
    disc = scene.disc.get_facecolor()[:3]
    assert not np.allclose(disc, to_rgb(animation.COLORS["goal"]), atol=0.1)  # told apart

"""An animation of a simulated run, seen from above (``ballbotnav simulate --animate``).

The map and the planned domains are drawn once, with a key beside the map; each frame then
draws over them the active policy's domain (highlighted), the ball's trail, the robot's disc
with an arrow for its lean, the moving obstacles where they are, the pushes while they act
and the goal (above the robot that reaches it), with the time, the active policy and the
playback speed in the title. The run is played faster than real time
so that the animation lasts at most :data:`MAX_SECONDS`. Frames become a GIF (Pillow, which
matplotlib installs), and also an MP4 when ``ffmpeg`` is on the PATH; both byte-identical for
identical runs.
"""

from __future__ import annotations

import io
import math
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ballbotnav.viz.canvas import COLORS, literal, new_axes, place_labels
from ballbotnav.viz.map_layers import draw_footprints, draw_map, map_view, markers
from ballbotnav.viz.signals import run_signals

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes

    from ballbotnav.execution.simulation import Simulation

__all__ = ["FPS", "MAX_SECONDS", "Timing", "animate_run", "frame_timing"]

FPS = 10
"""Frames per second of playback."""
MAX_SECONDS = 18.0
"""Longest playback [s]: the run is sped up to fit."""
_SIDE = 6.0
"""Inches along the map's longer side."""
_DPI = 90
_PUSH_SHOWN = 1.0
"""A push stays drawn at least this long [s of simulated time], to be seen at speed."""
_LEAN_ARROW = 3.0
"""The lean arrow is this many robot radii long at the lean limit."""
_KEY_WIDTH = 2.3
"""Inches beside the map for the key."""


@dataclass(frozen=True)
class Timing:
    """Playback of a run: ``speed`` times real time, a frame every ``step`` simulated seconds."""

    speed: int
    times: np.ndarray

    @property
    def step(self) -> float:
        return self.speed / FPS

    @property
    def playback(self) -> float:
        """Length of the animation [s]."""
        return len(self.times) / FPS


def frame_timing(duration: float) -> Timing:
    """Frame times of a run lasting ``duration`` [s]: real time when that fits in
    :data:`MAX_SECONDS`, else the smallest whole speed-up that does; the last frame shows
    the end of the run."""
    speed = max(1, math.ceil(duration / MAX_SECONDS))
    step = speed / FPS
    times = np.arange(0.0, duration, step)
    # The last frame is the end itself (replacing a frame within half a step of it).
    if len(times) > 1 and duration - times[-1] < step / 2:
        times = times[:-1]
    return Timing(speed, np.append(times, duration))


class _Scene:
    """The figure of the animation: the static background and the artists each frame moves."""

    def __init__(self, sim: Simulation) -> None:
        from matplotlib.lines import Line2D
        from matplotlib.patches import Circle, FancyArrowPatch, Polygon

        self.sim = sim
        world = sim.plan.map
        view = map_view(world)
        ax: Axes = new_axes(None, _figsize(view))
        self.ax, self.figure = ax, ax.figure
        self.figure.set_dpi(_DPI)
        # Moving obstacles faint where they start, as a reference.
        labels = draw_map(ax, world, view=view)
        ex = sim.execution
        self.ids = list(ex.sequence)
        planned = list(dict.fromkeys([*sim.plan.path, *ex.executed[0]]))
        draw_footprints(
            ax,
            [sim.plan.domain(pid) for pid in planned],
            color=COLORS["domain"],
            inner_alpha=0.08,
            outer_style="-",
            linewidth=0.4,
        )
        radius = sim.plan.robot_radius
        self.active_outer = Polygon([[0, 0]], closed=True, fill=False, animated=True, zorder=6)
        self.active_outer.set(edgecolor=COLORS["path"], linewidth=1.5)
        self.active_inner = Polygon([[0, 0]], closed=True, animated=True, zorder=6)
        self.active_inner.set(facecolor=COLORS["path"], alpha=0.3, edgecolor="none")
        self.trail = Line2D([], [], color=COLORS["path"], linewidth=1.8, animated=True, zorder=8)
        self.disc = Circle((0, 0), radius, animated=True, zorder=9)
        self.disc.set(facecolor=COLORS["robot"], edgecolor="black", alpha=0.8)
        # The goal once more, above the robot: at the end the robot stands on it.
        (self.goal,) = ax.plot(
            *world.goal_position, "*", color=COLORS["goal"], markersize=15,
            markeredgecolor="black", animated=True, zorder=12,
        )  # fmt: skip
        self.lean = FancyArrowPatch((0, 0), (0, 0), arrowstyle="-|>", mutation_scale=10)
        self.lean.set(color="black", linewidth=1.5, animated=True, zorder=10)
        self.moving = [
            Polygon([[0, 0]], closed=True, animated=True, zorder=7) for _ in world.moving_obstacles
        ]
        for patch in self.moving:
            patch.set(facecolor=COLORS["moving"], edgecolor="black", alpha=0.9)
        self.pushes = [
            FancyArrowPatch((0, 0), (0, 0), arrowstyle="-|>", mutation_scale=14, animated=True)
            for _ in sim.pushes
        ]
        for arrow in self.pushes:
            arrow.set(color=COLORS["removed"], linewidth=2.5, zorder=11)
        for artist in [self.active_outer, self.active_inner, self.trail, self.disc, *self.moving]:
            ax.add_artist(artist)
        for artist in [self.lean, *self.pushes]:
            ax.add_patch(artist)
        self.title = ax.set_title(" ", fontsize=10, animated=True)
        self._key(ax, bool(sim.pushes))
        place_labels(ax, labels, avoid=markers(world))
        self.figure.canvas.draw()
        self.background = self.figure.canvas.copy_from_bbox(self.figure.bbox)
        self.outlines = {
            pid: [
                np.asarray(sim.plan.domain(pid).footprint(outer=outer).exterior.coords)
                for outer in (False, True)
            ]
            for pid in dict.fromkeys(self.ids)
        }

    def _key(self, ax: Axes, pushed: bool) -> None:
        """The key beside the map: what the colours and markers of the frames mean."""
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch

        handles, labels = ax.get_legend_handles_labels()  # start, goal, moving at t = 0
        limit = math.degrees(self.sim.robot.lean_limit)
        lean = f"lean ({_LEAN_ARROW:g} radii at the {limit:g}° limit)"
        entries = [
            (Line2D([], [], marker="o", linestyle="", markersize=9, color=COLORS["robot"],
                    markeredgecolor="black"), "robot"),
            (Line2D([], [], marker=">", color="black", linewidth=1.5), lean),
            (Line2D([], [], color=COLORS["path"], linewidth=1.8), "trail"),
            (Patch(facecolor=COLORS["path"], alpha=0.45, edgecolor=COLORS["path"]),
             "active policy: D filled, D' outlined"),
            (Patch(facecolor=COLORS["domain"], alpha=0.2, edgecolor=COLORS["domain"]),
             "planned domains"),
        ]  # fmt: skip
        if self.moving:
            entries.append((Patch(facecolor=COLORS["moving"], edgecolor="black"), "moving, now"))
        if pushed:
            entries.append((Line2D([], [], color=COLORS["removed"], linewidth=2.5), "push"))
        self.figure.legend(
            [*(h for h, _ in entries), *handles],
            [*(label for _, label in entries), *labels],
            loc="outside right upper",
            fontsize=7,
            numpoints=1,
            framealpha=0.9,
        )

    def frames(self, timing: Timing) -> Iterator[np.ndarray]:
        """Each frame as an RGB array, in order."""
        sig = run_signals(self.sim)
        xy, phi, policy = sig["ext"][:, :2], sig["phi"], sig["policy"]
        dt = self.sim.robot.control_dt
        canvas = self.figure.canvas
        for t in timing.times:
            k = min(round(t / dt), len(xy) - 1)
            self._place(t, k, xy, phi, policy[k], timing.speed)
            canvas.restore_region(self.background)
            for artist in self._animated():
                self.figure.draw_artist(artist)
            canvas.blit(self.figure.bbox)
            yield np.asarray(canvas.buffer_rgba())[:, :, :3].copy()

    def _animated(self) -> list[Artist]:
        return [
            self.active_inner,
            self.active_outer,
            *self.moving,
            self.trail,
            self.disc,
            self.lean,
            *self.pushes,
            self.goal,
            self.title,
        ]

    def _place(
        self, t: float, k: int, xy: np.ndarray, phi: np.ndarray, active: int, speed: int
    ) -> None:
        """Move the artists to the state of step ``k`` (time ``t``)."""
        sim = self.sim
        pid = self.ids[active] if active >= 0 else None
        outlines = self.outlines.get(pid, [None, None])
        for patch, outline in zip((self.active_inner, self.active_outer), outlines, strict=True):
            patch.set_visible(outline is not None)
            if outline is not None:
                patch.set_xy(outline)
        self.trail.set_data(xy[: k + 1, 0], xy[: k + 1, 1])
        centre = xy[k]
        self.disc.center = tuple(centre)
        lean = phi[k] / sim.robot.lean_limit * _LEAN_ARROW * sim.plan.robot_radius
        self.lean.set_positions(tuple(centre), tuple(centre + lean))
        for patch, obstacle in zip(self.moving, sim.plan.map.moving_obstacles, strict=True):
            patch.set_xy(np.asarray(obstacle.shape_at(t).exterior.coords))
        for arrow, push in zip(self.pushes, sim.pushes, strict=True):
            shown = push.t <= t <= push.t + max(push.duration, _PUSH_SHOWN, 2 * speed / FPS)
            arrow.set_visible(shown)
            if shown:
                arrow.set_positions(
                    tuple(centre - 0.02 * np.array([push.fx, push.fy])), tuple(centre)
                )
        what = f"policy {pid}" if pid is not None else "station keeping"
        self.title.set_text(
            literal(f"{sim.plan.map.name}: t = {t:5.1f} s, {what}  (played {speed}x real time)")
        )


def _figsize(bounds: tuple[float, float, float, float]) -> tuple[float, float]:
    """The animation's size in inches: the map's aspect and the key beside it, pixel sizes
    even (for video)."""
    xmin, ymin, xmax, ymax = bounds
    scale = _SIDE / max(xmax - xmin, ymax - ymin)
    width = (xmax - xmin) * scale + 0.9 + _KEY_WIDTH
    height = (ymax - ymin) * scale + 0.8
    return (2 * round(width * _DPI / 2) / _DPI, 2 * round(height * _DPI / 2) / _DPI)


def _gif(frames: list[np.ndarray]) -> bytes:
    """The frames as a looping GIF on one shared palette (no flicker, no dithering noise),
    made from a few frames and a swatch of the figures' colours, so that a colour seen in
    few frames (a push) keeps its own."""
    from matplotlib.colors import to_rgb
    from PIL import Image

    width = frames[0].shape[1]
    swatch = np.array([to_rgb(c) for c in COLORS.values()]) * 255
    strip = np.repeat(np.repeat(swatch[None], 8, axis=0), -(-width // len(swatch)), axis=1)
    sample = [frames[k] for k in np.linspace(0, len(frames) - 1, 5).astype(int)]
    mosaic = np.concatenate([*sample, strip[:, :width].astype(np.uint8)])
    palette = Image.fromarray(mosaic).quantize(colors=128, method=Image.Quantize.MEDIANCUT)
    indexed = [
        Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames
    ]
    buffer = io.BytesIO()
    indexed[0].save(
        buffer,
        format="GIF",
        save_all=True,
        append_images=indexed[1:],
        duration=round(1000 / FPS),
        loop=0,
    )
    return buffer.getvalue()


def _mp4(frames: list[np.ndarray], ffmpeg: str) -> bytes:
    """The frames as an H.264 MP4, made by ``ffmpeg`` (bit-exact flags: reproducible)."""
    height, width = frames[0].shape[:2]
    with tempfile.TemporaryDirectory() as folder:
        target = Path(folder) / "run.mp4"
        command = [ffmpeg, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24"]
        command += ["-s", f"{width}x{height}", "-r", str(FPS), "-i", "-"]
        command += ["-c:v", "libx264", "-pix_fmt", "yuv420p", "-threads", "1"]
        command += ["-fflags", "+bitexact", "-flags:v", "+bitexact", str(target)]
        subprocess.run(command, input=b"".join(f.tobytes() for f in frames), check=True)
        return target.read_bytes()


def animate_run(sim: Simulation) -> dict[str, bytes]:
    """The animation of a simulated run: ``{"run.gif": ...}``, plus ``"run.mp4"`` when
    ``ffmpeg`` is on the PATH.

    Raises
    ------
    ValueError
        When the run has no execution (no plan) to animate.
    """
    if sim.execution is None:
        raise ValueError("a run without an execution has nothing to animate")
    timing = frame_timing(float(sim.execution.end_time[0]))
    arrays = list(_Scene(sim).frames(timing))
    outputs = {"run.gif": _gif(arrays)}
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is not None:
        outputs["run.mp4"] = _mp4(arrays, ffmpeg)
    return outputs

"""The 3-D frame of a video (:mod:`baselines.video`): drones, slots, the deck's pose, the sea and the wind.

The camera follows the deck: every frame's axes are the same box placed at the deck's origin
(:func:`scene_limits` sizes it once per episode, so that it holds every drone and the whole deck
at every frame). The deck is its tilted rectangle (its four corners placed from the pose with
:func:`~swarm_env.physics.deck.deck_points`), over the water at the scenario's water level; each
drone is a dot coloured by its status with its last second of flight as a trail, each slot a
cross on the deck, and the mean air velocity an arrow from the box's upper corner. Heights are
stretched (the box is drawn at most about three times wider than tall) so that the descent and
the heave stay visible over a 100 m deck.

:class:`EpisodeFrames`, what the frames show, is defined here, beside what draws it;
:mod:`baselines.video` records it (and re-exports it), so this module imports nothing of the video's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm_env.physics.deck import deck_points
from swarm_env.rl.render import deck_corners
from swarm_env.swarm.scenario import ScenarioConfig

__all__ = ["EpisodeFrames", "SceneLimits", "SceneRenderer", "scene_limits"]

#: Colours of the drones by status: flying, landed, failed.
STATUS_COLOURS = ("tab:blue", "tab:green", "tab:red")
_DECK, _EDGE, _WATER, _SLOT, _WIND = "0.72", "0.35", "#b9d7ea", "0.3", "tab:purple"
_MARGIN_M = 5.0
_TRAIL_S = 1.0
#: The wind speed drawn as an arrow a fifth of the box's width long, m/s.
_WIND_REFERENCE_MPS = 10.0


@dataclass(frozen=True)
class EpisodeFrames:
    """What the frames of one episode's video show; F frames, N drones.

    Attributes:
        scenario: the scenario.
        label: what the video's title calls the run (policy and scenario).
        seed: the episode's seed.
        fps: frames per second of the video.
        speed: simulated seconds per second of video (1: real time).
        time: (F,) simulated time of each frame, s.
        positions: (F, N, 3) drone positions, world axes, m.
        status: (F, N) drone status (0 flying, 1 landed, 2 failed).
        deck: (F, 16) deck pose (``DECK_POSE_NAMES``).
        slots: (N, 2) landing slots in deck coordinates, m.
        wind: (F, 3) mean air velocity over the drones, world axes, m/s; ``None`` without wind.
    """

    scenario: ScenarioConfig
    label: str
    seed: int
    fps: float
    speed: float
    time: np.ndarray
    positions: np.ndarray
    status: np.ndarray
    deck: np.ndarray
    slots: np.ndarray
    wind: np.ndarray | None

    @property
    def n_frames(self) -> int:
        """Number of frames, F."""
        return int(self.time.shape[0])


@dataclass(frozen=True)
class SceneLimits:
    """The camera's box: x and y relative to the deck's origin, z absolute; m."""

    x: tuple[float, float]
    y: tuple[float, float]
    z: tuple[float, float]


def scene_limits(frames: EpisodeFrames) -> SceneLimits:
    """A box about the deck's origin that holds the deck and every drone at every frame."""
    origin = frames.deck[:, None, :2]
    corners = deck_corners(frames.deck, frames.scenario.deck.extent)  # (F, 4, 3)
    finite = np.where(np.isfinite(frames.positions), frames.positions, np.nan)
    rel = np.concatenate([finite[..., :2] - origin, corners[..., :2] - origin], axis=1).reshape(-1, 2)
    lo, hi = np.nanmin(rel, axis=0) - _MARGIN_M, np.nanmax(rel, axis=0) + _MARGIN_M
    water = float(frames.scenario.water_level)
    z_lo = min(water, float(np.nanmin(corners[..., 2]))) - 0.5
    z_hi = max(float(np.nanmax(finite[..., 2])) if np.isfinite(finite[..., 2]).any() else 0.0, water + 2.0) + 1.0
    return SceneLimits((float(lo[0]), float(hi[0])), (float(lo[1]), float(hi[1])), (z_lo, z_hi))


class SceneRenderer:
    """Draws the 3-D frames of an episode off-screen (Agg), reusing one figure and its artists.

    Args:
        scenario: the scenario (the deck rectangle, the water level, the drones' names).
        size: figure size (width, height), inches.
        dpi: dots per inch (the frame is ``size * dpi`` pixels).
    """

    def __init__(self, scenario: ScenarioConfig, *, size: tuple[float, float] = (8.0, 6.0), dpi: int = 80) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

        self.fig = Figure(figsize=size, dpi=dpi)
        FigureCanvasAgg(self.fig)
        ax: Any = self.fig.add_axes((-0.08, -0.12, 1.16, 1.16), projection="3d")
        self.ax = ax
        ax.view_init(elev=24.0, azim=-62.0)
        ax.computed_zorder = False  # the sea, then the deck, then what is on and above it
        self.extent = scenario.deck.extent
        # the sea's level, not the deck's: with a ship the deck stands ``ship.deck_height_m`` above it
        self.water_level = float(scenario.water_level)
        n = scenario.formation.n_drones
        self.names = ["L"] + [f"f{i}" for i in range(1, n)]
        self.water = Poly3DCollection([np.zeros((4, 3))], facecolor=_WATER, edgecolor="none", zorder=0)
        self.deck = Poly3DCollection([np.zeros((4, 3))], facecolor=_DECK, edgecolor=_EDGE, linewidth=1.2, zorder=1)
        ax.add_collection3d(self.water, autolim=False)
        ax.add_collection3d(self.deck, autolim=False)
        self.trails = Line3DCollection([], linewidths=0.8, alpha=0.6, zorder=3)
        ax.add_collection3d(self.trails, autolim=False)
        (self.slots,) = ax.plot([], [], [], "x", color=_SLOT, markersize=4, linestyle="none", zorder=2)
        self.drones = [
            ax.plot([], [], [], "o", color=c, markersize=5, linestyle="none", zorder=4)[0] for c in STATUS_COLOURS
        ]
        self.labels = [ax.text(0.0, 0.0, 0.0, name, fontsize=6, zorder=5) for name in self.names]
        self.title = self.fig.text(0.02, 0.98, "", fontsize=8, va="top")
        self.fig.text(0.02, 0.93, "blue flying, green landed, red failed; x slot", fontsize=6, va="top")
        self.wind_text = self.fig.text(0.98, 0.93, "", fontsize=7, va="top", ha="right", color=_WIND)
        self._wind_arrow: Any = None
        ax.set_xlabel("x (m)", fontsize=7, labelpad=-4)
        ax.set_ylabel("y (m)", fontsize=7, labelpad=-4)
        ax.set_zlabel("z (m)", fontsize=7, labelpad=-6)
        ax.tick_params(labelsize=6, pad=-2)

    def draw(self, frames: EpisodeFrames, k: int, limits: SceneLimits) -> np.ndarray:
        """Draw frame ``k`` of ``frames`` in the box ``limits`` and return it as uint8 (H, W, 3)."""
        ax = self.ax
        pose = frames.deck[k]
        ox, oy = float(pose[0]), float(pose[1])
        (x0, x1), (y0, y1), (z0, z1) = limits.x, limits.y, limits.z
        x0, x1, y0, y1 = x0 + ox, x1 + ox, y0 + oy, y1 + oy
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_zlim(z0, z1)
        width = max(x1 - x0, y1 - y0)
        ax.set_box_aspect((x1 - x0, y1 - y0, max(z1 - z0, width / 3.0)))
        w = self.water_level
        self.water.set_verts([np.array([[x0, y0, w], [x1, y0, w], [x1, y1, w], [x0, y1, w]])])
        self.deck.set_verts([deck_corners(pose, self.extent)])
        slots = deck_points(pose[None, :], frames.slots)
        self.slots.set_data_3d(slots[:, 0], slots[:, 1], slots[:, 2])
        pos, status = frames.positions[k], frames.status[k]
        for code, line in enumerate(self.drones):
            sel = status == code
            line.set_data_3d(pos[sel, 0], pos[sel, 1], pos[sel, 2])
        for label, p in zip(self.labels, pos, strict=True):
            label.set_position_3d((p[0], p[1], p[2] + 0.4))
        self._draw_trails(frames, k)
        self._draw_wind(frames, k, (x0, x1, y0, y1, z1))
        self.title.set_text(
            f"{frames.label}   seed {frames.seed}   t = {frames.time[k]:5.1f} s   ({frames.speed:g}x real time)"
        )
        self.fig.canvas.draw()
        rgba = np.asarray(self.fig.canvas.buffer_rgba())  # type: ignore[attr-defined]  # an Agg canvas
        return np.ascontiguousarray(rgba[..., :3], dtype=np.uint8)

    def _draw_trails(self, frames: EpisodeFrames, k: int) -> None:
        span = max(1, round(_TRAIL_S * frames.fps / frames.speed))
        path = frames.positions[max(0, k - span) : k + 1]  # (S, N, 3)
        flying = frames.status[k] == 0
        segments = [path[:, i] for i in np.flatnonzero(flying)] if path.shape[0] > 1 else []
        self.trails.set_segments(segments)
        self.trails.set_color(STATUS_COLOURS[0])

    def _draw_wind(self, frames: EpisodeFrames, k: int, box: tuple[float, float, float, float, float]) -> None:
        if self._wind_arrow is not None:
            self._wind_arrow.remove()
            self._wind_arrow = None
        if frames.wind is None:
            self.wind_text.set_text("")
            return
        x0, x1, y0, y1, z1 = box
        wind = frames.wind[k]
        scale = 0.2 * max(x1 - x0, y1 - y0) / _WIND_REFERENCE_MPS
        start = (x0 + 0.85 * (x1 - x0), y0 + 0.85 * (y1 - y0), z1)
        self._wind_arrow = self.ax.quiver(
            *start, *(wind * scale), color=_WIND, linewidth=1.5, arrow_length_ratio=0.25, zorder=6
        )
        self.wind_text.set_text(f"wind {float(np.linalg.norm(wind)):.1f} m/s")

    @staticmethod
    def swatch(width: int, rows: int = 8) -> np.ndarray:
        """An image strip (rows * colours, width, 3) of the scene's colours blended into white and
        into the water, for a GIF's palette."""
        from matplotlib.colors import to_rgb

        colours = [*STATUS_COLOURS, _DECK, _EDGE, _WATER, _SLOT, _WIND, "k"]
        shades = np.linspace(0.0, 1.0, width)[None, :, None]
        strips = []
        for c in colours:
            rgb = np.array(to_rgb(c))[None, None, :]
            for back in ((1.0, 1.0, 1.0), to_rgb(_WATER)):
                strips.append(np.repeat(shades * rgb + (1 - shades) * np.array(back), rows // 2, axis=0))
        return (np.concatenate(strips) * 255).round().astype(np.uint8)

    def close(self) -> None:
        """Release the figure's artists."""
        self.fig.clear()

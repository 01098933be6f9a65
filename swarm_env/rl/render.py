"""Matplotlib rendering of one world: a top view and a side view of the swarm over the deck.

The deck is drawn from its pose (:data:`~swarm_env.physics.deck.DECK_POSE_NAMES`): its four
corners are placed with :func:`~swarm_env.physics.deck.deck_points`, so the top view shows the
rectangle turned by the deck's heading and the side view (world x against z) shows its profile,
heaving, pitched and rolled, over the water line at the sea's level
(:attr:`~swarm_env.swarm.scenario.ScenarioConfig.water_level`: with a ship, the flight deck
stands ``ship.deck_height_m`` above it). A wind arrow (the mean air velocity's horizontal part) is drawn in
the top view when a wind is given.
"""

from __future__ import annotations

import numpy as np

from swarm_env.physics.deck import deck_points
from swarm_env.swarm.scenario import ScenarioConfig

__all__ = ["SwarmRenderer", "deck_corners"]

_COLOURS = {0: "tab:blue", 1: "tab:green", 2: "tab:red"}
#: The wind speed drawn as an arrow a tenth of the top view's width long, m/s.
_WIND_REFERENCE_MPS = 10.0
_MARGIN_M = 10.0


def deck_corners(deck: np.ndarray, extent: tuple[float, float, float, float]) -> np.ndarray:
    """World positions of the deck rectangle's corners, in order around it.

    Args:
        deck: (..., 16) deck poses (``DECK_POSE_NAMES``).
        extent: ``(x_min, x_max, y_min, y_max)`` of the rectangle in deck coordinates, m.

    Returns:
        (..., 4, 3) corners (x_min, y_min), (x_max, y_min), (x_max, y_max), (x_min, y_max), m.
    """
    x0, x1, y0, y1 = extent
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)
    pose = np.asarray(deck, dtype=np.float64)
    return deck_points(pose[..., None, :], corners)


class SwarmRenderer:
    """Draws frames of one world; headless (Agg) unless ``human``.

    Args:
        scenario: the scenario (for the deck rectangle and the water level).
        human: open an interactive window instead of drawing off-screen.
        size: figure size (width, height), inches (80 dots per inch off-screen).
    """

    def __init__(
        self, scenario: ScenarioConfig, *, human: bool = False, size: tuple[float, float] = (8.0, 5.0)
    ) -> None:
        import matplotlib

        if not human:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self._plt = plt
        self.human = human
        if human:
            plt.ion()
            self.fig = plt.figure(figsize=size)
        else:
            self.fig = Figure(figsize=size, dpi=80)
            FigureCanvasAgg(self.fig)
        self.top, self.side = self.fig.subplots(2, 1, height_ratios=(2, 1))
        self.extent = scenario.deck.extent
        # the sea's level, not the deck's: with a ship the deck stands ``ship.deck_height_m`` above it
        self.water_level = float(scenario.water_level)
        self.labels = ["L"] + [f"f{i}" for i in range(1, scenario.formation.n_drones)]

    def draw(
        self,
        state: np.ndarray,
        status: np.ndarray,
        deck: np.ndarray,
        slots: np.ndarray,
        time: float,
        *,
        wind: np.ndarray | None = None,
    ) -> np.ndarray:
        """Draw one frame and return it as uint8 (H, W, 3).

        Args:
            state: (n_drones, 12) drone states.
            status: (n_drones,) status codes.
            deck: (16,) deck pose.
            slots: (n_drones, 2) slots in deck coordinates, m.
            time: s.
            wind: (3,) air velocity to show as an arrow, world axes, m/s; ``None`` draws none.
        """
        pose = np.asarray(deck, dtype=np.float64)
        corners = deck_corners(pose, self.extent)  # (4, 3)
        slot_xyz = deck_points(pose[None, :], np.asarray(slots, dtype=np.float64))
        pos = state[:, 9:12]
        colours = [_COLOURS.get(int(s), "k") for s in status]
        top, side = self.top, self.side
        top.clear()
        side.clear()
        xlim, ylim = self._top_limits(corners)
        top.add_patch(self._plt.Polygon(corners[:, :2], closed=True, color="0.85"))
        top.scatter(slot_xyz[:, 0], slot_xyz[:, 1], marker="x", c="0.4", s=20)
        top.scatter(pos[:, 0], pos[:, 1], c=colours, s=25)
        for lab, p in zip(self.labels, pos, strict=False):
            top.annotate(lab, (p[0], p[1]), fontsize=7, xytext=(2, 2), textcoords="offset points")
        top.set_xlim(*xlim)
        top.set_ylim(*ylim)
        top.set_aspect("equal")
        top.set_title(f"t = {time:5.2f} s   (blue flying, green landed, red failed)", fontsize=9)
        top.set_ylabel("y (m)")
        if wind is not None:
            self._wind_arrow(np.asarray(wind, dtype=np.float64))
        # the side view: the deck's profile (heave, pitch, and roll seen edge-on) over the water line
        side.axhline(self.water_level, color="tab:cyan", lw=0.8, alpha=0.7)
        side.add_patch(self._plt.Polygon(corners[:, [0, 2]], closed=True, facecolor="0.6", edgecolor="0.3", lw=1.5))
        side.scatter(pos[:, 0], pos[:, 2], c=colours, s=20)
        side.set_xlim(*xlim)
        side.set_ylim(min(-2.0, self.water_level - 1.0, float(corners[:, 2].min()) - 1.0), 12)
        side.set_xlabel("x (m)")
        side.set_ylabel("z (m)")
        self.fig.canvas.draw()
        if self.human:
            self._plt.pause(0.001)
        rgba = np.asarray(self.fig.canvas.buffer_rgba())  # type: ignore[attr-defined]  # an Agg canvas
        return np.ascontiguousarray(rgba[..., :3], dtype=np.uint8)

    def _top_limits(self, corners: np.ndarray) -> tuple[tuple[float, float], tuple[float, float]]:
        """Top-view limits around the deck at its heading, widened to fill the axes at equal scale."""
        lo, hi = corners[:, :2].min(axis=0) - _MARGIN_M, corners[:, :2].max(axis=0) + _MARGIN_M
        box = self.top.get_position()
        width, height = self.fig.get_size_inches()
        ratio = (box.width * width) / (box.height * height)  # the axes' width over height
        span = hi - lo
        if span[0] < span[1] * ratio:
            span[0] = span[1] * ratio
        else:
            span[1] = span[0] / ratio
        mid = 0.5 * (lo + hi)
        return (float(mid[0] - span[0] / 2), float(mid[0] + span[0] / 2)), (
            float(mid[1] - span[1] / 2),
            float(mid[1] + span[1] / 2),
        )

    def _wind_arrow(self, wind: np.ndarray) -> None:
        """The horizontal wind as an arrow in the top view's upper left corner (10 m/s: a tenth of the
        view's width), and its speed."""
        top = self.top
        (x0, x1), (y0, y1) = top.get_xlim(), top.get_ylim()
        start = np.array([x0 + 0.1 * (x1 - x0), y1 - 0.25 * (y1 - y0)])
        tip = start + wind[:2] * (0.1 * (x1 - x0) / _WIND_REFERENCE_MPS)
        top.annotate(
            "", xy=(tip[0], tip[1]), xytext=(start[0], start[1]),
            arrowprops={"arrowstyle": "-|>", "color": "tab:purple", "lw": 1.5, "shrinkA": 0, "shrinkB": 0},
        )  # fmt: skip
        speed = float(np.linalg.norm(wind))
        top.text(0.02, 0.96, f"wind {speed:.1f} m/s", transform=top.transAxes, fontsize=7, color="tab:purple", va="top")

    def close(self) -> None:
        """Release the figure."""
        if self.human:
            self._plt.close(self.fig)

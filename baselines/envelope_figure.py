"""The operating envelope as a polar chart, as SHOL charts are drawn (:mod:`swarm_env.physics.envelope`).

Azimuth around (where the relative wind comes from, clockwise from the bow at the top), the mean
relative wind speed radially, each cell coloured GO / HOLD / NO_FLY.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import cast

import numpy as np

from baselines.plotting import DPI, new_figure, save_figure_atomic
from swarm_env.physics.envelope import VERDICT_LABELS, Envelope

__all__ = ["VERDICT_COLOURS", "envelope_figure"]

#: GO, HOLD, NO_FLY: green, amber, red.
VERDICT_COLOURS = ("#2ca02c", "#ffbf00", "#d62728")


def _edges(centres: np.ndarray, low: float | None = None) -> np.ndarray:
    """Cell edges around sorted ``centres`` (midpoints; the ends half a step out, clipped at ``low``)."""
    c = np.asarray(centres, dtype=np.float64)
    if c.size == 1:
        step = 1.0
        edges = np.array([c[0] - step / 2, c[0] + step / 2])
    else:
        mid = 0.5 * (c[1:] + c[:-1])
        edges = np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])
    return edges if low is None else np.maximum(edges, low)


def envelope_figure(envelope: Envelope, path: str | os.PathLike[str]) -> Path:
    """Draw ``envelope`` as a polar chart and save it atomically to ``path`` (its suffix picks the format).

    Returns:
        The path written.
    """
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch
    from matplotlib.projections.polar import PolarAxes

    fig = new_figure(6.4, 6.4)
    ax = cast(PolarAxes, fig.add_subplot(projection="polar"))
    ax.set_theta_zero_location("N")  # the bow at the top
    ax.set_theta_direction(-1)  # clockwise: starboard to the right
    order = np.argsort(envelope.azimuths_deg)
    azimuths = envelope.azimuths_deg[order]
    # close the circle: the last cell reaches the first one's lower edge
    theta = np.radians(_edges(azimuths))
    if azimuths.size > 1 and np.isclose(theta[-1] - theta[0], 2 * np.pi, atol=1e-9):
        theta[-1] = theta[0] + 2 * np.pi
    radius = _edges(envelope.speeds_mps, low=0.0)
    cmap = ListedColormap(list(VERDICT_COLOURS))
    norm = BoundaryNorm([-0.5, 0.5, 1.5, 2.5], cmap.N)
    ax.pcolormesh(theta, radius, envelope.verdict[:, order], cmap=cmap, norm=norm, shading="flat")
    ax.set_rlim(0.0, float(radius[-1]))
    ax.set_xticks(np.radians(np.arange(0, 360, 30)))
    ax.set_xticklabels(["bow", "30", "60", "stbd 90", "120", "150", "stern", "210", "240", "port 270", "300", "330"])
    ax.set_rlabel_position(112.5)
    ax.grid(True, color="k", alpha=0.25)
    c = envelope.criteria
    go, fly = envelope.go_limit_mps, envelope.fly_limit_mps

    def span(a: np.ndarray) -> str:
        a = a[~np.isnan(a)]
        if a.size == 0:
            return "none"
        return f"{a.min():g}" if a.min() == a.max() else f"{a.min():g}-{a.max():g}"

    ax.set_title(
        f"{envelope.airframe}: operating envelope (mean relative wind, m/s)\n"
        f"GO to {span(go)} m/s, flyable to {span(fly)} m/s; tilt at mean + {c.gust_factor:g} sigma "
        f"<= {c.landing_tilt_limit_deg:g} deg, thrust <= {1 - c.thrust_margin:g} of full",
        fontsize=9,
    )
    labels = {"go": "GO (may land)", "hold": "HOLD (hold, do not land)", "no_fly": "NO FLY (beyond the airframe)"}
    handles = [Patch(color=VERDICT_COLOURS[i], label=labels[name]) for i, name in enumerate(VERDICT_LABELS)]
    fig.legend(handles=handles, loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    return save_figure_atomic(fig, path, dpi=DPI)

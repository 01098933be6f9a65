"""Heat maps of a robustness map, one figure per metric, drawn from ``robustness.json``'s content.

Each figure (:data:`FIGURES`) is a grid of panels, a row per policy and a column per turbulence
level; each panel is a heat map of the metric over sea state (rows, calm at the top) and ship
speed (columns), every cell annotated with its value. The colour scale is shared by all panels
of a figure: rates on [0, 1] (red low, green high), the landing error on [0, max] and the
impact energy on a logarithmic scale when its values span more than two decades (green low,
red high). A cell where no drone landed has no mean: grey, marked "-". On the safe-touchdown
figure a cell where a policy is less safe than the better LQR-I law is outlined in blue. With a
sensing axis, a panel column is one turbulence level and one sensing preset.

With the recovery procedure on, two more figures (:data:`RECOVERY_FIGURES`): losses per 1000
recoveries (green low, red high, on [0, max]) and the share of episodes recovering every drone within
the budget; they are drawn when the cells carry those figures.

Built on :class:`matplotlib.figure.Figure` with the Agg canvas (:mod:`baselines.plotting`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import PercentFormatter

from baselines.plotting import DPI, new_figure, save_figure_atomic

__all__ = ["FIGURES", "FIGURE_FILES", "RECOVERY_FIGURES", "heatmap_figure", "save_robustness_figures"]

#: (file, cell key, colour-bar label, lower is better) per figure.
FIGURES: tuple[tuple[str, str, str, bool], ...] = (
    ("robustness_safe.png", "safe_touchdown_rate", "safe touchdown rate [%]", False),
    ("robustness_on_slot.png", "on_slot_rate", "on-slot rate [%]", False),
    ("robustness_error.png", "landing_error_m", "mean landing error [m]", True),
    ("robustness_energy.png", "impact_energy_j", "mean impact energy [J]", True),
)
#: The recovery procedure's figures (same fields), drawn when the cells have them.
RECOVERY_FIGURES: tuple[tuple[str, str, str, bool], ...] = (
    ("robustness_losses.png", "recovery_losses_per_1000", "losses / 1000 recoveries", True),
    ("robustness_recovered.png", "recovery_all_recovered_share", "all recovered in budget [%]", False),
)
FIGURE_FILES = tuple(f[0] for f in FIGURES)
_RATES = ("safe_touchdown_rate", "on_slot_rate", "recovery_all_recovered_share")


def _label(key: str, value: float) -> str:
    if not np.isfinite(value):
        return "-"
    if key in _RATES:
        return f"{100 * value:.1f}".removesuffix(".0")
    if key == "recovery_losses_per_1000":
        return f"{value:.0f}" if value >= 10 else f"{value:.1f}"
    return f"{value:.2f}" if key == "landing_error_m" else f"{value:.2g}"


def _norm(key: str, values: np.ndarray) -> Normalize:
    if key in _RATES:
        return Normalize(0.0, 1.0)
    finite = values[np.isfinite(values)]
    top = float(finite.max()) if finite.size else 1.0
    positive = finite[finite > 0]
    if key == "impact_energy_j" and positive.size and top / float(positive.min()) > 100.0:
        return LogNorm(float(positive.min()), top)
    return Normalize(0.0, top if top > 0 else 1.0)


def heatmap_figure(data: dict[str, Any], key: str, label: str, lower_is_better: bool) -> Figure:
    """The heat maps of one cell metric ``key`` for every policy of ``data`` (``robustness.json``'s content)."""
    s = data["settings"]
    seas, speeds = s["sea_states"], s["speeds_mps"]
    # a panel column per turbulence level (and sensing preset, when the map has that axis)
    turbs = [(t, m) for t in s["turbulence"] for m in s.get("sensing", [None])]
    policies = [p["policy"] for p in data["policies"]]
    grid = np.full((len(policies), len(turbs), len(seas), len(speeds)), np.nan)
    names: dict[tuple[int, int, int], str] = {}
    for p in data["policies"]:
        for row in p["cells"]:
            at = (turbs.index((row["turbulence"], row.get("sensing"))), seas.index(row["sea_state"]),
                  speeds.index(row["speed_mps"]))  # fmt: skip
            names[at] = row["cell"]
    for i, p in enumerate(data["policies"]):
        for row in p["cells"]:
            value = row.get(key)
            at = (turbs.index((row["turbulence"], row.get("sensing"))), seas.index(row["sea_state"]),
                  speeds.index(row["speed_mps"]))  # fmt: skip
            grid[(i, *at)] = np.nan if value is None else value
    below = {(b["policy"], b["cell"]) for b in data.get("below_reference") or []} if key == _RATES[0] else set()
    cmap = colormaps["RdYlGn_r" if lower_is_better else "RdYlGn"].with_extremes(bad="0.8")
    norm = _norm(key, grid)
    width = max(5.5, 1.2 + len(turbs) * (0.65 * len(speeds) + 0.9))
    height = 0.9 + len(policies) * (0.45 * len(seas) + 0.9)
    fig = new_figure(width, height)
    axes = fig.subplots(len(policies), len(turbs), squeeze=False, sharex=True, sharey=True)
    images = []
    for i, policy in enumerate(policies):
        for j, (turb, sensing) in enumerate(turbs):
            ax = axes[i, j]
            values = grid[i, j]
            images.append(ax.imshow(np.ma.masked_invalid(values), cmap=cmap, norm=norm, aspect="auto"))
            for r in range(len(seas)):
                for c in range(len(speeds)):
                    value = values[r, c]
                    shade = cmap(norm(value)) if np.isfinite(value) else (0.8, 0.8, 0.8, 1.0)
                    dark = 0.299 * shade[0] + 0.587 * shade[1] + 0.114 * shade[2] < 0.5
                    ax.text(c, r, _label(key, value), ha="center", va="center", fontsize=8,
                            color="white" if dark else "black")  # fmt: skip
                    if (policy, names.get((j, r, c))) in below:
                        ax.add_patch(Rectangle((c - 0.47, r - 0.47), 0.94, 0.94, fill=False, lw=2.5, ec="#2040ff"))
            ax.set_xticks(range(len(speeds)), [f"{v:g}" for v in speeds])
            ax.set_yticks(range(len(seas)), [str(n) for n in seas])
            sensed = "" if sensing is None else f", {sensing} sensing"
            ax.set_title(f"{policy}\n{turb} turbulence{sensed}", fontsize=9)
            if i == len(policies) - 1:
                ax.set_xlabel("ship speed [m/s]")
            if j == 0:
                ax.set_ylabel("sea state")
    bar = fig.colorbar(images[0], ax=axes, label=label, shrink=0.8)
    if key in _RATES:
        bar.ax.yaxis.set_major_formatter(PercentFormatter(xmax=1.0, decimals=0, symbol=""))
    title = (
        f"{label}\n{s['episodes']} episodes per cell, seeds {s['seeds'][0]}..{s['seeds'][1]}, base {s['base_scenario']}"
    )
    if below:
        title += "\noutlined in blue: less safe than the better LQR-I law"
    fig.suptitle(title, fontsize=10)
    return fig


def save_robustness_figures(data: dict[str, Any], directory: str | Path) -> list[Path]:
    """Write the :data:`FIGURES` of ``data`` (``robustness.json``'s content) into ``directory``; their paths."""
    directory = Path(directory)
    written = []
    recovery = any("recovery_losses_per_1000" in row for p in data["policies"] for row in p["cells"])
    for name, key, label, lower in FIGURES + (RECOVERY_FIGURES if recovery else ()):
        fig = heatmap_figure(data, key, label, lower)
        written.append(save_figure_atomic(fig, directory / name, dpi=DPI))
    return written

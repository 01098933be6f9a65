"""Learning-curve figure from ``learning_curve.csv`` files written by :mod:`training.train_residual`."""

from __future__ import annotations

import csv
from collections.abc import Mapping
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from baselines.io import save_figure_atomic

__all__ = ["learning_curve_figure"]

_PANELS = (
    ("safe_touchdown_rate", "safe touchdown rate", False),
    ("landing_error_mean_m", "mean landing error (m)", True),
    ("impact_energy_mean_j", "mean impact energy (J)", True),
)


def _read(path: Path) -> dict[str, list[float]]:
    with path.open() as f:
        rows = list(csv.DictReader(f))
    cols: dict[str, list[float]] = {}
    for key in ("timesteps", "wall_time_s", *(p[0] for p in _PANELS)):
        cols[key] = [float(r[key]) if r.get(key) not in (None, "") else float("nan") for r in rows]
    return cols


def learning_curve_figure(
    runs: Mapping[str, Path], out: Path, baselines: Mapping[str, Mapping[str, float]] | None = None
) -> Path:
    """Plot held-out evaluation metrics against training timesteps, one line per run.

    Args:
        runs: label -> a ``learning_curve.csv``.
        out: the PNG to write (atomically).
        baselines: optional label -> scenario-independent reference values
            ``{"safe_touchdown_rate": x, "landing_error_mean_m": y, "impact_energy_mean_j": z}``,
            drawn as horizontal dashed lines (e.g. the LQR-I laws on the same held-out seeds).

    Returns:
        ``out``.
    """
    fig = Figure(figsize=(12, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(_PANELS))
    for label, path in runs.items():
        cols = _read(Path(path))
        for ax, (key, _, _) in zip(axes, _PANELS, strict=True):
            ax.plot([t / 1e6 for t in cols["timesteps"]], cols[key], marker="o", ms=3, label=label)
    for label, values in (baselines or {}).items():
        for ax, (key, _, _) in zip(axes, _PANELS, strict=True):
            if key in values:
                ax.axhline(float(values[key]), linestyle="--", linewidth=1.2, color="0.4")
                ax.annotate(label, (0.99, float(values[key])), xycoords=("axes fraction", "data"), ha="right",
                            va="bottom", fontsize=7, color="0.3")  # fmt: skip
    for ax, (_, title, log) in zip(axes, _PANELS, strict=True):
        ax.set_xlabel("training timesteps (millions, all drone slots)")
        ax.set_title(title, fontsize=10)
        if log:
            ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    save_figure_atomic(fig, out)
    return out


def _baseline_values(results: Path) -> dict[str, dict[str, float]]:
    """The LQR-I entries of a published ``results.json`` (or an eval's ``summary.json``), as reference lines."""
    import json

    data = json.loads(results.read_text())
    out: dict[str, dict[str, float]] = {}
    for entry in data["entries"]:
        if str(entry["policy"]).startswith("lqri-"):
            values = {"safe_touchdown_rate": entry["safe_touchdown_rate"]}
            pairs = (("landing_error_mean_m", "landing_error_m"), ("impact_energy_mean_j", "impact_energy_j"))
            for key, metric in pairs:
                if (entry.get(metric) or {}).get("mean") is not None:  # None: no drone landed
                    values[key] = entry[metric]["mean"]
            out[f"{entry['policy']} ({entry.get('scenario', data.get('scenario'))})"] = values
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m training.curves --run LABEL=DIR ... [--baselines results.json ...] --out PNG``."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m training.curves", description=__doc__)
    parser.add_argument("--run", action="append", required=True, metavar="LABEL=DIR", help="a training run directory")
    parser.add_argument("--baselines", action="append", default=[], type=Path, metavar="RESULTS_JSON")
    parser.add_argument("--out", required=True, type=Path)
    args = parser.parse_args(argv)
    runs = {}
    for item in args.run:
        label, sep, directory = item.partition("=")
        if not sep:
            parser.error(f"--run: expected LABEL=DIR, got {item!r}")
        runs[label] = Path(directory) / "learning_curve.csv"
    refs: dict[str, dict[str, float]] = {}
    for path in args.baselines:
        refs.update(_baseline_values(path))
    print(f"wrote {learning_curve_figure(runs, args.out, refs)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

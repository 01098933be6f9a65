"""``swarm-land envelope``: an airframe's operating envelope over the ship's deck (:mod:`swarm_env.physics.envelope`).

``swarm-land envelope --airframe NAME --out DIR`` writes ``envelope.json`` (the grid of GO / HOLD /
NO_FLY verdicts over mean relative wind speed x azimuth, the per-cell trim tilt and thrust, the
GO and flyable limits per azimuth, and the criteria with their sources) and ``envelope.png`` (the
polar chart), through the output transaction of :mod:`baselines.outputs` (a directory that is not
an earlier ``envelope`` run is refused unless ``--overwrite``; the files are swapped in whole).
The final descent is checked over the landing slots in the air wake of ``--scenario``'s ship.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from baselines.runs import EXIT_OK, output_dir_argument, scenario_argument
from swarm_land.vocabulary import ENVELOPE_VERDICTS, SCENARIO_PRESETS

__all__ = ["ENVELOPE_FILES", "HELP", "add_arguments", "run"]

PROG = "swarm-land envelope"
HELP = (
    f"compute an airframe's operating envelope ({' / '.join(ENVELOPE_VERDICTS)} over relative wind speed x "
    "azimuth); write envelope.json and the polar chart envelope.png"
)
#: The files a run writes.
ENVELOPE_FILES = ("envelope.json", "envelope.png")


def _bounded_float(low: float, high: float) -> Callable[[str], float]:
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number in [{low:g}, {high:g}], got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected a number in [{low:g}, {high:g}], got {text!r}")
        return value

    return parse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--airframe``, ``--out``, ``--scenario``, the grid's options and ``--overwrite``."""
    from swarm_land.cli import AIRFRAME_NAMES

    parser.add_argument(
        "--airframe", choices=AIRFRAME_NAMES, required=True, metavar="NAME",
        help=f"the airframe, one of {', '.join(AIRFRAME_NAMES)}",
    )  # fmt: skip
    parser.add_argument(
        "--out", type=output_dir_argument, required=True, metavar="DIR",
        help="output directory, created if missing",
    )  # fmt: skip
    parser.add_argument(
        "--scenario", type=scenario_argument, default="sea_state_4", metavar="NAME",
        help=f"the ship whose air wake and landing slots the descent is checked over: a preset "
        f"({', '.join(SCENARIO_PRESETS)}) or a scenario file PATH.toml (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--max-speed", type=_bounded_float(1.0, 60.0), default=35.0, metavar="V",
        help="largest mean relative wind speed of the grid, m/s (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--speed-step", type=_bounded_float(0.01, 10.0), default=0.5, metavar="V",
        help="the grid's speed step, m/s (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--azimuth-step", type=_bounded_float(0.5, 90.0), default=5.0, metavar="DEG",
        help="the grid's azimuth step, deg (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--overwrite", action="store_true",
        help="write into an --out that holds something else, after moving it aside to DIR.replaced-<date-time>",
    )  # fmt: skip


def _span(values: list[float | None]) -> str:
    known = [x for x in values if x is not None]
    if not known:
        return "none"
    lo, hi = min(known), max(known)
    return f"{lo:g} m/s" if lo == hi else f"{lo:g}-{hi:g} m/s (by azimuth)"


def run(args: argparse.Namespace) -> int:
    """Compute the envelope, write its files, print the limits; the exit status."""
    from baselines.outputs import claim_output_dir

    out: Path = args.out
    target = claim_output_dir(out, "envelope", ENVELOPE_FILES, overwrite=args.overwrite)
    import numpy as np

    from baselines.envelope_figure import envelope_figure
    from baselines.io import write_json_atomic
    from swarm_env.physics.airframe import airframe_by_name
    from swarm_env.physics.envelope import compute_envelope
    from swarm_env.swarm.scenario import make_scenario

    airframe = airframe_by_name(args.airframe)
    ship = make_scenario(args.scenario)
    speeds = np.arange(0.0, args.max_speed + 1e-9, args.speed_step)
    azimuths = np.arange(0.0, 360.0 - 1e-9, args.azimuth_step)
    envelope = compute_envelope(
        airframe, speeds_mps=speeds, azimuths_deg=azimuths, airwake=ship.airwake, pads_deck_xy=ship.formation.slots
    )
    data = envelope.to_json()
    data["scenario"] = ship.name
    data["command"] = " ".join(
        ["swarm-land envelope", "--airframe", args.airframe, "--scenario", args.scenario, "--max-speed",
         f"{args.max_speed:g}", "--speed-step", f"{args.speed_step:g}", "--azimuth-step", f"{args.azimuth_step:g}"]
    )  # fmt: skip
    print(f"{airframe.name} over {ship.name}'s deck: GO to {_span(data['go_limit_mps'])}, "
          f"flyable (HOLD) to {_span(data['fly_limit_mps'])}; beyond: NO FLY")  # fmt: skip
    with target as staging:
        written = [
            write_json_atomic(staging / "envelope.json", data),
            envelope_figure(envelope, staging / "envelope.png"),
        ]
        written = target.commit(written)
    if target.moved_to is not None:
        print(f"{PROG}: --overwrite: moved the earlier contents of {out} to {target.moved_to}", file=sys.stderr)
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK

"""``swarm-land envelope``: an airframe's operating envelope over the ship's deck (:mod:`swarm_env.physics.envelope`).

``swarm-land envelope --airframe NAME --out DIR`` writes ``envelope.json`` (the grid of GO / HOLD /
NO_FLY verdicts over mean relative wind speed x azimuth, the per-cell trim tilt and thrust, the
GO and flyable limits per azimuth, and the criteria with their sources) and ``envelope.png`` (the
polar chart), through the output transaction of :mod:`baselines.outputs` (a directory that is not
an earlier ``envelope`` run is refused unless ``--overwrite``; the files are swapped in whole).
The final descent is checked over the landing slots in the air wake of ``--scenario``'s ship.

``--classify S`` (repeatable) also classifies ``--episodes`` episodes of scenario ``S`` flown by the
airframe (seeds ``--seed`` on, :func:`swarm_env.swarm.envelope_check.classify_worlds`: what the ship
knows at reset) and reports the shares of GO / HOLD / NO_FLY, which criteria failed, and the
measured inputs' percentiles, on the console and under ``"episodes"`` in ``envelope.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from baselines.runs import (
    AIRFRAME_NAMES,
    EXIT_OK,
    bounded_float,
    bounded_int,
    output_dir_argument,
    scenario_argument,
    seed_argument,
)
from swarm_land.vocabulary import ENVELOPE_VERDICTS, SCENARIO_PRESETS

__all__ = ["ENVELOPE_FILES", "HELP", "add_arguments", "classify_episodes", "run"]

PROG = "swarm-land envelope"
HELP = (
    f"compute an airframe's operating envelope ({' / '.join(ENVELOPE_VERDICTS)} over relative wind speed x "
    "azimuth); write envelope.json and the polar chart envelope.png"
)
#: The files a run writes.
ENVELOPE_FILES = ("envelope.json", "envelope.png")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--airframe``, ``--out``, ``--scenario``, the grid's options and ``--overwrite``."""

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
        "--max-speed", type=bounded_float(1.0, 60.0), default=35.0, metavar="V",
        help="largest mean relative wind speed of the grid, m/s (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--speed-step", type=bounded_float(0.01, 10.0), default=0.5, metavar="V",
        help="the grid's speed step, m/s (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--azimuth-step", type=bounded_float(0.5, 90.0), default=5.0, metavar="DEG",
        help="the grid's azimuth step, deg (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--classify", action="append", type=scenario_argument, default=None, metavar="S",
        help="also classify episodes of scenario S flown by the airframe (repeat for several)",
    )  # fmt: skip
    parser.add_argument(
        "--episodes", type=bounded_int(1, 100_000), default=200, metavar="N",
        help="episodes per --classify scenario (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--seed", type=seed_argument, default=0, metavar="K", help="episode e has seed K + e (default: %(default)s)"
    )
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


#: The criteria a reason may name, for the tallies.
_CRITERIA = (
    "hold tilt",
    "hold thrust",
    "descent tilt",
    "descent thrust",
    "RMS roll",
    "RMS pitch",
    "RMS heave velocity",
)


def classify_episodes(scenario: str, airframe: str, episodes: int, seed: int) -> dict[str, Any]:
    """Shares of GO / HOLD / NO_FLY over ``episodes`` episodes of ``scenario`` flown by ``airframe``,
    the failed criteria's counts and the inputs' 5th / 50th / 95th percentiles."""
    import numpy as np

    from swarm_env.physics.envelope import VERDICT_LABELS
    from swarm_env.swarm.airframes import apply_airframe
    from swarm_env.swarm.envelope_check import classify_worlds
    from swarm_env.swarm.scenario import make_scenario
    from swarm_env.swarm.simulator import SwarmSimulator

    sc = apply_airframe(make_scenario(scenario), airframe)
    sim = SwarmSimulator(sc, n_worlds=episodes, seed=seed)
    got = classify_worlds(sc, sim)
    inputs = ("wind_speed_mps", "gust_sigma_mps", "roll_rms_deg", "pitch_rms_deg", "heave_velocity_rms_mps",
              "tilt_deg", "thrust_ratio")  # fmt: skip
    return {
        "scenario": sc.name, "episodes": episodes, "seed": seed, "hold_height_m": got.hold_height_m,
        "window_s": got.window_s,
        "share": {label: float(np.mean(got.verdict == code)) for code, label in enumerate(VERDICT_LABELS)},
        "failed": {c: int(sum(f"{c} " in r for r in got.reasons)) for c in _CRITERIA},
        "percentiles_5_50_95": {
            name: np.round(np.percentile(getattr(got, name), [5, 50, 95]), 3).tolist() for name in inputs
        },
    }  # fmt: skip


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
    if args.classify:
        data["episodes"] = []
        data["command"] += f" --episodes {args.episodes} --seed {args.seed}"
        for scenario in dict.fromkeys(args.classify):
            data["command"] += f" --classify {scenario}"
            row = classify_episodes(scenario, args.airframe, args.episodes, args.seed)
            data["episodes"].append(row)
            share = row["share"]
            failed = ", ".join(f"{k} {n}" for k, n in row["failed"].items() if n) or "none"
            print(
                f"  {row['scenario']}, {args.episodes} episodes from seed {args.seed}: "
                + ", ".join(f"{k.upper()} {100 * x:.1f} %" for k, x in share.items())
                + f" (failed: {failed})"
            )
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

"""Deck-motion prediction: error against horizon per sea state, and what prediction costs.

Run ``python -m benchmarks.deck_prediction`` (``--worlds``, ``--seconds``, ``--quick``). Two tables:

* **error** — the normalised RMS error of the forecasts of heave, heave rate, roll and pitch at the
  ten landing slots against horizon (1, 2, 3, 5, 7, 10 s), per sea state (Bales 3-6 on sea_state_4's
  ship, and the all-weather training distribution), for the history predictor with the deck sensed
  without noise (deck sensing off) and with the presets' deck sensing (``rtk``), and for the oracle
  (a check: ~0). A forecast issued at t for t + h is compared with the deck the simulator reaches at
  t + h (the deck's world height at the slot, so the error in the predictor's mean level counts); the
  RMS error is divided by the standard deviation of the true signal at the slots (each world and slot
  about its own mean). 1 is the error of forecasting the mean; forecasts are issued every 2 s;
  the predictors warm up on the 300 s before t = 0 (``HistoryPredictor``'s default).
* **cost** — ``observe`` plus the forecasts a recovery manager asks for per decision period (the ten
  slots at four horizons and the quiescence index over 10 s), for 1 and 1024 worlds, beside ten
  control steps of the simulator on the same worlds (one decision period of 0.1 s).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["HORIZONS_S", "SEA_CASES", "bench_cost", "main", "prediction_errors", "sea_case"]

#: Forecast horizons of the error table, s.
HORIZONS_S = (1.0, 2.0, 3.0, 5.0, 7.0, 10.0)

#: The rows of the error table: a name and how to build its scenario.
SEA_CASES = ("sea_state_3", "sea_state_4", "sea_state_5", "sea_state_6", "all_weather")

_ALL_WEATHER = Path(__file__).resolve().parents[1] / "training" / "configs" / "all_weather_scenario.toml"
_DECISION_S = 0.1
_NAMES = ("heave", "heave rate", "roll", "pitch")


def sea_case(name: str, *, sensed: bool) -> Any:
    """The scenario of an error row: Bales sea state ``n`` on sea_state_4's ship and deck (the presets
    for 4 and 6), or the all-weather distribution; with the preset's deck sensing or without it."""
    from swarm_env.physics.sea import sea_state
    from swarm_env.physics.sensors import DeckSensingConfig
    from swarm_env.swarm.scenario import make_scenario

    if name == "all_weather":
        sc = make_scenario(str(_ALL_WEATHER))
    elif name in ("sea_state_4", "sea_state_6"):
        sc = make_scenario(name)
    else:
        sc = make_scenario("sea_state_4").replace(name=name, sea=sea_state(int(name.rsplit("_", 1)[1])))
    return sc if sensed else sc.replace(deck_sensing=DeckSensingConfig())


def _truth(sim: Any, slots: np.ndarray) -> np.ndarray:
    """(W, N, 4) the deck now at the slots: world height (m), vertical velocity (m/s), roll, pitch (rad)."""
    from swarm_env.physics.deck import deck_points, surface_at

    pose = sim.deck[:, None, :]
    where = deck_points(pose, slots[None])
    out = np.empty((sim.n_worlds, slots.shape[0], 4))
    out[..., 0] = where[..., 2]
    out[..., 1] = surface_at(pose, where[..., :2])["velocity"][..., 2]
    out[..., 2] = sim.deck[:, None, 6]
    out[..., 3] = sim.deck[:, None, 7]
    return out


def prediction_errors(
    scenario: Any, n_worlds: int, seconds: float, *, seed: int = 0, every_s: float = 2.0, **options: Any
) -> dict:
    """Normalised RMS forecast errors of the history predictor and the oracle on one scenario.

    Returns:
        ``{"history": (H, 4), "oracle": (H, 4), "std": (4,)}``: RMS error / std of the true signal
        per horizon of :data:`HORIZONS_S` and :data:`_NAMES`; the signals' std (m, m/s, rad, rad).
        ``options`` go to the history predictor (:class:`~swarm_env.swarm.deck_prediction.HistoryPredictor`).
    """
    from swarm_env.swarm.deck_prediction import make_predictor
    from swarm_env.swarm.simulator import SwarmSimulator

    sim = SwarmSimulator(scenario, n_worlds, seed=seed)
    slots = np.asarray(sim.slots, dtype=np.float64)
    predictors = {"history": make_predictor("history", sim, _DECISION_S, **options),
                  "oracle": make_predictor("oracle", sim, _DECISION_S)}  # fmt: skip
    horizons = np.array(HORIZONS_S)
    steps = round(_DECISION_S / sim.dt)
    lead = round(horizons.max() / _DECISION_S)
    n_periods = round(seconds / _DECISION_S) + lead
    issue_every = round(every_s / _DECISION_S)
    truth = np.empty((n_periods + 1, sim.n_worlds, slots.shape[0], 4))
    truth[0] = _truth(sim, slots)
    issued: dict[str, list[tuple[int, np.ndarray]]] = {kind: [] for kind in predictors}
    for k in range(n_periods + 1):
        if k:
            for _ in range(steps):
                sim.step()
            for p in predictors.values():
                p.observe(sim)
            truth[k] = _truth(sim, slots)
        if k % issue_every == 0 and k + lead <= n_periods:
            for kind, p in predictors.items():
                f = p.forecast(slots, horizons)  # (W, N, H, 4)
                f[..., 0] += p.mean_height(slots)[..., None]  # the deck's world height
                issued[kind].append((k, f))
    offsets = np.round(horizons / _DECISION_S).astype(int)
    std = np.sqrt(np.mean(np.var(truth, axis=0), axis=(0, 1)))  # pooled over worlds and slots
    out: dict[str, Any] = {"std": std}
    for kind, rows in issued.items():
        err = np.stack([f - np.moveaxis(truth[k + offsets], 0, 2) for k, f in rows])  # (I, W, N, H, 4)
        out[kind] = np.sqrt(np.mean(err**2, axis=(0, 1, 2))) / std
    return out


def bench_cost(n_worlds: int, *, scenario: str = "sea_state_4", repeats: int = 30) -> dict[str, float]:
    """Per decision period, in microseconds: ``observe`` (amortised over the refits), the forecasts a
    recovery manager asks for (ten slots, four horizons, and the quiescence index over 10 s), and ten
    control steps of the simulator on the same worlds."""
    from swarm_env.swarm.deck_prediction import make_predictor
    from swarm_env.swarm.simulator import SwarmSimulator

    sim = SwarmSimulator(scenario, n_worlds, seed=0)
    slots = np.asarray(sim.slots, dtype=np.float64)
    p = make_predictor("history", sim, _DECISION_S)
    steps = round(_DECISION_S / sim.dt)
    for _ in range(steps):  # compiled before the clock starts
        sim.step()
    # observe: every call of a refit cycle, so the solve's share is counted (refit every 5 s = 50 calls)
    cycle = p.refit_every * p.lag  # type: ignore[attr-defined]
    for _ in range(cycle):  # the compiled update and refit loaded before the clock starts
        p.observe(sim)
    t0 = time.perf_counter()
    for _ in range(cycle):
        p.observe(sim)
    observe = (time.perf_counter() - t0) / cycle
    forecast = quiet = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        p.forecast(slots, [1.0, 2.0, 3.0, 5.0])
        t1 = time.perf_counter()
        p.quiescence(slots, 10.0)
        t2 = time.perf_counter()
        forecast, quiet = min(forecast, t1 - t0), min(quiet, t2 - t1)
    control = np.inf
    for _ in range(max(3, repeats // 10)):
        t0 = time.perf_counter()
        for _ in range(steps):
            sim.step()
        control = min(control, time.perf_counter() - t0)
    us = 1e6
    return {
        "observe_us": observe * us,
        "forecast_us": forecast * us,
        "quiescence_us": quiet * us,
        "ten_steps_us": control * us,
    }


def _print_errors(name: str, result: dict[str, np.ndarray], sensed: dict[str, np.ndarray]) -> None:
    std = result["std"]
    units = (f"{std[0]:.3f} m", f"{std[1]:.3f} m/s", f"{np.degrees(std[2]):.2f} deg", f"{np.degrees(std[3]):.2f} deg")
    for j, channel in enumerate(_NAMES):
        for label, table in (
            ("history, exact deck", result["history"]),
            ("history, rtk sensing", sensed["history"]),
            ("oracle", result["oracle"]),
        ):
            cells = " ".join(f"{x:6.3f}" for x in table[:, j])
            print(f"{name:12s} {channel:10s} {units[j]:>10s}  {label:21s} {cells}")


def main(argv: Sequence[str] | None = None) -> int:
    """Print the error table and the cost table."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.deck_prediction", description=__doc__.split("\n")[0])
    parser.add_argument("--worlds", type=int, default=64, help="worlds per sea state (default 64)")
    parser.add_argument("--seconds", type=float, default=120.0, help="seconds of forecasts per world (default 120)")
    parser.add_argument("--cases", nargs="*", default=list(SEA_CASES), choices=SEA_CASES, help="error rows")
    parser.add_argument("--no-cost", action="store_true", help="skip the cost table")
    parser.add_argument("--quick", action="store_true", help="8 worlds, 30 s, sea_state_4 only")
    args = parser.parse_args(argv)
    if args.quick:
        args.worlds, args.seconds, args.cases = 8, 30.0, ["sea_state_4"]
    horizons = " ".join(f"{h:5.0f}s" for h in HORIZONS_S)
    print(f"normalised RMS error (RMS error / std of the signal at the ten slots), {args.worlds} worlds x "
          f"{args.seconds:g} s of forecasts every 2 s, seed 0")  # fmt: skip
    print(f"{'case':12s} {'channel':10s} {'std':>10s}  {'predictor':21s} {horizons}")
    for name in args.cases:
        exact = prediction_errors(sea_case(name, sensed=False), args.worlds, args.seconds)
        sensed = prediction_errors(sea_case(name, sensed=True), args.worlds, args.seconds)
        _print_errors(name, exact, sensed)
    if not args.no_cost:
        print("\ncost per decision period (0.1 s), sea_state_4, us: best of repeats (observe: mean over a refit cycle)")
        print(f"{'worlds':>7s} {'observe':>9s} {'forecast':>9s} {'quiesc.':>9s} {'10 steps':>10s} {'share':>7s}")
        for n in (1, 1024):
            c = bench_cost(n)
            share = (c["observe_us"] + c["forecast_us"] + c["quiescence_us"]) / c["ten_steps_us"]
            print(f"{n:7d} {c['observe_us']:9.1f} {c['forecast_us']:9.1f} {c['quiescence_us']:9.1f} "
                  f"{c['ten_steps_us']:10.1f} {100 * share:6.1f}%")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""How much of a policy's unsafe tilt at touchdown the wind demands: the trim tilt of each touchdown.

A drone holding station in a steady wind must tilt into it (``hover_trim_in_wind``,
docs/models.md). For every touchdown of a policy this script takes the air velocity at the drone,
relative to the deck it lands on, computes the tilt that holding station in that air needs, and
compares it with the tilt at touchdown: a landing unsafe by tilt where the trim itself exceeds the
safe rule's limit is one the wind imposed; one where it does not is the policy's own. It also
reports where the drones that exceeded the tilt-limit failure did so (air speed, height, time).

Run from the repository root::

    python examples/wind_trim_at_touchdown.py --policy pretrained:all_weather --scenario sea_state_4
"""

from __future__ import annotations

import argparse

import numpy as np

from baselines.rollout import run_batch
from swarm_env.physics.quadrotor import hover_trim_in_wind
from swarm_env.swarm.outcomes import Failure, SafetyThresholds, Status, Touchdown
from swarm_env.swarm.scenario import make_scenario
from swarm_env.swarm.simulator import SwarmSimulator
from training.pretrained import resolve_policy


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--policy", default="pretrained:all_weather")
    parser.add_argument("--scenario", default="sea_state_4")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=1_000_000_000)
    args = parser.parse_args()
    policy = resolve_policy(args.policy)
    scenario = make_scenario(args.scenario)
    landed_air, landed_yaw, landed_tilt, tilt_failures = [], [], [], []
    last: dict[str, np.ndarray] = {}

    def record(sim: SwarmSimulator) -> None:
        if last:
            new = (sim.status == Status.LANDED) & (last["status"] != Status.LANDED)
            landed_air.append(sim.air[new] - np.repeat(sim.deck[:, None, 3:6], sim.n_drones, 1)[new])
            landed_yaw.append(sim.state[new][:, 8])
            landed_tilt.append(sim.touchdown[new][:, Touchdown.TILT])
            failed = (sim.failure == Failure.TILT_LIMIT) & (last["failure"] != Failure.TILT_LIMIT)
            w, d = np.nonzero(failed)
            air = np.linalg.norm(last["air"][w, d], axis=-1)
            height = last["state"][w, d, 11] - last["deck"][w, 2]
            tilt_failures.append(np.stack([sim.time[w], height, air], -1))
        last.update(status=sim.status.copy(), failure=sim.failure.copy(), air=sim.air.copy(),
                    state=sim.state.copy(), deck=sim.deck.copy())  # fmt: skip

    seeds = args.seed + np.arange(args.episodes, dtype=np.int64)
    run_batch(policy, scenario, seeds, recorder=record)
    air, yaw, tilt = np.concatenate(landed_air), np.concatenate(landed_yaw), np.concatenate(landed_tilt)
    theta, phi, _ = hover_trim_in_wind(air, yaw, params=scenario.quad, drag=scenario.drag.coefficients)
    trim = np.degrees(np.arccos(np.cos(theta) * np.cos(phi)))
    limit = SafetyThresholds().safe_tilt_deg
    print(f"{args.policy} on {scenario.name}, {args.episodes} episodes from seed {args.seed}: {len(trim)} touchdowns")
    speed = np.percentile(np.linalg.norm(air, axis=1), [10, 50, 90]).round(1)
    print(f"  air speed relative to the deck, p10/p50/p90: {speed} m/s")
    print(f"  trim tilt p10/p50/p90: {np.percentile(trim, [10, 50, 90]).round(1)} deg; "
          f"touchdown tilt: {np.percentile(tilt, [10, 50, 90]).round(1)} deg")  # fmt: skip
    windy = trim > limit
    print(f"  touchdowns in air whose trim exceeds {limit:g} deg: {windy.sum()}, of which tilted beyond it: "
          f"{(windy & (tilt > limit)).sum()}")  # fmt: skip
    print(f"  the other touchdowns: {(~windy).sum()}, of which tilted beyond it: {(~windy & (tilt > limit)).sum()}")
    fails = np.concatenate(tilt_failures) if tilt_failures else np.zeros((0, 3))
    if len(fails):
        t, h, a = (np.percentile(fails[:, k], [10, 50, 90]).round(1) for k in range(3))
        print(f"  tilt-limit failures: {len(fails)}; p10/p50/p90 time {t} s, height above the deck {h} m, air {a} m/s")


if __name__ == "__main__":
    main()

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
from dataclasses import dataclass

import numpy as np

from baselines.policies import Policy
from baselines.rollout import run_batch
from swarm_env.physics.quadrotor import hover_trim_in_wind
from swarm_env.swarm.outcomes import Failure, SafetyThresholds, Status, Touchdown
from swarm_env.swarm.scenario import ScenarioConfig, make_scenario
from swarm_env.swarm.simulator import SwarmSimulator
from training.pretrained import resolve_policy


@dataclass(frozen=True)
class TouchdownTrims:
    """Every touchdown of a run, and every tilt-limit failure.

    Attributes:
        air: (K, 3) air velocity at each touching-down drone relative to the deck's, world axes, m/s.
        trim: (K,) the tilt that holding station in that air needs, deg (0 with drag off).
        tilt: (K,) the tilt at touchdown, deg.
        tilt_failures: (F, 3) time (s), height above the deck origin (m) and air speed (m/s) of
            each drone the step before it passed the tilt limit.
    """

    air: np.ndarray
    trim: np.ndarray
    tilt: np.ndarray
    tilt_failures: np.ndarray


def touchdown_trims(policy: Policy, scenario: ScenarioConfig, seeds: np.ndarray) -> TouchdownTrims:
    """Run the episodes with these seeds in one batch and record each touchdown's trim tilt."""
    air_at, yaw_at, tilt_at, failures = [np.zeros((0, 3))], [np.zeros(0)], [np.zeros(0)], [np.zeros((0, 3))]
    last: dict[str, np.ndarray] = {}

    def record(sim: SwarmSimulator) -> None:
        if last:
            new = (sim.status == Status.LANDED) & (last["status"] != Status.LANDED)
            air_at.append(sim.air[new] - np.repeat(sim.deck[:, None, 3:6], sim.n_drones, 1)[new])
            yaw_at.append(sim.state[new][:, 8])
            tilt_at.append(sim.touchdown[new][:, Touchdown.TILT])
            w, d = np.nonzero((sim.failure == Failure.TILT_LIMIT) & (last["failure"] != Failure.TILT_LIMIT))
            height = last["state"][w, d, 11] - last["deck"][w, 2]
            failures.append(np.stack([sim.time[w], height, np.linalg.norm(last["air"][w, d], axis=-1)], -1))
        last.update(status=sim.status.copy(), failure=sim.failure.copy(), air=sim.air.copy(),
                    state=sim.state.copy(), deck=sim.deck.copy())  # fmt: skip

    run_batch(policy, scenario, np.asarray(seeds, dtype=np.int64), recorder=record)
    air, yaw = np.concatenate(air_at), np.concatenate(yaw_at)
    if scenario.drag.enabled:
        theta, phi, _ = hover_trim_in_wind(air, yaw, params=scenario.quad, drag=scenario.drag.coefficients)
        trim = np.degrees(np.arccos(np.cos(theta) * np.cos(phi)))
    else:  # no drag: holding station in any air needs no tilt
        trim = np.zeros(len(air))
    return TouchdownTrims(air=air, trim=trim, tilt=np.concatenate(tilt_at), tilt_failures=np.concatenate(failures))


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--policy", default="pretrained:all_weather")
    parser.add_argument("--scenario", default="sea_state_4")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=1_000_000_000)
    args = parser.parse_args()
    scenario = make_scenario(args.scenario)
    seeds = args.seed + np.arange(args.episodes, dtype=np.int64)
    r = touchdown_trims(resolve_policy(args.policy), scenario, seeds)
    air, trim, tilt = r.air, r.trim, r.tilt
    limit = SafetyThresholds().safe_tilt_deg
    print(f"{args.policy} on {scenario.name}, {args.episodes} episodes from seed {args.seed}: {len(trim)} touchdowns")
    if not len(trim):
        return
    speed = np.percentile(np.linalg.norm(air, axis=1), [10, 50, 90]).round(1)
    print(f"  air speed relative to the deck, p10/p50/p90: {speed} m/s")
    print(f"  trim tilt p10/p50/p90: {np.percentile(trim, [10, 50, 90]).round(1)} deg; "
          f"touchdown tilt: {np.percentile(tilt, [10, 50, 90]).round(1)} deg")  # fmt: skip
    windy = trim > limit
    print(f"  touchdowns in air whose trim exceeds {limit:g} deg: {windy.sum()}, of which tilted beyond it: "
          f"{(windy & (tilt > limit)).sum()}")  # fmt: skip
    print(f"  the other touchdowns: {(~windy).sum()}, of which tilted beyond it: {(~windy & (tilt > limit)).sum()}")
    fails = r.tilt_failures
    if len(fails):
        t, h, a = (np.percentile(fails[:, k], [10, 50, 90]).round(1) for k in range(3))
        print(f"  tilt-limit failures: {len(fails)}; p10/p50/p90 time {t} s, height above the deck {h} m, air {a} m/s")


if __name__ == "__main__":
    main()

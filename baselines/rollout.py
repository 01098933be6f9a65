"""Run a policy over many seeded episodes in the batched simulator: the outcome arrays of every episode.

Episode ``e`` of a run with seed ``K`` has the episode seed ``K + e``
(:func:`~swarm_env.swarm.seeding.episode_seed`), so it is the episode that
``swarm_env.parallel_env().reset(seed=K + e)`` and ``SwarmSimulator(..., seed=K + e)`` start,
whatever the batch size. Episodes run in batches of up to ``batch_size`` worlds; the loop is
over control steps, vectorised over worlds and drones. A world runs until all its drones have
landed or failed, or until the scenario's ``max_steps`` (truncation); a finished world is
frozen with the simulator's ``active`` mask, so its record is the same in any batch. For
policies that need no observations (the LQR-I baselines), batches run in threads
(``workers``): the compiled step releases the GIL.

A policy that needs no observations skips the observation pass, and an all-zero residual or
set-point action is applied as no input at all: the LQR-I steps alone. Other policies see
``LandingTask.observe()`` every ``action_repeat`` control steps, and their actions are
clipped and mapped by :meth:`~swarm_env.rl.task.LandingTask.simulator_inputs`, exactly as in
training.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

from baselines.policies import Policy
from swarm_env.rl.actions import N_ACTIONS
from swarm_env.rl.observations import OBS_DIM
from swarm_env.rl.task import LandingTask
from swarm_env.swarm.outcomes import OutcomeRecords, RecoveryRecord
from swarm_env.swarm.scenario import ScenarioConfig
from swarm_env.swarm.seeding import episode_seed
from swarm_env.swarm.simulator import SwarmSimulator

__all__ = ["BatchStoppedError", "Rollout", "available_cpus", "run_batch", "run_episodes"]


@dataclass(frozen=True)
class Rollout:
    """The outcomes of E episodes of N drones.

    Attributes:
        records: the outcome arrays, (E, N) (``Failure.TIMEOUT`` where a drone was still flying
            at truncation).
        episode_time: (E,) simulated time at each episode's end, s.
        seeds: (E,) the episode seeds.
    """

    records: OutcomeRecords
    episode_time: np.ndarray
    seeds: np.ndarray

    @classmethod
    def concatenate(cls, parts: list[Rollout]) -> Rollout:
        """The rollouts one after the other."""
        return cls(
            records=OutcomeRecords(
                status=np.concatenate([p.records.status for p in parts]),
                failure=np.concatenate([p.records.failure for p in parts]),
                touchdown=np.concatenate([p.records.touchdown for p in parts]),
                recovery=None
                if parts[0].records.recovery is None
                else RecoveryRecord.concatenate([p.records.recovery for p in parts if p.records.recovery is not None]),
            ),
            episode_time=np.concatenate([p.episode_time for p in parts]),
            seeds=np.concatenate([p.seeds for p in parts]),
        )


def available_cpus() -> int:
    """CPUs this process may run on (its affinity where the OS reports it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - macOS and Windows have no affinity call
        return max(1, os.cpu_count() or 1)


def run_episodes(
    policy: Policy,
    scenario: ScenarioConfig,
    episodes: int,
    seed: int,
    *,
    batch_size: int,
    workers: int,
    progress: bool = False,
) -> Rollout:
    """Episodes ``0 .. episodes - 1`` of a run seeded ``seed`` (validated arguments).

    Args:
        policy: the policy.
        scenario: the scenario.
        episodes: number of episodes, >= 1.
        seed: the run's seed; episode ``e`` has seed ``seed + e``.
        batch_size: largest number of worlds simulated together.
        workers: threads stepping batches at once, for a policy that needs no observations.
        progress: a progress bar (tqdm, on stderr), in control steps.
    """
    episode_seed(seed, episodes - 1)  # every episode seed must be valid
    # Observation-free policies (the LQR-I) spend their time in the compiled step, which
    # releases the GIL: their batches run in threads. Other policies share one model (and
    # perhaps per-episode state), so their batches run one after the other.
    threads = workers if not policy.needs_observations else 1
    size = min(batch_size, -(-episodes // threads))  # enough batches to keep every thread busy
    starts = range(0, episodes, size)
    desc = f"{policy.name} / {scenario.name}"
    stop = threading.Event()  # set on a Ctrl-C (or an error): the other threads' batches end at their next step
    with tqdm(total=len(starts) * scenario.max_steps, desc=desc, unit="step", disable=not progress, leave=False) as bar:

        def batch(start: int) -> Rollout:
            seeds = seed + start + np.arange(min(size, episodes - start), dtype=np.int64)
            return run_batch(policy, scenario, seeds, bar, stop=stop)

        if threads == 1 or len(starts) == 1:
            parts = [batch(start) for start in starts]
        else:
            with ThreadPoolExecutor(max_workers=threads, thread_name_prefix="swarm-eval") as pool:
                try:
                    parts = list(pool.map(batch, starts))
                except BaseException:
                    stop.set()  # else leaving the pool waits for every batch to run out (seconds each)
                    raise
    return Rollout.concatenate(parts)


class BatchStoppedError(Exception):
    """A batch ended early because its run was interrupted (:func:`run_episodes`)."""


def run_batch(
    policy: Policy,
    scenario: ScenarioConfig,
    seeds: np.ndarray,
    bar: tqdm | None = None,
    *,
    recorder: Callable[[SwarmSimulator], None] | None = None,
    stop: threading.Event | None = None,
) -> Rollout:
    """The episodes with these seeds, simulated together in one batch.

    Args:
        policy: the policy.
        scenario: the scenario.
        seeds: (W,) episode seeds.
        bar: a progress bar to advance by the control steps.
        recorder: called with the simulator after the reset and after every control step (to
            record frames of a video, :mod:`baselines.video`); it must not change the simulator.
        stop: when set (by another thread), the batch ends before its next step with ``BatchStoppedError``.

    Raises:
        ValueError: if the policy returns actions of the wrong shape or non-finite actions.
    """
    w = len(seeds)
    task = LandingTask(policy.task_config(scenario), w)
    sim = task.sim
    task.reset(seeds=seeds)
    policy.reset(w)
    repeat = task.config.action_repeat
    blank = None if policy.needs_observations else np.zeros((w, sim.n_drones, OBS_DIM), dtype=np.float32)
    expected = (w, sim.n_drones, N_ACTIONS)
    inputs = task.simulator_inputs(np.zeros(expected, dtype=np.float32))
    steps = 0
    if recorder is not None:
        recorder(sim)
    while True:
        if stop is not None and stop.is_set():
            raise BatchStoppedError("stopped: another batch of the run was interrupted or failed")
        running = ~(sim.done | sim.truncated)
        if not running.any():
            break
        if steps % repeat == 0:
            obs = task.observe() if blank is None else blank
            action = np.asarray(policy.act(obs))
            if action.shape != expected:
                raise ValueError(f"policy {policy.name!r}: expected actions of shape {expected}, got {action.shape}")
            if not np.all(np.isfinite(action)):
                raise ValueError(f"policy {policy.name!r}: expected finite actions, got non-finite values")
            inputs = task.simulator_inputs(action.astype(np.float32, copy=False))
        task.advance(inputs, active=running)
        steps += 1
        if recorder is not None:
            recorder(sim)
        if bar is not None:
            bar.update()
    if bar is not None:
        bar.update(scenario.max_steps - steps)
    return Rollout(records=sim.records(), episode_time=sim.time.copy(), seeds=np.asarray(seeds, dtype=np.int64))

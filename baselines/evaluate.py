"""Evaluate a policy over many seeded episodes: per-drone records and the ``summary.json`` entry.

:func:`evaluate` runs ``episodes`` episodes of one scenario for one policy in the batched
simulator (:mod:`baselines.rollout`: episode ``e`` of an evaluation with seed ``K`` is episode
seed ``K + e``, the episode ``swarm_env.parallel_env().reset(seed=K + e)`` starts), and
summarises them (:mod:`baselines.statistics`).

Per drone-episode record (one CSV row, :data:`RECORD_FIELDS`): policy, scenario, episode,
seed, drone id, role, level, landed, safe, on_slot, the touchdown record (time, landing
error, normal and tangential speed relative to the deck, impact energy, tilt, deck x and y;
empty when the drone did not land) and the failure reason (empty for none; a name of
``FAILURE_REASONS``, ``"timeout"`` for a drone still flying at truncation).

* **safe**: landed with normal speed <= ``SafetyThresholds.safe_normal_speed_mps`` and tilt
  <= ``SafetyThresholds.safe_tilt_deg``;
* **on slot**: landed with landing error <= ``SafetyThresholds.on_slot_error_m`` (whatever its speed).

Summary entry (one per policy and scenario): ``policy``, ``scenario``, ``episodes``, ``seed``,
``n_drone_episodes``, ``policy_info``, ``thresholds``, the landed, safe-touchdown and on-slot
rates over all drone-episodes, for each touchdown quantity over the drones that landed ``n``,
``mean``, ``std`` (sample, ddof = 1; 0 for one value), ``p95`` (linear interpolation),
95 % intervals that resample whole episodes (``<rate>_ci95``, ``mean_ci95``; ``None`` when
every episode is the same one), ``failures`` (every reason, zeros included),
``mean_episode_time_s``, ``distinct_episodes`` and ``wall_time_s``, the only value that
differs between two runs with the same seed.

With the scenario's recovery procedure on (``[recovery] enabled = true``), each record also has the
drone's ``phase`` at the end, its last clearance time ``t_cleared_s``, its ``waveoffs``, whether it was
``recovered`` (landed within the budget), and its episode's ``envelope`` verdict, ``in_envelope`` and
``makespan_s`` (:data:`RECOVERY_RECORD_FIELDS`, after the other columns of ``episodes.csv``), and the
summary entry has a ``"recovery"`` report (:mod:`baselines.recovery_report`); without it neither
appears, so the paper's outputs are unchanged.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from baselines.policies import Policy
from baselines.policy_specs import resolve_policy
from baselines.recovery_report import recovery_report
from baselines.rollout import Rollout, available_cpus, run_episodes
from baselines.statistics import STAT_METRICS, summarise
from swarm_env import validation as v
from swarm_env.swarm.outcomes import PHYSICAL_TOUCHDOWN_FIELDS, TOUCHDOWN_FIELDS, SafetyThresholds
from swarm_env.swarm.scenario import ScenarioConfig, make_scenario
from swarm_env.swarm.seeding import validate_seed

__all__ = [
    "RECORD_FIELDS",
    "RECOVERY_RECORD_FIELDS",
    "DroneEpisode",
    "EvalResult",
    "drone_episodes",
    "eval_result",
    "evaluate",
]

_DEFAULT_BATCH = 1000


@dataclass(frozen=True, slots=True)
class DroneEpisode:
    """One drone's outcome in one episode: a row of ``episodes.csv`` (units in the names).

    The touchdown values are ``None`` for a drone that did not land; ``failure`` is ``""``
    for none, else a failure name (``"timeout"`` included); ``outcome`` is every drone's outcome under
    one name (:func:`~swarm_env.swarm.outcomes.outcome_names`: ``safe``, ``hard``, ``unsettled``,
    ``unsafe``, the failures); the physical touchdown model's record (from ``tangential_deck_x_mps``
    on) is ``None`` under the instant model, and kept for a drone the dynamics failed on the deck.
    """

    policy: str
    scenario: str
    episode: int
    seed: int
    drone: str
    role: str
    level: int
    landed: bool
    safe: bool
    on_slot: bool
    touchdown_time_s: float | None
    landing_error_m: float | None
    normal_speed_mps: float | None
    tangential_speed_mps: float | None
    impact_energy_j: float | None
    tilt_deg: float | None
    deck_x: float | None
    deck_y: float | None
    failure: str
    outcome: str = ""
    tangential_deck_x_mps: float | None = None
    tangential_deck_y_mps: float | None = None
    tilt_deck_x_deg: float | None = None
    tilt_deck_y_deg: float | None = None
    thrust_at_contact_n: float | None = None
    deck_heave_rate_mps: float | None = None
    peak_accel_g: float | None = None
    slide_m: float | None = None
    slide_index: float | None = None
    tip_index: float | None = None
    feet_on_deck: float | None = None
    # the recovery procedure's record (None without it): per drone, then the episode's
    phase: str | None = None
    t_cleared_s: float | None = None
    waveoffs: int | None = None
    recovered: bool | None = None
    envelope: str | None = None
    in_envelope: bool | None = None
    makespan_s: float | None = None


#: The recovery procedure's columns, after :data:`RECORD_FIELDS` in ``episodes.csv`` when the scenario has it on.
RECOVERY_RECORD_FIELDS = ("phase", "t_cleared_s", "waveoffs", "recovered", "envelope", "in_envelope", "makespan_s")
#: Columns of ``episodes.csv``, in order (and :data:`RECOVERY_RECORD_FIELDS` with recovery on).
RECORD_FIELDS = tuple(f.name for f in fields(DroneEpisode) if f.name not in RECOVERY_RECORD_FIELDS)
#: The touchdown columns of a record, by their outcome names.
_TOUCHDOWN_COLUMNS = (
    "touchdown_time_s", "landing_error_m", "normal_speed_mps", "tangential_speed_mps", "impact_energy_j",
    "tilt_deg", "deck_x", "deck_y",
)  # fmt: skip


@dataclass(frozen=True)
class EvalResult:
    """One policy evaluated on one scenario.

    Attributes:
        policy: the policy's name.
        scenario: the scenario's name.
        episodes: number of episodes.
        seed: seed of episode 0 (episode ``e`` has seed ``seed + e``).
        thresholds: the safe and on-slot thresholds.
        records: one per episode and drone, episode-major.
        summary: the ``summary.json`` entry (see the module docstring).
    """

    policy: str
    scenario: str
    episodes: int
    seed: int
    thresholds: SafetyThresholds
    records: tuple[DroneEpisode, ...]
    summary: dict[str, Any]

    def values(self, metric: str) -> np.ndarray:
        """(n,) one touchdown quantity of :data:`~baselines.statistics.STAT_METRICS` over the drones that landed."""
        if metric not in STAT_METRICS:
            raise KeyError(f"metric: expected one of {list(STAT_METRICS)}, got {metric!r}")
        return np.array([getattr(r, metric) for r in self.records if r.landed], dtype=np.float64)


def drone_episodes(
    policy: str, config: ScenarioConfig, rollout: Rollout, thr: SafetyThresholds
) -> tuple[DroneEpisode, ...]:
    """The CSV rows of a rollout, episode-major."""
    fm = config.formation
    parents, levels = fm.parent_array, fm.levels
    ids = [f"drone_{i}" for i in range(fm.n_drones)]
    roles = ["leader" if p < 0 else "follower" for p in parents]
    rec = rollout.records
    landed = rec.landed.tolist()
    safe = thr.safe(rec.touchdown, rec.status).tolist()
    on_slot = thr.on_slot(rec.touchdown, rec.status).tolist()
    names = rec.failure_names().tolist()
    verdicts = rec.outcome_names(thr).tolist()
    columns = [rec.field(name).tolist() for name in _TOUCHDOWN_COLUMNS]
    physical = [rec.touchdown[..., TOUCHDOWN_FIELDS[name]].tolist() for name in PHYSICAL_TOUCHDOWN_FIELDS]
    seeds = rollout.seeds.tolist()
    recovery = _recovery_columns(rollout)
    out = []
    for e in range(len(landed)):
        for i in range(len(ids)):
            ok = bool(landed[e][i])
            values = {name: (col[e][i] if ok else None) for name, col in zip(_TOUCHDOWN_COLUMNS, columns, strict=True)}
            for name, col in zip(PHYSICAL_TOUCHDOWN_FIELDS, physical, strict=True):
                values[name] = col[e][i] if math.isfinite(col[e][i]) else None
            out.append(
                DroneEpisode(
                    policy=policy, scenario=config.name, episode=e, seed=int(seeds[e]), drone=ids[i], role=roles[i],
                    level=int(levels[i]), landed=ok, safe=bool(safe[e][i]), on_slot=bool(on_slot[e][i]),
                    failure=str(names[e][i]), outcome=str(verdicts[e][i]), **values,
                    **({} if recovery is None else recovery(e, i)),
                )
            )  # fmt: skip
    return tuple(out)


def _recovery_columns(rollout: Rollout) -> Callable[[int, int], dict[str, Any]] | None:
    """The recovery columns of drone ``i`` in episode ``e``, or ``None`` without the recovery procedure."""
    rec = getattr(rollout.records, "recovery", None)
    if rec is None:
        return None
    phase, cleared = rec.phase_labels.tolist(), rec.t_cleared.tolist()
    waveoffs, recovered = rec.waveoffs.tolist(), rec.recovered.tolist()
    envelope, inside, makespan = rec.envelope_labels.tolist(), rec.in_envelope.tolist(), rec.makespan_s.tolist()

    def columns(e: int, i: int) -> dict[str, Any]:
        return {
            "phase": str(phase[e][i]), "t_cleared_s": cleared[e][i] if math.isfinite(cleared[e][i]) else None,
            "waveoffs": int(waveoffs[e][i]), "recovered": bool(recovered[e][i]), "envelope": str(envelope[e]),
            "in_envelope": bool(inside[e]), "makespan_s": makespan[e] if math.isfinite(makespan[e]) else None,
        }  # fmt: skip

    return columns


def evaluate(
    policy: Policy | str,
    scenario: ScenarioConfig | str = "paper",
    episodes: int = 100,
    seed: int = 0,
    *,
    thresholds: SafetyThresholds | None = None,
    batch_size: int = _DEFAULT_BATCH,
    workers: int | None = None,
    progress: bool = False,
) -> EvalResult:
    """Run ``episodes`` seeded episodes of ``scenario`` under ``policy`` and summarise them.

    Args:
        policy: a :class:`~baselines.policies.Policy` or a spec for
            :func:`~baselines.policy_specs.resolve_policy` (``"lqri-paper"``, ``"pretrained:paper"``...).
        scenario: a preset name or a :class:`ScenarioConfig`.
        episodes: number of episodes, >= 1; episode ``e`` has episode seed ``seed + e``.
        seed: seed of episode 0, an integer in [0, 2**63 - 1].
        thresholds: safe and on-slot thresholds; default :class:`SafetyThresholds()`.
        batch_size: largest number of worlds simulated together, >= 1 (memory grows with it;
            results do not depend on it).
        workers: threads stepping batches at once for a policy that needs no observations
            (the LQR-I); default :func:`~baselines.rollout.available_cpus`. Results do not depend on it.
        progress: show a progress bar (tqdm, on stderr), in control steps.

    Returns:
        The per-drone records and the summary entry.

    Raises:
        ValueError: for a bad spec, episode count, seed, batch size or worker count
            (``ConfigError`` is one), or a policy returning actions of the wrong shape or non-finite.
        TypeError: if ``policy`` is neither a :class:`Policy` nor a string, or the seed is not an integer.
    """
    pol = resolve_policy(policy) if isinstance(policy, str) else policy
    if not isinstance(pol, Policy):
        raise TypeError(f"policy: expected a Policy or a spec string, got {type(pol).__name__}")
    config = make_scenario(scenario)
    episodes = v.positive_int("episodes", episodes)
    seed = validate_seed(seed)
    batch_size = v.positive_int("batch_size", batch_size)
    workers = available_cpus() if workers is None else v.positive_int("workers", workers)
    thr = SafetyThresholds() if thresholds is None else thresholds
    if not isinstance(thr, SafetyThresholds):
        raise TypeError(f"thresholds: expected a SafetyThresholds, got {type(thr).__name__}")
    started = time.perf_counter()
    rollout = run_episodes(pol, config, episodes, seed, batch_size=batch_size, workers=workers, progress=progress)
    return eval_result(pol, config, episodes, seed, thr, rollout, time.perf_counter() - started)


def eval_result(
    policy: Policy, config: ScenarioConfig, episodes: int, seed: int, thresholds: SafetyThresholds,
    rollout: Rollout, wall: float,
) -> EvalResult:  # fmt: skip
    """The :class:`EvalResult` of a rollout: its per-drone records and its summary entry.

    Args:
        policy: the policy that played the rollout.
        config: the scenario.
        episodes, seed: the rollout's episodes, ``seed + e`` for episode ``e``.
        thresholds: the safe and on-slot thresholds.
        rollout: what :func:`~baselines.rollout.run_episodes` (or chunks of it, concatenated) returned.
        wall: the wall time of the rollout, s.
    """
    entry: dict[str, Any] = {
        "policy": policy.name,
        "scenario": config.name,
        "episodes": episodes,
        "seed": seed,
        "n_drone_episodes": episodes * config.formation.n_drones,
        "policy_info": policy.describe(),
        "thresholds": thresholds.to_dict(),
        **summarise(rollout.records, rollout.episode_time, thresholds),
        "wall_time_s": wall,
    }
    report = recovery_report(rollout.records, thresholds, intervals=entry["distinct_episodes"] > 1)
    if report is not None:  # only with the recovery procedure on: paper and rough_sea entries are v0.2's
        entry["recovery"] = report
    records = drone_episodes(policy.name, config, rollout, thresholds)
    return EvalResult(policy.name, config.name, episodes, seed, thresholds, records, entry)

"""Evaluate policies over many seeded episodes in the batched simulator.

:func:`evaluate` runs ``episodes`` episodes of one scenario for one policy. Episode ``e`` of
an evaluation with seed ``K`` uses world seed ``K + e``, so it is the episode that
``swarm_env.parallel_env().reset(seed=K + e)`` and ``SwarmSimulator(..., seed=K + e)`` start,
whatever the batch size. Episodes run in batches of up to ``batch_size`` worlds; the loop is
over control steps, vectorised over worlds and drones. A world runs until all its drones
have landed or failed, or until the scenario's ``max_steps`` (truncation); a finished world
is frozen with the simulator's ``active`` mask, so its record is the same in any batch.
For the LQR-I baselines, batches run in threads (``workers``): the compiled step releases
the GIL.

A policy that needs no observations (the LQR-I baselines) skips the observation pass, and an
all-zero residual or set-point action is applied as no input at all: the LQR-I steps alone.
Other policies see ``LandingTask.observe()`` every ``action_repeat`` control steps and their
actions are clipped and mapped exactly as :class:`~swarm_env.rl.vec_env.SwarmVecEnv` does.

Per drone-episode record (one CSV row, :data:`RECORD_FIELDS`): policy, scenario, episode,
seed, drone id, role, level, landed, safe, on_slot, the touchdown record (time, landing
error, normal and tangential speed relative to the deck, impact energy, tilt, deck x and y;
empty when the drone did not land) and the failure reason (empty for none; a name of
``FAILURE_REASONS``, or ``"timeout"`` for a drone still flying at truncation).

* **safe**: landed with normal speed <= ``Thresholds.safe_normal_speed_mps`` and tilt
  <= ``Thresholds.safe_tilt_deg``;
* **on slot**: landed with landing error <= ``Thresholds.on_slot_error_m`` (whatever its speed).

Summary (one entry per policy and scenario, :func:`summarise`): the landed, safe-touchdown and
on-slot rates over all drone-episodes (episodes x 10) with 95 % Wilson score intervals (they
treat drone-episodes as independent, which the drones of one episode are not, so they are
somewhat narrow); for each touchdown quantity, over the drones that landed, ``n``, ``mean``,
``std`` (sample, ddof = 1; 0 for one value), ``p95`` (linear interpolation) and ``mean_ci95``,
a 95 % percentile bootstrap interval of the mean that resamples whole episodes
(:data:`BOOTSTRAP_RESAMPLES` resamples, a fixed RNG seed, so the same records give the same
interval); ``null`` when no drone landed. ``failures`` counts every reason (zeros included).
``wall_time_s`` is the only value that differs between two runs with the same seed.

Files (:func:`write_outputs`): ``summary.json`` is ``{"entries": [entry, ...]}``,
``episodes.csv`` has one row per episode and drone, and two figures
(:mod:`baselines.eval_figures`); every file is written atomically.
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from baselines.io import write_json_atomic, write_text_atomic
from baselines.policies import Policy, resolve_policy
from swarm_env import _validate as v
from swarm_env.rl.actions import to_simulator_inputs
from swarm_env.rl.observations import OBS_DIM
from swarm_env.rl.task import LandingTask
from swarm_env.swarm import kernel
from swarm_env.swarm.scenario import FAILURE_REASONS, ScenarioConfig, make_scenario
from swarm_env.swarm.simulator import FLYING, LANDED

__all__ = [
    "BOOTSTRAP_RESAMPLES",
    "EVAL_FILES",
    "FAILURE_NAMES",
    "RATE_METRICS",
    "RECORD_FIELDS",
    "STAT_METRICS",
    "DroneEpisode",
    "EvalResult",
    "Thresholds",
    "available_cpus",
    "evaluate",
    "format_comparison",
    "summarise",
    "wilson_interval",
    "write_episodes_csv",
    "write_outputs",
    "write_summary_json",
]

#: Files written by :func:`write_outputs`.
EVAL_FILES = ("summary.json", "episodes.csv", "eval_metrics.png", "eval_distributions.png")
#: Every failure name a record can carry, in code order, then ``"timeout"``.
FAILURE_NAMES = (*FAILURE_REASONS[1:], "timeout")
#: Rate keys of a summary entry (each with a ``<key>_ci95`` interval).
RATE_METRICS = ("landed_rate", "safe_touchdown_rate", "on_slot_rate")
#: Touchdown quantities summarised over landed drones, with their touchdown-record column.
STAT_METRICS = {
    "landing_error_m": kernel.TD_ERROR,
    "impact_energy_j": kernel.TD_ENERGY,
    "normal_speed_mps": kernel.TD_NORMAL,
    "tangential_speed_mps": kernel.TD_TANGENTIAL,
    "tilt_deg": kernel.TD_TILT,
    "touchdown_time_s": kernel.TD_TIME,
}
#: Resamples of the episode bootstrap of the means, and its RNG seed.
BOOTSTRAP_RESAMPLES = 1000
BOOTSTRAP_SEED = 0
_Z95 = 1.959963984540054
_DEFAULT_BATCH = 1000


@dataclass(frozen=True)
class Thresholds:
    """What counts as a safe touchdown and as a landing on the slot.

    Attributes:
        safe_normal_speed_mps: largest safe speed into the deck along its normal, m/s.
        safe_tilt_deg: largest safe tilt at touchdown, deg.
        on_slot_error_m: largest landing error (distance to the slot in deck coordinates) on the slot, m.

    Raises:
        ConfigError: for a value that is not a finite number > 0.
    """

    safe_normal_speed_mps: float = 1.0
    safe_tilt_deg: float = 20.0
    on_slot_error_m: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v.positive(f.name, getattr(self, f.name))


@dataclass(frozen=True, slots=True)
class DroneEpisode:
    """One drone's outcome in one episode: a row of ``episodes.csv`` (units in the names).

    The touchdown values are ``None`` for a drone that did not land; ``failure`` is ``""``
    for none, a ``FAILURE_REASONS`` name or ``"timeout"``.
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


#: Columns of ``episodes.csv``, in order.
RECORD_FIELDS = tuple(f.name for f in fields(DroneEpisode))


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
    thresholds: Thresholds
    records: tuple[DroneEpisode, ...]
    summary: dict[str, Any]

    def values(self, metric: str) -> np.ndarray:
        """(n,) one touchdown quantity of :data:`STAT_METRICS` over the drones that landed."""
        if metric not in STAT_METRICS:
            raise KeyError(f"metric: expected one of {list(STAT_METRICS)}, got {metric!r}")
        return np.array([getattr(r, metric) for r in self.records if r.landed], dtype=np.float64)


@dataclass(frozen=True)
class _Outcomes:
    """Arrays of a run, E episodes by N drones."""

    touchdown: np.ndarray  # (E, N, N_TD)
    status: np.ndarray  # (E, N) int8
    failure: np.ndarray  # (E, N) int8 failure codes
    timeout: np.ndarray  # (E, N) bool: still flying at truncation
    episode_time: np.ndarray  # (E,) s


def _seed_value(seed: Any) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed: expected an integer >= 0, got {seed!r}")
    return int(seed)


def evaluate(
    policy: Policy | str,
    scenario: ScenarioConfig | str = "paper",
    episodes: int = 100,
    seed: int = 0,
    *,
    thresholds: Thresholds | None = None,
    batch_size: int = _DEFAULT_BATCH,
    workers: int | None = None,
    progress: bool = False,
) -> EvalResult:
    """Run ``episodes`` seeded episodes of ``scenario`` under ``policy`` and summarise them.

    Args:
        policy: a :class:`~baselines.policies.Policy` or a spec for
            :func:`~baselines.policies.resolve_policy` (``"lqri-paper"``...).
        scenario: a preset name or a :class:`ScenarioConfig`.
        episodes: number of episodes, >= 1; episode ``e`` has world seed ``seed + e``.
        seed: seed of episode 0, >= 0.
        thresholds: safe and on-slot thresholds; default :class:`Thresholds()`.
        batch_size: largest number of worlds simulated together, >= 1 (memory grows with it;
            results do not depend on it).
        workers: threads stepping batches at once for a policy that needs no observations
            (the LQR-I); default :func:`available_cpus`. Episodes are then split into at least
            ``workers`` batches. Results do not depend on it.
        progress: show a progress bar (tqdm, on stderr), in control steps.

    Returns:
        The per-drone records and the summary entry.

    Raises:
        ValueError: for a bad spec, episode count, seed, batch size or worker count
            (``ConfigError`` is one), or a policy returning actions of the wrong shape or non-finite.
        TypeError: if ``policy`` is neither a :class:`Policy` nor a string.
    """
    pol = resolve_policy(policy) if isinstance(policy, str) else policy
    if not isinstance(pol, Policy):
        raise TypeError(f"policy: expected a Policy or a spec string, got {type(pol).__name__}")
    config = make_scenario(scenario)
    episodes = v.positive_int("episodes", episodes)
    seed = _seed_value(seed)
    batch_size = v.positive_int("batch_size", batch_size)
    workers = available_cpus() if workers is None else v.positive_int("workers", workers)
    thr = Thresholds() if thresholds is None else thresholds
    started = time.perf_counter()
    outcomes = _run(pol, config, episodes, seed, batch_size, workers, progress)
    wall = time.perf_counter() - started
    n_drones = config.formation.n_drones
    records = _records(pol.name, config, seed, outcomes, thr)
    summary = summarise(
        touchdown=outcomes.touchdown,
        status=outcomes.status,
        failure_names=_failure_names(outcomes),
        episode_time=outcomes.episode_time,
        thresholds=thr,
    )
    entry: dict[str, Any] = {
        "policy": pol.name,
        "scenario": config.name,
        "episodes": episodes,
        "seed": seed,
        "n_drone_episodes": episodes * n_drones,
        "policy_info": pol.describe(),
        "thresholds": asdict(thr),
        **summary,
        "wall_time_s": wall,
    }
    return EvalResult(pol.name, config.name, episodes, seed, thr, records, entry)


# ----------------------------------------------------------------- simulation
def available_cpus() -> int:
    """CPUs this process may run on (its affinity where the OS reports it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - macOS and Windows have no affinity call
        return max(1, os.cpu_count() or 1)


def _run(
    policy: Policy, config: ScenarioConfig, episodes: int, seed: int, batch_size: int, workers: int, progress: bool
) -> _Outcomes:
    # Observation-free policies (the LQR-I) spend their time in the compiled step, which
    # releases the GIL: their batches run in threads. Other policies share one model (and
    # perhaps per-episode state), so their batches run one after the other.
    threads = workers if not policy.needs_observations else 1
    size = min(batch_size, -(-episodes // threads))  # enough batches to keep every thread busy
    starts = range(0, episodes, size)
    max_steps = config.max_steps
    desc = f"{policy.name} / {config.name}"
    with tqdm(total=len(starts) * max_steps, desc=desc, unit="step", disable=not progress, leave=False) as bar:

        def batch(start: int) -> _Outcomes:
            seeds = seed + start + np.arange(min(size, episodes - start), dtype=np.int64)
            return _run_batch(policy, config, seeds, bar)

        if threads == 1 or len(starts) == 1:
            parts = [batch(start) for start in starts]
        else:
            with ThreadPoolExecutor(max_workers=threads, thread_name_prefix="swarm-eval") as pool:
                parts = list(pool.map(batch, starts))
    return _Outcomes(*(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(_Outcomes)))


def _run_batch(policy: Policy, config: ScenarioConfig, seeds: np.ndarray, bar: tqdm) -> _Outcomes:
    w = len(seeds)
    task = LandingTask(config, w, action_mode=policy.action_mode, baseline=policy.baseline, actions=policy.actions)
    sim = task.sim
    task.reset(seeds=seeds)
    policy.reset(w)
    mode, repeat = policy.action_mode, int(policy.action_repeat)
    thrust_max = float(sim.u_max[0])
    blank = None if policy.needs_observations else np.zeros((w, sim.n_drones, OBS_DIM), dtype=np.float32)
    expected = (w, sim.n_drones, 4)
    residual: np.ndarray | None = None
    setpoint: np.ndarray | None = None
    direct = False
    steps = 0
    while True:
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
            if mode != "direct" and not action.any():
                # a zero residual or set-point offset is the LQR-I alone: skip the mapping
                residual, setpoint, direct = None, None, False
            else:
                a = np.clip(action.astype(np.float32, copy=False), -1.0, 1.0)
                residual, setpoint, direct = to_simulator_inputs(mode, a, task.actions, thrust_max)
        sim.step(residual, setpoint, direct=direct, active=running)
        steps += 1
        bar.update()
    bar.update(config.max_steps - steps)
    return _Outcomes(
        touchdown=sim.touchdown.copy(),
        status=sim.status.copy(),
        failure=sim.failure.copy(),
        timeout=(sim.status == FLYING) & sim.truncated[:, None],
        episode_time=sim.time.copy(),
    )


def _failure_names(out: _Outcomes) -> np.ndarray:
    """(E, N) object array of failure names, ``""`` for none."""
    names = np.array(FAILURE_REASONS, dtype=object)[out.failure]
    names[(out.failure == 0) & out.timeout] = "timeout"
    return names


def _records(
    policy: str, config: ScenarioConfig, seed: int, out: _Outcomes, thr: Thresholds
) -> tuple[DroneEpisode, ...]:
    fm = config.formation
    parents = fm.parent_array
    levels = fm.levels
    ids = [f"drone_{i}" for i in range(fm.n_drones)]
    roles = ["leader" if p < 0 else "follower" for p in parents]
    safe, on_slot = _safe_and_on_slot(out.touchdown, out.status, thr)
    names = _failure_names(out)
    landed = out.status == LANDED
    td = out.touchdown.tolist()
    records = []
    for e in range(landed.shape[0]):
        for i in range(landed.shape[1]):
            ok = bool(landed[e, i])
            td_row: list[float | None] = td[e][i] if ok else [None] * kernel.N_TD
            records.append(
                DroneEpisode(
                    policy=policy,
                    scenario=config.name,
                    episode=e,
                    seed=seed + e,
                    drone=ids[i],
                    role=roles[i],
                    level=int(levels[i]),
                    landed=ok,
                    safe=bool(safe[e, i]),
                    on_slot=bool(on_slot[e, i]),
                    touchdown_time_s=td_row[kernel.TD_TIME],
                    landing_error_m=td_row[kernel.TD_ERROR],
                    normal_speed_mps=td_row[kernel.TD_NORMAL],
                    tangential_speed_mps=td_row[kernel.TD_TANGENTIAL],
                    impact_energy_j=td_row[kernel.TD_ENERGY],
                    tilt_deg=td_row[kernel.TD_TILT],
                    deck_x=td_row[kernel.TD_DECK_X],
                    deck_y=td_row[kernel.TD_DECK_Y],
                    failure=str(names[e, i]),
                )
            )
    return tuple(records)


# -------------------------------------------------------------------- summary
def _safe_and_on_slot(touchdown: np.ndarray, status: np.ndarray, thr: Thresholds) -> tuple[np.ndarray, np.ndarray]:
    landed = status == LANDED
    with np.errstate(invalid="ignore"):
        safe = (
            landed
            & (touchdown[..., kernel.TD_NORMAL] <= thr.safe_normal_speed_mps)
            & (touchdown[..., kernel.TD_TILT] <= thr.safe_tilt_deg)
        )
        on_slot = landed & (touchdown[..., kernel.TD_ERROR] <= thr.on_slot_error_m)
    return safe, on_slot


def wilson_interval(successes: int, trials: int, z: float = _Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (default 95 %).

    Args:
        successes: number of successes, 0 <= successes <= trials.
        trials: number of trials, >= 1.
        z: standard-normal quantile of the confidence level.

    Returns:
        ``(low, high)``, within [0, 1].
    """
    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(f"wilson_interval: expected 0 <= successes <= trials, trials >= 1; got {successes}, {trials}")
    p = successes / trials
    z2n = z * z / trials
    centre = (p + z2n / 2) / (1 + z2n)
    half = z * math.sqrt(p * (1 - p) / trials + z2n / (4 * trials)) / (1 + z2n)
    # the bounds at 0 and n successes are exactly 0 and 1; rounding would leave them a hair inside
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high


def _bootstrap_mean_ci(values: np.ndarray, mask: np.ndarray) -> list[float]:
    """95 % percentile interval of the mean of ``values[mask]``, resampling whole episodes (rows)."""
    sums = np.where(mask, values, 0.0).sum(axis=1)
    counts = mask.sum(axis=1).astype(np.float64)
    n_ep = len(sums)
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    means = np.empty(BOOTSTRAP_RESAMPLES)
    chunk = max(1, 2_000_000 // n_ep)  # bound the (resamples, episodes) index array
    for lo in range(0, BOOTSTRAP_RESAMPLES, chunk):
        hi = min(BOOTSTRAP_RESAMPLES, lo + chunk)
        idx = rng.integers(0, n_ep, size=(hi - lo, n_ep))
        c = counts[idx].sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            means[lo:hi] = np.where(c > 0, sums[idx].sum(axis=1) / c, np.nan)
    lo_q, hi_q = np.nanpercentile(means, [2.5, 97.5])
    return [float(lo_q), float(hi_q)]


def _stats(values: np.ndarray, mask: np.ndarray) -> dict[str, Any]:
    x = values[mask]
    if x.size == 0:
        return {"n": 0, "mean": None, "std": None, "p95": None, "mean_ci95": None}
    return {
        "n": int(x.size),
        "mean": float(np.mean(x)),
        "std": float(np.std(x, ddof=1)) if x.size > 1 else 0.0,
        "p95": float(np.percentile(x, 95)),
        "mean_ci95": _bootstrap_mean_ci(values, mask),
    }


def summarise(
    *,
    touchdown: np.ndarray,
    status: np.ndarray,
    failure_names: np.ndarray,
    episode_time: np.ndarray,
    thresholds: Thresholds,
) -> dict[str, Any]:
    """The metric part of a summary entry (see the module docstring).

    Args:
        touchdown: (E, N, 8) touchdown records (``kernel.TD_*`` columns), NaN where none.
        status: (E, N) drone status at the end (1 landed).
        failure_names: (E, N) failure names, ``""`` for none.
        episode_time: (E,) simulated time at each episode's end, s.
        thresholds: the safe and on-slot thresholds.

    Returns:
        ``{"landed_rate", "landed_rate_ci95", "safe_touchdown_rate", ..., "<metric>": {"n",
        "mean", "std", "p95", "mean_ci95"}, ..., "failures": {name: count}, "mean_episode_time_s"}``.
    """
    landed = status == LANDED
    safe, on_slot = _safe_and_on_slot(touchdown, status, thresholds)
    total = int(landed.size)
    out: dict[str, Any] = {}
    for key, hits in zip(RATE_METRICS, (landed, safe, on_slot), strict=True):
        k = int(hits.sum())
        out[key] = k / total
        out[f"{key}_ci95"] = list(wilson_interval(k, total))
    for key, col in STAT_METRICS.items():
        out[key] = _stats(touchdown[..., col], landed)
    names = failure_names.reshape(-1).tolist()
    out["failures"] = {name: names.count(name) for name in FAILURE_NAMES}
    out["mean_episode_time_s"] = float(np.mean(episode_time))
    return out


# ---------------------------------------------------------------------- output
def write_summary_json(path: str | Path, results: Sequence[EvalResult]) -> Path:
    """Write ``{"entries": [summary, ...]}`` to ``path`` atomically, one entry per result."""
    return write_json_atomic(path, {"entries": [r.summary for r in results]})


def _csv_cell(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return value


def write_episodes_csv(path: str | Path, results: Sequence[EvalResult]) -> Path:
    """Write every record of ``results`` as CSV (header :data:`RECORD_FIELDS`; empty cell for none; true/false)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(RECORD_FIELDS)
    for result in results:
        for rec in result.records:
            writer.writerow([_csv_cell(getattr(rec, name)) for name in RECORD_FIELDS])
    return write_text_atomic(path, buffer.getvalue())


def write_outputs(out_dir: str | Path, results: Sequence[EvalResult], *, figures: bool = True) -> list[Path]:
    """Write ``summary.json``, ``episodes.csv`` and (with ``figures``) the two figures into ``out_dir``.

    The directory is created if missing; each file is replaced atomically.

    Returns:
        The paths written, in :data:`EVAL_FILES` order.
    """
    directory = Path(out_dir)
    directory.mkdir(parents=True, exist_ok=True)
    written = [write_summary_json(directory / "summary.json", results)]
    written.append(write_episodes_csv(directory / "episodes.csv", results))
    if figures:
        from baselines.eval_figures import save_eval_figures

        written += save_eval_figures(results, directory)
    return written


# ----------------------------------------------------------------------- table
def _fmt(value: float | None, spec: str) -> str:
    if value is None:
        return "-"
    text = format(value, spec)
    return text[1:] if text.startswith("-") and float(text) == 0.0 else text


def _rate_cell(entry: dict[str, Any], key: str) -> str:
    lo, hi = entry[f"{key}_ci95"]
    return f"{entry[key]:.3f} [{lo:.3f}, {hi:.3f}]"


def _stat_cell(entry: dict[str, Any], key: str, part: str, spec: str) -> str:
    stats = entry[key]
    if part != "mean" or stats["mean"] is None:
        return _fmt(stats[part], spec)
    lo, hi = stats["mean_ci95"]
    return f"{_fmt(stats['mean'], spec)} [{_fmt(lo, spec)}, {_fmt(hi, spec)}]"


def _failure_cell(entry: dict[str, Any]) -> str:
    parts = [f"{name} {count}" for name, count in entry["failures"].items() if count]
    return ", ".join(parts) if parts else "none"


_ROWS: tuple[tuple[str, Any], ...] = (
    ("landed rate", lambda e: _rate_cell(e, "landed_rate")),
    ("safe touchdown rate", lambda e: _rate_cell(e, "safe_touchdown_rate")),
    ("on-slot rate", lambda e: _rate_cell(e, "on_slot_rate")),
    ("landing error mean [m]", lambda e: _stat_cell(e, "landing_error_m", "mean", ".3f")),
    ("landing error p95 [m]", lambda e: _stat_cell(e, "landing_error_m", "p95", ".3f")),
    ("impact energy mean [J]", lambda e: _stat_cell(e, "impact_energy_j", "mean", ".4f")),
    ("impact energy p95 [J]", lambda e: _stat_cell(e, "impact_energy_j", "p95", ".4f")),
    ("normal speed mean [m/s]", lambda e: _stat_cell(e, "normal_speed_mps", "mean", ".3f")),
    ("normal speed p95 [m/s]", lambda e: _stat_cell(e, "normal_speed_mps", "p95", ".3f")),
    ("tilt p95 [deg]", lambda e: _stat_cell(e, "tilt_deg", "p95", ".2f")),
    ("touchdown time mean [s]", lambda e: _stat_cell(e, "touchdown_time_s", "mean", ".2f")),
    ("episode time mean [s]", lambda e: _fmt(e["mean_episode_time_s"], ".2f")),
    ("failures (drone-episodes)", _failure_cell),
    ("wall time [s]", lambda e: _fmt(e["wall_time_s"], ".2f")),
)


def format_comparison(results: Sequence[EvalResult]) -> str:
    """Side-by-side tables, one per scenario: a column per policy, a row per metric.

    Rates show ``value [95 % Wilson interval]`` and means ``value [95 % bootstrap interval]``.
    """
    blocks = []
    scenarios = list(dict.fromkeys(r.scenario for r in results))
    for scenario in scenarios:
        entries = [r.summary for r in results if r.scenario == scenario]
        first = entries[0]
        title = (
            f"scenario {scenario}: {first['episodes']} episodes x {first['n_drone_episodes'] // first['episodes']} "
            f"drones, seeds {first['seed']}..{first['seed'] + first['episodes'] - 1}"
        )
        rows = [["metric", *(e["policy"] for e in entries)]]
        rows += [[label, *(cell(e) for e in entries)] for label, cell in _ROWS]
        widths = [max(len(row[c]) for row in rows) for c in range(len(rows[0]))]
        lines = [title]
        for k, row in enumerate(rows):
            cells = [row[0].ljust(widths[0])] + [cell.rjust(w) for cell, w in zip(row[1:], widths[1:], strict=True)]
            lines.append("  ".join(cells).rstrip())
            if k == 0:
                lines.append("-" * len(lines[-1]))
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)

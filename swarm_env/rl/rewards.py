"""Per-drone rewards: each term computed and reported separately, weighted by configuration.

``reward, terms = landing_rewards(...)``: ``terms`` is (n_worlds, n_drones, N_TERMS) with the
weighted value of each term, ``reward`` their sum; the env puts the terms, by name, into
``infos[agent]["reward_terms"]``. A drone earns rewards only on the steps it flies, including
the step it ends.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba as nb
import numpy as np

from swarm_env import _validate as v
from swarm_env.swarm import kernel

__all__ = ["REWARD_TERMS", "RewardConfig", "landing_rewards"]

REWARD_TERMS = ("approach", "impact_energy", "landing_error", "success", "failure", "control_effort")
N_TERMS = len(REWARD_TERMS)


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward terms (all >= 0; each term's sign is fixed).

    Attributes:
        approach: per step, ``-approach * min(d, approach_range) / approach_range`` with d the
            horizontal distance from the drone to its slot, m.
        approach_range: distance at which the approach penalty saturates, m.
        impact_energy: at touchdown, ``-impact_energy * E / energy_scale`` with E the impact
            energy 1/2 m |v_rel|^2, J.
        energy_scale: J.
        landing_error: at touchdown, ``-landing_error * e`` with e the distance to the slot, m.
        success: at a safe touchdown (normal speed <= ``safe_normal_speed``, tilt <=
            ``safe_tilt_deg``), ``+success``.
        failure: on failure (water, collision, tilt, arena, non-finite state), and for a drone
            still flying when its episode is truncated (a timeout: no landing is not a way
            out of the landing-error penalty), ``-failure``.
        control_effort: per step, ``-control_effort * mean(a^2)`` of the normalised action
            (zero for a zero residual).
        safe_normal_speed: m/s.
        safe_tilt_deg: deg.
    """

    approach: float = 0.002
    approach_range: float = 20.0
    impact_energy: float = 1.0
    energy_scale: float = 0.1
    landing_error: float = 1.0
    success: float = 5.0
    failure: float = 10.0
    control_effort: float = 0.001
    safe_normal_speed: float = 1.0
    safe_tilt_deg: float = 20.0
    weights: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("approach", "impact_energy", "landing_error", "success", "failure", "control_effort"):
            v.non_negative(name, getattr(self, name))
        for name in ("approach_range", "energy_scale", "safe_normal_speed", "safe_tilt_deg"):
            v.positive(name, getattr(self, name))
        # the compiled reward pass reads the weights in this order
        order = (
            "approach", "approach_range", "impact_energy", "energy_scale", "landing_error", "success",
            "failure", "control_effort", "safe_normal_speed", "safe_tilt_deg",
        )  # fmt: skip
        object.__setattr__(self, "weights", np.array([getattr(self, k) for k in order], dtype=np.float64))


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _rewards_into(
    reward: np.ndarray, terms: np.ndarray, flying_before: np.ndarray, status: np.ndarray,
    touchdown: np.ndarray, slot_distance: np.ndarray, action: np.ndarray, truncating: np.ndarray, wt: np.ndarray,
) -> None:  # pragma: no cover - compiled  # fmt: skip
    n_worlds, n_drones = status.shape
    for w in range(n_worlds):
        for i in range(n_drones):
            for k in range(N_TERMS):
                terms[w, i, k] = 0.0
            reward[w, i] = 0.0
            if not flying_before[w, i]:
                continue
            t0 = -wt[0] * min(slot_distance[w, i], wt[1]) / wt[1]
            t1 = t2 = t3 = t4 = 0.0
            if status[w, i] == kernel.LANDED:
                t1 = -wt[2] * touchdown[w, i, kernel.TD_ENERGY] / wt[3]
                t2 = -wt[4] * touchdown[w, i, kernel.TD_ERROR]
                if touchdown[w, i, kernel.TD_NORMAL] <= wt[8] and touchdown[w, i, kernel.TD_TILT] <= wt[9]:
                    t3 = wt[5]
            elif status[w, i] == kernel.FAILED or truncating[w]:
                t4 = -wt[6]
            a2 = 0.0
            for c in range(4):
                a2 += action[w, i, c] * action[w, i, c]
            t5 = -wt[7] * a2 / 4.0
            vals = (t0, t1, t2, t3, t4, t5)
            total = 0.0
            for k in range(N_TERMS):
                val = vals[k] if math.isfinite(vals[k]) else 0.0
                terms[w, i, k] = val
                total += val
            reward[w, i] = total


def landing_rewards(
    config: RewardConfig,
    *,
    flying_before: np.ndarray,
    status: np.ndarray,
    touchdown: np.ndarray,
    horizontal_slot_distance: np.ndarray,
    action: np.ndarray,
    truncating: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Rewards of one control step.

    Args:
        config: the weights.
        flying_before: (W, N) bool, drones flying at the start of the step.
        status: (W, N) status after the step (``kernel.FLYING``, ``LANDED``, ``FAILED``).
        touchdown: (W, N, 8) touchdown records (NaN until touchdown).
        horizontal_slot_distance: (W, N) horizontal distance to the slot after the step, m.
        action: (W, N, 4) float32 normalised actions of the step.
        truncating: (W,) bool, worlds whose episode is truncated after this step (their
            drones still flying get the failure penalty); default none.

    Returns:
        ``(reward, terms)``: (W, N) float32 and (W, N, N_TERMS) float32, zero for drones
        that were not flying; a non-finite term counts as 0.
    """
    reward = np.empty(status.shape, dtype=np.float32)
    terms = np.empty((*status.shape, N_TERMS), dtype=np.float32)
    _rewards_into(
        reward, terms, flying_before, status, touchdown, horizontal_slot_distance,
        np.asarray(action, dtype=np.float32),
        np.zeros(status.shape[0], dtype=bool) if truncating is None else np.asarray(truncating, dtype=bool),
        config.weights,
    )  # fmt: skip
    return reward, terms

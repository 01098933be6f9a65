"""The AEC version of the PettingZoo env, checking each action when it is given.

PettingZoo's :func:`~pettingzoo.utils.parallel_to_aec` stores each agent's action unchecked
until the last agent of the cycle has acted, so a malformed action for one drone fails on
another drone's step, and every retry fails until ``reset()``. :func:`aec_env` wraps the
parallel env the same way (with PettingZoo's order enforcing), but checks the action in
``step()`` of the agent that gives it: a rejected action raises there, is not stored, and the
same agent may step again with a good one.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec_wrapper
from pettingzoo.utils.wrappers import OrderEnforcingWrapper

from swarm_env.rl.actions import N_ACTIONS

__all__ = ["CheckedParallelToAEC", "aec_env", "check_action"]


def check_action(agent: str, action: Any, n_actions: int = N_ACTIONS) -> np.ndarray:
    """``action`` as a (n_actions,) float32 array, if it is that many finite numbers (4; 5 with recovery on).

    Raises:
        ValueError: naming the agent, for anything else (strings, wrong shapes, NaN, inf).
    """
    try:
        raw = np.asarray(action)
    except (TypeError, ValueError) as exc:  # pragma: no cover - ragged nested sequences
        raise ValueError(f"action for {agent}: expected {n_actions} numbers, got {action!r}") from exc
    if raw.dtype.kind not in "biuf":
        raise ValueError(f"action for {agent}: expected {n_actions} numbers, got {action!r}")
    arr = raw.astype(np.float32)
    if arr.shape != (n_actions,):
        raise ValueError(f"action for {agent}: expected shape ({n_actions},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"action for {agent}: expected finite values, got {raw.tolist()}")
    return arr


class CheckedParallelToAEC(parallel_to_aec_wrapper):
    """PettingZoo's parallel-to-AEC conversion, with each action checked by :func:`check_action` when given."""

    def step(self, action: Any) -> None:
        """Act for the selected agent (``None`` for one that has ended, PettingZoo's dead step)."""
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            if action is not None:
                raise ValueError(f"action for {agent}: expected None, as {agent} has ended, got {action!r}")
        else:
            n = self.env.action_space(agent).shape[0]
            try:
                four = np.shape(action) == (N_ACTIONS,)
            except ValueError:  # ragged: check_action names it
                four = False
            # with the recovery's five components, four are accepted (no wave-off request; the env pads them)
            action = check_action(agent, action, N_ACTIONS if n > N_ACTIONS and four else n)
        super().step(action)


def aec_env(parallel: ParallelEnv) -> AECEnv:
    """The AEC env of a parallel env: :class:`CheckedParallelToAEC` under PettingZoo's order enforcing."""
    return OrderEnforcingWrapper(CheckedParallelToAEC(parallel))

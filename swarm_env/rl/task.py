"""The landing task over many worlds: simulator + action mapping + observations + rewards.

:class:`LandingTask` is the one RL core. The PettingZoo env is a dict-shaped view of one
world of it; the Stable-Baselines3 vector env is a flat view of all its drones.
"""

from __future__ import annotations

import numpy as np

from swarm_env import _validate as v
from swarm_env.rl.actions import ACTION_MODES, ActionConfig, to_simulator_inputs
from swarm_env.rl.observations import OBS_DIM, observation_scales, observe_into, observe_into_parallel
from swarm_env.rl.rewards import RewardConfig, landing_rewards
from swarm_env.swarm.lqri import LAWS
from swarm_env.swarm.scenario import ScenarioConfig
from swarm_env.swarm.simulator import FLYING, SwarmSimulator

__all__ = ["LandingTask"]


class LandingTask:
    """Batched landing task: normalised actions in, observations, rewards and their terms out.

    Args:
        scenario: a :class:`ScenarioConfig` or preset name.
        n_worlds: number of worlds.
        action_mode: ``"residual"``, ``"setpoint"`` or ``"direct"`` (see :mod:`swarm_env.rl.actions`).
        baseline: the LQR-I law under the residual modes, ``"paper"`` or ``"tracking"``.
        rewards: reward weights.
        actions: action scales.
        parallel: spread the worlds over numba's threads in the simulator step and the
            observations (identical results; see :class:`SwarmSimulator`).
    """

    def __init__(
        self,
        scenario: ScenarioConfig | str = "paper",
        n_worlds: int = 1,
        *,
        action_mode: str = "residual",
        baseline: str = "paper",
        rewards: RewardConfig | None = None,
        actions: ActionConfig | None = None,
        parallel: bool = False,
    ) -> None:
        self.action_mode = v.one_of("action_mode", action_mode, ACTION_MODES)
        self.baseline = v.one_of("baseline", baseline, LAWS)
        self.rewards = RewardConfig() if rewards is None else rewards
        self.actions = ActionConfig() if actions is None else actions
        self.sim = SwarmSimulator(scenario, n_worlds, law=baseline, parallel=parallel)
        self.parallel = bool(parallel)
        self._observe_kernel = observe_into_parallel if parallel else observe_into
        self.scenario = self.sim.scenario
        self.n_worlds, self.n_drones = self.sim.n_worlds, self.sim.n_drones
        self._inv_scale = observation_scales()
        self._levels = self.sim.levels.astype(np.float64)
        self._thrust_max = float(self.sim.u_max[0])
        self.slot_distance = np.zeros((self.n_worlds, self.n_drones))
        self._scratch = np.empty((self.n_worlds, self.n_drones, OBS_DIM), dtype=np.float32)

    def observe(
        self, worlds: np.ndarray | None = None, out: np.ndarray | None = None, *, features: bool = True
    ) -> np.ndarray:
        """Observations (W, N, OBS_DIM) float32; with ``worlds``, only those rows of ``out`` are filled.

        With ``features=False`` only :attr:`slot_distance` is updated (what the rewards need)
        and ``out`` is returned unfilled.
        """
        sim = self.sim
        if out is None:
            out = np.empty((self.n_worlds, self.n_drones, OBS_DIM), dtype=np.float32)
        idx = np.arange(self.n_worlds) if worlds is None else np.asarray(worlds, dtype=np.int64)
        self._observe_kernel(
            out, self.slot_distance, sim.state, sim.deck, sim.altitude_filter, sim.time, sim.baseline_command,
            sim.parents, sim.offsets, sim.slots, self._levels,
            sim.u_trim[0], self.scenario.formation.landing_command_time, self._inv_scale, idx, features,
        )  # fmt: skip
        return out

    def reset(self, seeds: np.ndarray | int | None = None, worlds: np.ndarray | None = None) -> np.ndarray:
        """Reset worlds (all by default); returns their fresh observations, (len(worlds), N, OBS_DIM)."""
        self.sim.reset(seeds=seeds, worlds=worlds)
        idx = self.sim.world_indices(worlds)
        return self.observe(worlds=idx)[idx]

    def step(
        self,
        action: np.ndarray,
        active: np.ndarray | None = None,
        truncating: np.ndarray | None = None,
        *,
        observe: bool = True,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Advance one control step.

        Args:
            action: (W, N, 4) normalised actions; values are clipped to [-1, 1] (non-finite
                values must be rejected by the caller).
            active: (W,) bool, worlds to advance; default all.
            truncating: (W,) bool, worlds whose episode ends by truncation after this step
                (drones still flying there get the failure penalty).
            observe: compute the observations; ``False`` for the inner steps of a held
                action, where only the rewards are needed (``obs`` is then uninitialised).

        Returns:
            ``(obs, reward, terms, flying_before)``: observations (W, N, OBS_DIM) float32,
            rewards (W, N) float32, reward terms (W, N, N_TERMS) float32, and which drones
            were flying at the start of the step (the drones the step's rewards belong to).
        """
        a = np.clip(action, -1.0, 1.0)
        flying_before = self.sim.status == FLYING
        if active is not None:
            flying_before &= np.asarray(active, dtype=bool)[:, None]
        residual, setpoint, direct = to_simulator_inputs(self.action_mode, a, self.actions, self._thrust_max)
        self.sim.step(residual, setpoint, direct=direct, active=active)
        obs = self.observe() if observe else self.observe(out=self._scratch, features=False)
        reward, terms = landing_rewards(
            self.rewards,
            flying_before=flying_before,
            status=self.sim.status,
            touchdown=self.sim.touchdown,
            horizontal_slot_distance=self.slot_distance,
            action=a,
            truncating=truncating,
        )
        return obs, reward, terms, flying_before

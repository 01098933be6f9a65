"""The observation, action and global-state spaces: built here only, one definition for every interface.

The PettingZoo env, the SB3 vector env, the RLlib wrapper and the policies all take their
spaces from these functions, so that a policy trained on one runs on the others.
"""

from __future__ import annotations

import gymnasium
import numpy as np

from swarm_env.physics.deck import DECK_POSE_NAMES, N_POSE
from swarm_env.physics.quadrotor import N_STATES
from swarm_env.rl.actions import N_ACTIONS, N_RECOVERY_ACTIONS
from swarm_env.rl.observations import OBS_DIM, OBS_LIMIT, RECOVERY_OBS_DIM

__all__ = ["DECK_STATE_SCALES", "action_space", "deck_state_scales", "observation_space", "state_dim", "state_space"]

#: The scale of each deck-pose value in the global state (the value is ``pose / scale``).
DECK_STATE_SCALES = {
    "x": 50.0, "y": 50.0, "z": 10.0, "vx": 2.0, "vy": 2.0, "vz": 2.0, "roll": 0.1, "pitch": 0.1,
    "roll_rate": 0.1, "pitch_rate": 0.1, "cos_roll": 1.0, "sin_roll": 1.0, "cos_pitch": 1.0, "sin_pitch": 1.0,
    "cos_heading": 1.0, "sin_heading": 1.0,
}  # fmt: skip


def observation_space(recovery: bool = False) -> gymnasium.spaces.Box:
    """``Box(-10, 10, (37,), float32)``: one drone's observation (``swarm_env.rl.observations``); with
    ``recovery`` (the scenario's recovery procedure on) the recovery features follow: ``(58,)``."""
    n = OBS_DIM + (RECOVERY_OBS_DIM if recovery else 0)
    return gymnasium.spaces.Box(-OBS_LIMIT, OBS_LIMIT, (n,), np.float32)


def action_space(recovery: bool = False) -> gymnasium.spaces.Box:
    """``Box(-1, 1, (4,), float32)``: one drone's normalised action (``swarm_env.rl.actions``); with
    ``recovery``, a fifth component requests a wave-off when > 0: ``(5,)``."""
    return gymnasium.spaces.Box(-1.0, 1.0, (N_RECOVERY_ACTIONS if recovery else N_ACTIONS,), np.float32)


def state_dim(n_drones: int) -> int:
    """Length of the global state: every drone's 12 states, every status, the deck pose and the time."""
    return n_drones * N_STATES + n_drones + N_POSE + 1


def state_space(n_drones: int) -> gymnasium.spaces.Box:
    """The global state's Box (see ``SwarmLandingEnv.state``)."""
    return gymnasium.spaces.Box(-OBS_LIMIT, OBS_LIMIT, (state_dim(n_drones),), np.float32)


def deck_state_scales() -> np.ndarray:
    """(N_POSE,) the scales of :data:`DECK_STATE_SCALES` in ``DECK_POSE_NAMES`` order."""
    return np.array([DECK_STATE_SCALES[name] for name in DECK_POSE_NAMES])

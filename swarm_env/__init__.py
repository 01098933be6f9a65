"""swarm-landing: a ten-drone leader-follower swarm soft-landing on a moving, oscillating deck.

``swarm_env.parallel_env()`` is the PettingZoo parallel environment, ``swarm_env.env()`` its
AEC version and ``swarm_env.raw_env`` the class. The layers below it:
:mod:`swarm_env.physics` (quadcopter model, deck), :mod:`swarm_env.swarm` (formation,
LQR-I, contact, batched simulator) and :mod:`swarm_env.rl` (observations, rewards, actions).
"""

from swarm_env.env import SwarmLandingEnv, env, parallel_env, raw_env
from swarm_env.errors import ConfigError
from swarm_env.swarm.scenario import make_scenario, scenario_names
from swarm_env.swarm.simulator import SwarmSimulator

__all__ = [
    "ConfigError",
    "SwarmLandingEnv",
    "SwarmSimulator",
    "env",
    "make_scenario",
    "parallel_env",
    "raw_env",
    "scenario_names",
]
__version__ = "0.1.0"

"""Action modes: how a normalised action in [-1, 1]^4 becomes simulator input.

* ``residual``: added to the drone's LQR-I command ``(T, Mx, My, Mz)``, scaled by
  :attr:`ActionScales.residual` (N, N m, N m, N m).
* ``setpoint``: offsets ``(dx, dy, dz, dpsi)`` added to the reference the drone's LQR-I
  tracks, scaled by :attr:`ActionScales.setpoint` (m, m, m, rad).
* ``direct``: the input itself, no LQR-I underneath: ``T = (a0 + 1) / 2 * T_max`` and
  ``M = a[1:] * direct_torque``, with ``T_max`` the scenario's thrust limit when limits are on,
  else :attr:`ActionScales.direct_thrust_max`.

The thrust scales are derived from the quadcopter (:meth:`ActionConfig.scales`): a quarter of
the hover thrust for the residual (1.962 N for Table I's 0.8 kg), twice the hover thrust for
the direct mode's full thrust, so that they follow ``QuadParams.mass``. In both residual modes
a zero action gives the LQR-I baseline exactly.

With the scenario's recovery procedure on, an action has a fifth component (:data:`WAVEOFF_INDEX`):
a value > 0 asks the recovery manager to wave the drone off at its next decision (0.1 s), which it
does if the drone is descending above the commit height (:meth:`SwarmSimulator.request_waveoff
<swarm_env.swarm.simulator.SwarmSimulator.request_waveoff>`); <= 0 asks nothing. The first four
components mean what they mean without recovery, in every phase.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from swarm_env import validation as v
from swarm_env.errors import ConfigError
from swarm_env.physics.params import QuadParams
from swarm_env.physics.quadrotor import N_CONTROLS

__all__ = [
    "ACTION_MODES", "N_ACTIONS", "N_RECOVERY_ACTIONS", "WAVEOFF_INDEX", "ActionConfig", "ActionMode", "ActionScales",
    "split_waveoff", "to_simulator_inputs",
]  # fmt: skip

#: Components of an action: one per simulator input channel.
N_ACTIONS = N_CONTROLS
#: Components of an action with the recovery procedure on: the four, then the wave-off request.
N_RECOVERY_ACTIONS = N_ACTIONS + 1
#: The wave-off request's index in a recovery action.
WAVEOFF_INDEX = N_ACTIONS


def split_waveoff(action: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A recovery action (..., 5) as its four control components (..., 4) and the wave-off requests (...) bool."""
    a = np.asarray(action)
    return a[..., :N_ACTIONS], a[..., WAVEOFF_INDEX] > 0.0


class ActionMode(enum.StrEnum):
    """What an action means (see the module docstring)."""

    RESIDUAL = "residual"
    SETPOINT = "setpoint"
    DIRECT = "direct"


ACTION_MODES = tuple(mode.value for mode in ActionMode)


class ActionScales(NamedTuple):
    """The resolved scales of the three modes, in SI units.

    Attributes:
        residual: (4,) full-scale residual (T in N, Mx, My, Mz in N m).
        setpoint: (4,) full-scale reference offset (x, y, z in m, yaw in rad).
        direct_thrust_max: full thrust of the direct mode when the scenario has no thrust limit, N.
        direct_torque: (3,) full-scale torques of the direct mode, N m.
    """

    residual: np.ndarray
    setpoint: np.ndarray
    direct_thrust_max: float
    direct_torque: np.ndarray


@dataclass(frozen=True)
class ActionConfig:
    """Scales of the three action modes.

    Attributes:
        residual_thrust_fraction: full-scale residual thrust as a fraction of the hover thrust m g.
        residual_torque: full-scale residual torques (Mx, My, Mz), N m.
        setpoint_scale: full-scale reference offset (x, y, z in m, yaw in rad).
        direct_thrust_fraction: full thrust of the direct mode as a multiple of m g, when the
            scenario has no thrust limit.
        direct_torque: full-scale torques of the direct mode, N m.
    """

    residual_thrust_fraction: float = 0.25
    residual_torque: tuple[float, float, float] = (0.02, 0.02, 0.01)
    setpoint_scale: tuple[float, float, float, float] = (5.0, 5.0, 2.0, 0.5)
    direct_thrust_fraction: float = 2.0
    direct_torque: tuple[float, float, float] = (0.05, 0.05, 0.02)

    def __post_init__(self) -> None:
        v.non_negative("residual_thrust_fraction", self.residual_thrust_fraction)
        v.positive("direct_thrust_fraction", self.direct_thrust_fraction)
        for name, n in (("residual_torque", 3), ("setpoint_scale", 4), ("direct_torque", 3)):
            arr = v.float_array(name, getattr(self, name), (n,))
            if np.any(arr < 0):
                raise ConfigError(f"{name}: expected values >= 0, got {arr.tolist()}")
            object.__setattr__(self, name, tuple(float(x) for x in arr))

    def scales(self, quad: QuadParams) -> ActionScales:
        """The scales in SI units for a quadcopter ``quad``."""
        hover = quad.hover_thrust
        return ActionScales(
            residual=np.array([self.residual_thrust_fraction * hover, *self.residual_torque]),
            setpoint=np.asarray(self.setpoint_scale, dtype=np.float64),
            direct_thrust_max=self.direct_thrust_fraction * hover,
            direct_torque=np.asarray(self.direct_torque, dtype=np.float64),
        )


def to_simulator_inputs(
    mode: ActionMode | str, action: np.ndarray, scales: ActionScales, thrust_max: float
) -> tuple[np.ndarray | None, np.ndarray | None, bool]:
    """Map normalised actions (W, N, 4), already clipped to [-1, 1], to ``(residual, setpoint, direct)``.

    Args:
        mode: an :class:`ActionMode`.
        action: (W, N, 4) float.
        scales: the resolved scales (:meth:`ActionConfig.scales`).
        thrust_max: the scenario's thrust limit, N (``inf`` when limits are off).
    """
    if mode == ActionMode.RESIDUAL:
        return action * scales.residual, None, False
    if mode == ActionMode.SETPOINT:
        return None, action * scales.setpoint, False
    t_max = thrust_max if math.isfinite(thrust_max) else scales.direct_thrust_max
    a = np.asarray(action, dtype=np.float64)  # float32 actions: map in float64, as the other modes do
    out = np.empty_like(a)
    out[..., 0] = (a[..., 0] + 1.0) * 0.5 * t_max
    out[..., 1:] = a[..., 1:] * scales.direct_torque
    return out, None, True

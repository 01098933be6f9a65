"""Action modes: how a normalised action in [-1, 1]^4 becomes simulator input.

* ``residual``: added to the drone's LQR-I command ``(T, Mx, My, Mz)``, scaled by
  :attr:`ActionConfig.residual_scale` (N, N m, N m, N m).
* ``setpoint``: offsets ``(dx, dy, dz, dpsi)`` added to the reference the drone's LQR-I
  tracks, scaled by :attr:`ActionConfig.setpoint_scale` (m, m, m, rad).
* ``direct``: the input itself, no LQR-I underneath: ``T = (a0 + 1) / 2 * T_max`` and
  ``M = a[1:] * direct_torque``, with ``T_max`` the scenario's thrust limit when limits are on,
  else :attr:`ActionConfig.direct_thrust_max`.

In both residual modes a zero action gives the LQR-I baseline exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_env import _validate as v
from swarm_env.errors import ConfigError

__all__ = ["ACTION_MODES", "ActionConfig", "to_simulator_inputs"]

ACTION_MODES = ("residual", "setpoint", "direct")


@dataclass(frozen=True)
class ActionConfig:
    """Scales of the three action modes.

    Attributes:
        residual_scale: full-scale residual (T in N, Mx, My, Mz in N m); default a quarter of
            the hover thrust 0.8 * 9.81 N and 0.02, 0.02, 0.01 N m.
        setpoint_scale: full-scale reference offset (x, y, z in m, yaw in rad).
        direct_thrust_max: full thrust of the direct mode when the scenario has no thrust
            limit, N (default 2 m g).
        direct_torque: full-scale torques of the direct mode, N m.
    """

    residual_scale: tuple[float, float, float, float] = (1.962, 0.02, 0.02, 0.01)
    setpoint_scale: tuple[float, float, float, float] = (5.0, 5.0, 2.0, 0.5)
    direct_thrust_max: float = 15.696
    direct_torque: tuple[float, float, float] = (0.05, 0.05, 0.02)

    def __post_init__(self) -> None:
        for name, n in (("residual_scale", 4), ("setpoint_scale", 4), ("direct_torque", 3)):
            arr = v.float_array(name, getattr(self, name), (n,))
            if np.any(arr < 0):
                raise ConfigError(f"{name}: expected values >= 0, got {arr.tolist()}")
        v.positive("direct_thrust_max", self.direct_thrust_max)


def to_simulator_inputs(
    mode: str, action: np.ndarray, config: ActionConfig, thrust_max: float
) -> tuple[np.ndarray | None, np.ndarray | None, bool]:
    """Map normalised actions (W, N, 4), already clipped to [-1, 1], to ``(residual, setpoint, direct)``.

    Args:
        mode: one of :data:`ACTION_MODES`.
        action: (W, N, 4) float.
        config: the scales.
        thrust_max: the scenario's thrust limit, N (``inf`` when limits are off).
    """
    if mode == "residual":
        return action * np.asarray(config.residual_scale), None, False
    if mode == "setpoint":
        return None, action * np.asarray(config.setpoint_scale), False
    t_max = thrust_max if np.isfinite(thrust_max) else config.direct_thrust_max
    out = np.empty_like(action, dtype=np.float64)
    out[..., 0] = (action[..., 0] + 1.0) * 0.5 * t_max
    out[..., 1:] = action[..., 1:] * np.asarray(config.direct_torque)
    return out, None, True

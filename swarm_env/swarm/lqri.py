"""LQR with integral action on the position error (paper section 4 and appendix), via python-control.

The augmented state is the 12 states of eq. (5) followed by the integrals of the x, y and z
position errors ``e = r - (x, y, z)``. The appendix weights put the continuous design's
rate-loop poles near -2e4 rad/s, which a 100 Hz digital controller cannot realise, so the
baseline is the discrete-time design: the augmented model discretised with a zero-order hold
at the control period, solved by :func:`control.dlqr` on ``Q dt`` and ``R dt``. Its slow
(position) modes match the continuous design.

Two laws use the gains ``u = u_trim + Ki xi - Kp (x - x_ref)``:

* ``paper``, eq. (13): ``x_ref = 0`` - the absolute state is fed back; the reference enters
  only through the integrators, which start so that the first command is hover.
* ``tracking``: ``x_ref`` is the reference state (reference position, reference velocity fed
  forward, level attitude); the integrators start at zero.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarm_env import validation as v
from swarm_env.errors import ConfigError
from swarm_env.physics.quadrotor import N_CONTROLS, N_STATES

__all__ = [
    "APPENDIX_Q_DIAGONAL",
    "LAWS",
    "ActuatorLimits",
    "LQRIConfig",
    "LQRIGains",
    "Law",
    "augmented_model",
    "bumpless_integrators",
    "continuous_lqri_gains",
    "lqri_gains",
    "q_diagonal_weights",
]

#: The appendix's Q: 12 states (eq. 5 order), then the integrators of x, y, z.
APPENDIX_Q_DIAGONAL = (
    0.0885, 4.6064e-04, 6000.0, 1080.0, 1080.0, 1080.0, 180.0, 180.0, 180.0,
    0.0147, 7.6773e-05, 1000.0, 0.4423, 0.0023, 30000.0,
)  # fmt: skip


class Law(enum.StrEnum):
    """The LQR-I law: ``paper`` (eq. 13, absolute state) or ``tracking`` (error to the reference state)."""

    PAPER = "paper"
    TRACKING = "tracking"


#: The law names, in :class:`Law` order (the kernel's law code is the index).
LAWS = tuple(law.value for law in Law)
N_AUGMENTED = N_STATES + 3
#: Rows of the output matrix that pick x, y, z out of the state.
POSITION_ROWS = (9, 10, 11)


@dataclass(frozen=True)
class ActuatorLimits:
    """Bounds on the applied input; ``inf`` disables a bound.

    Attributes:
        thrust_max: upper thrust bound T_max, N (the lower bound is 0 whenever limits are on).
        torque_max: symmetric bounds on (Mx, My, Mz), N m.
        enabled: apply the bounds (and the integrators' anti-windup).
    """

    thrust_max: float = float("inf")
    torque_max: tuple[float, float, float] = (float("inf"),) * 3
    enabled: bool = False

    def __post_init__(self) -> None:
        if not self.thrust_max > 0:
            raise ConfigError(f"thrust_max: expected a value > 0, got {self.thrust_max!r}")
        torque = np.asarray(self.torque_max, dtype=np.float64)
        if torque.shape != (3,) or not np.all(torque > 0):
            raise ConfigError(f"torque_max: expected 3 values > 0, got {self.torque_max!r}")

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(u_min, u_max)``, each (4,); infinite where disabled."""
        if not self.enabled:
            return np.full(4, -np.inf), np.full(4, np.inf)
        torque = np.asarray(self.torque_max, dtype=np.float64)
        return np.concatenate([[0.0], -torque]), np.concatenate([[self.thrust_max], torque])


def q_diagonal_weights(name: str, value: Any) -> tuple[float, ...]:
    """``value`` checked as the 15 diagonal weights of Q (finite, >= 0), as a tuple of floats.

    Raises:
        ConfigError: naming ``name``, for another shape or a negative or non-finite weight.
    """
    q = v.float_array(name, value, (N_AUGMENTED,))
    if np.any(q < 0):
        raise ConfigError(f"{name}: expected values >= 0, got {q.tolist()}")
    return tuple(float(x) for x in q)


@dataclass(frozen=True)
class LQRIConfig:
    """The LQR-I design and law.

    Attributes:
        law: ``"paper"`` (eq. 13, absolute state) or ``"tracking"`` (error to the reference state).
        q_diagonal: the 15 diagonal weights of Q (appendix).
        r_diagonal: the 4 diagonal weights of R (appendix: R = I4).
        limits: actuator limits (off in the paper scenario).
    """

    law: str = "paper"
    q_diagonal: tuple[float, ...] = APPENDIX_Q_DIAGONAL
    r_diagonal: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    limits: ActuatorLimits = field(default_factory=ActuatorLimits)

    def __post_init__(self) -> None:
        object.__setattr__(self, "law", Law(v.one_of("law", self.law, LAWS)).value)
        q_diagonal_weights("q_diagonal", self.q_diagonal)
        r = v.float_array("r_diagonal", self.r_diagonal, (N_CONTROLS,))
        if np.any(r <= 0):
            raise ConfigError(f"r_diagonal: expected values > 0, got {r.tolist()}")

    @property
    def q(self) -> np.ndarray:
        """Q as a (15, 15) matrix."""
        return np.diag(np.asarray(self.q_diagonal, dtype=np.float64))

    @property
    def r(self) -> np.ndarray:
        """R as a (4, 4) matrix."""
        return np.diag(np.asarray(self.r_diagonal, dtype=np.float64))


@dataclass(frozen=True)
class LQRIGains:
    """Gains of ``u = Ki xi - Kp x`` and the closed-loop poles of the design.

    Attributes:
        kp: state-feedback gain Kp, (4, 12).
        ki: integral gain Ki, (4, 3).
        poles: closed-loop eigenvalues of the augmented design model (z-plane for a discrete
            design, s-plane for a continuous one), (15,).
        dt: control period of a discrete design, s; ``None`` for a continuous one.
    """

    kp: np.ndarray
    ki: np.ndarray
    poles: np.ndarray
    dt: float | None

    @property
    def s_plane_poles(self) -> np.ndarray:
        """Poles mapped to the s-plane (``log(z) / dt`` for a discrete design), rad/s."""
        if self.dt is None:
            return self.poles
        return np.log(self.poles.astype(np.complex128)) / self.dt


def augmented_model(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The model with integrators of the position error: ``d(xi)/dt = r - (x, y, z)``.

    Args:
        a: (12, 12) state matrix.
        b: (12, 4) input matrix.

    Returns:
        ``(A_aug, B_aug)`` of shapes (15, 15) and (15, 4).
    """
    _check_shape("A", a, (N_STATES, N_STATES))
    _check_shape("B", b, (N_STATES, N_CONTROLS))
    c = np.zeros((3, N_STATES))
    c[np.arange(3), POSITION_ROWS] = 1.0
    a_aug = np.zeros((N_AUGMENTED, N_AUGMENTED))
    a_aug[:N_STATES, :N_STATES] = a
    a_aug[N_STATES:, :N_STATES] = -c
    b_aug = np.zeros((N_AUGMENTED, N_CONTROLS))
    b_aug[:N_STATES] = b
    return a_aug, b_aug


def _check_shape(name: str, m: np.ndarray, shape: tuple[int, int]) -> None:
    if np.shape(m) != shape:
        raise ConfigError(f"{name}: expected shape {shape}, got {np.shape(m)}")


def _check_weights(q: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    q = np.asarray(q, dtype=np.float64)
    r = np.asarray(r, dtype=np.float64)
    _check_shape("Q", q, (N_AUGMENTED, N_AUGMENTED))
    _check_shape("R", r, (N_CONTROLS, N_CONTROLS))
    for name, m in (("Q", q), ("R", r)):
        if not np.all(np.isfinite(m)):
            raise ConfigError(f"{name}: expected finite entries, got {m.tolist()}")
        if not np.allclose(m, m.T):
            raise ConfigError(f"{name}: expected a symmetric matrix, got {m.tolist()}")
    if np.linalg.eigvalsh(q).min() < -1e-12:
        raise ConfigError(f"Q: expected positive semi-definite, got eigenvalues {np.linalg.eigvalsh(q).tolist()}")
    if np.linalg.eigvalsh(r).min() <= 0:
        raise ConfigError(f"R: expected positive definite, got eigenvalues {np.linalg.eigvalsh(r).tolist()}")
    return q, r


def _split(k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # u = -K [x; xi] = -Kp x + Ki xi
    return np.ascontiguousarray(k[:, :N_STATES]), np.ascontiguousarray(-k[:, N_STATES:])


def lqri_gains(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray, dt: float) -> LQRIGains:
    """The discrete-time LQR-I: ZOH-discretised augmented model, :func:`control.dlqr` on Q dt, R dt.

    Args:
        a: (12, 12) continuous state matrix (eq. 9).
        b: (12, 4) continuous input matrix (eq. 9).
        q: (15, 15) state weight, positive semi-definite.
        r: (4, 4) input weight, positive definite.
        dt: control period, s.

    Returns:
        The gains and the z-plane closed-loop poles.

    Raises:
        ConfigError: for a matrix of the wrong shape, not symmetric or not (semi-)definite.
    """
    import control  # only where gains are designed: it imports matplotlib

    v.positive("dt", dt)
    q, r = _check_weights(q, r)
    a_aug, b_aug = augmented_model(a, b)
    sysd = control.c2d(control.ss(a_aug, b_aug, np.eye(N_AUGMENTED), 0), dt, method="zoh")
    k, _, poles = control.dlqr(sysd.A, sysd.B, q * dt, r * dt)
    kp, ki = _split(np.asarray(k))
    return LQRIGains(kp=kp, ki=ki, poles=np.asarray(poles), dt=float(dt))


def continuous_lqri_gains(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray) -> LQRIGains:
    """The continuous-time LQR-I of the appendix, :func:`control.lqr` on the augmented model.

    Used to compare the discrete baseline's slow modes with the paper's design; its fast
    rate-loop poles are far beyond what a 100 Hz controller can realise.
    """
    import control

    q, r = _check_weights(q, r)
    a_aug, b_aug = augmented_model(a, b)
    k, _, poles = control.lqr(a_aug, b_aug, q, r)
    kp, ki = _split(np.asarray(k))
    return LQRIGains(kp=kp, ki=ki, poles=np.asarray(poles), dt=None)


def bumpless_integrators(gains: LQRIGains, state: np.ndarray, reference_state: np.ndarray | None = None) -> np.ndarray:
    """Integrator values that make the law's first output zero, so the first command is the trim.

    Solves ``Ki xi = Kp (x - x_ref)`` in the least-squares sense (exact for the decoupled
    hover design, where x, y, z each drive one input).

    Args:
        gains: the LQR-I gains.
        state: states (..., 12).
        reference_state: reference states (..., 12); zero (the paper's law) if omitted.

    Returns:
        Integrator states (..., 3).
    """
    x = np.asarray(state, dtype=np.float64)
    if reference_state is not None:
        x = x - reference_state
    target = x @ gains.kp.T  # (..., 4)
    pinv = np.linalg.pinv(gains.ki)  # (3, 4)
    return target @ pinv.T

"""The LQR-I design (python-control statefbk_test style): closed-loop eigenvalues, bad Q and R."""

from __future__ import annotations

import control
import numpy as np
import pytest

from swarm_env.errors import ConfigError
from swarm_env.physics.params import QuadParams
from swarm_env.physics.quadrotor import linear_model
from swarm_env.swarm.formation import PAPER_INITIAL_POSITIONS
from swarm_env.swarm.lqri import (
    APPENDIX_Q_DIAGONAL,
    LQRIConfig,
    augmented_model,
    bumpless_integrators,
    continuous_lqri_gains,
    lqri_gains,
)

DT = 0.01
CONFIG = LQRIConfig()
A, B = linear_model(QuadParams())
C = np.zeros((3, 12))
C[[0, 1, 2], [9, 10, 11]] = 1.0


@pytest.fixture(scope="module")
def discrete():  # type: ignore[no-untyped-def]
    return lqri_gains(A, B, CONFIG.q, CONFIG.r, DT)


@pytest.fixture(scope="module")
def continuous():  # type: ignore[no-untyped-def]
    return continuous_lqri_gains(A, B, CONFIG.q, CONFIG.r)


def zoh_model() -> tuple[np.ndarray, np.ndarray]:
    """The augmented model discretised with a zero-order hold at DT, by python-control."""
    a_aug, b_aug = augmented_model(A, B)
    sysd = control.c2d(control.ss(a_aug, b_aug, np.eye(15), 0), DT, method="zoh")
    return np.asarray(sysd.A), np.asarray(sysd.B)


def test_appendix_weights() -> None:
    assert len(APPENDIX_Q_DIAGONAL) == 15
    np.testing.assert_array_equal(np.diag(CONFIG.q)[[2, 11, 14]], [6000.0, 1000.0, 30000.0])
    np.testing.assert_array_equal(CONFIG.r, np.eye(4))


def test_augmented_model_integrates_minus_the_position() -> None:
    a_aug, b_aug = augmented_model(A, B)
    assert a_aug.shape == (15, 15)
    assert b_aug.shape == (15, 4)
    np.testing.assert_array_equal(a_aug[:12, :12], A)
    np.testing.assert_array_equal(a_aug[12:, :12], -C)
    np.testing.assert_array_equal(a_aug[:, 12:], 0.0)
    np.testing.assert_array_equal(b_aug[:12], B)
    np.testing.assert_array_equal(b_aug[12:], 0.0)


def test_gain_shapes(discrete, continuous) -> None:  # type: ignore[no-untyped-def]
    for gains in (discrete, continuous):
        assert gains.kp.shape == (4, 12)
        assert gains.ki.shape == (4, 3)
        assert gains.poles.shape == (15,)
    assert discrete.dt == DT
    assert continuous.dt is None


def test_discrete_closed_loop_is_stable(discrete) -> None:  # type: ignore[no-untyped-def]
    a_d, b_d = zoh_model()
    k = np.hstack([discrete.kp, -discrete.ki])  # u = -K [x; xi]
    poles = np.linalg.eigvals(a_d - b_d @ k)
    assert np.max(np.abs(poles)) < 1.0
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(discrete.poles), atol=1e-9)


def test_discrete_gains_solve_the_dlqr_problem(discrete) -> None:  # type: ignore[no-untyped-def]
    a_d, b_d = zoh_model()
    k, _, _ = control.dlqr(a_d, b_d, CONFIG.q * DT, CONFIG.r * DT)
    np.testing.assert_allclose(np.hstack([discrete.kp, -discrete.ki]), k, rtol=1e-9, atol=1e-12)


def slow(poles: np.ndarray, limit: float = 5.0) -> np.ndarray:
    return np.sort_complex(poles[np.abs(poles) < limit])


def test_slow_modes_match_the_continuous_design(discrete, continuous) -> None:  # type: ignore[no-untyped-def]
    a_d, b_d = zoh_model()
    z = np.linalg.eigvals(a_d - b_d @ np.hstack([discrete.kp, -discrete.ki]))
    s_discrete = slow(np.log(z.astype(complex)) / DT)
    a_aug, b_aug = augmented_model(A, B)
    s_continuous = slow(np.linalg.eigvals(a_aug - b_aug @ np.hstack([continuous.kp, -continuous.ki])))
    assert len(s_discrete) == len(s_continuous) == 11
    np.testing.assert_allclose(s_discrete, s_continuous, rtol=0.01)
    np.testing.assert_allclose(slow(discrete.s_plane_poles), s_discrete, rtol=1e-9)
    assert np.all(s_discrete.real < 0)


def test_continuous_design_has_poles_no_100_hz_controller_can_realise(continuous) -> None:  # type: ignore[no-untyped-def]
    a_aug, b_aug = augmented_model(A, B)
    s = np.linalg.eigvals(a_aug - b_aug @ np.hstack([continuous.kp, -continuous.ki]))
    assert np.all(s.real < 0)
    fastest = np.sort(np.abs(s))[-3:]
    assert np.all(fastest > 1e4)  # rad/s, against a Nyquist rate of pi / 0.01 = 314 rad/s
    np.testing.assert_allclose(np.sort(np.abs(continuous.poles)), np.sort(np.abs(s)), rtol=1e-9)


def implemented_loop(gains) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The loop the simulator runs: ZOH plant, u = Ki xi - Kp x, then xi += dt (r - C x) (forward Euler).

    State [x_k; xi_k] -> [x_{k+1}; xi_{k+1}] with r = 0:
    x_{k+1} = Ad x_k + Bd (Ki xi_k - Kp x_k),  xi_{k+1} = xi_k - dt C x_k.
    """
    a_d, b_d = zoh_model()
    a_d, b_d = a_d[:12, :12], b_d[:12]
    return np.block([[a_d - b_d @ gains.kp, b_d @ gains.ki], [-DT * C, np.eye(3)]])


def test_implemented_forward_euler_loop_is_stable(discrete) -> None:  # type: ignore[no-untyped-def]
    loop = implemented_loop(discrete)
    assert np.max(np.abs(np.linalg.eigvals(loop))) < 1.0


def test_implemented_loop_decays_from_a_bumpless_start(discrete) -> None:  # type: ignore[no-untyped-def]
    loop = implemented_loop(discrete)
    z = np.zeros(15)
    z[9:12] = (3.0, -2.0, 5.0)  # m from the reference
    z[12:] = bumpless_integrators(discrete, z[:12])  # as the simulator starts the paper's law
    largest_position = np.zeros(3)
    for _ in range(6000):  # 60 s; the slowest mode decays as exp(-0.14 t)
        z = loop @ z
        largest_position = np.maximum(largest_position, np.abs(z[9:12]))
    np.testing.assert_array_less(largest_position, np.array([3.0, 2.0, 5.0]) + 1e-9)  # no overshoot past the start
    np.testing.assert_allclose(z[:12], 0.0, atol=1e-3)
    np.testing.assert_allclose(z[12:], 0.0, atol=5e-3)


def test_bumpless_integrators_make_the_first_command_hover(discrete) -> None:  # type: ignore[no-untyped-def]
    states = np.zeros((10, 12))
    states[:, 9:12] = PAPER_INITIAL_POSITIONS
    xi = bumpless_integrators(discrete, states)
    assert xi.shape == (10, 3)
    u = xi @ discrete.ki.T - states @ discrete.kp.T
    np.testing.assert_allclose(u, 0.0, atol=1e-9 * np.max(np.abs(states @ discrete.kp.T)))


def test_bumpless_integrators_with_a_reference_state(discrete) -> None:  # type: ignore[no-untyped-def]
    state = np.zeros(12)
    state[9:12] = (3.0, -1.0, 8.0)
    reference = np.zeros(12)
    reference[9:12] = (2.0, 2.0, 10.0)
    xi = bumpless_integrators(discrete, state, reference)
    np.testing.assert_allclose(discrete.ki @ xi, discrete.kp @ (state - reference), atol=1e-9)


def non_symmetric_q() -> np.ndarray:
    q = np.array(CONFIG.q)
    q[0, 1] = 1.0
    return q


def indefinite_q() -> np.ndarray:
    q = np.array(CONFIG.q)
    q[0, 0] = -1.0
    return q


@pytest.mark.parametrize("design", ["discrete", "continuous"])
@pytest.mark.parametrize(
    ("q", "r", "message"),
    [
        (np.eye(12), np.eye(4), r"Q: expected shape \(15, 15\), got \(12, 12\)"),
        (np.eye(15), np.eye(3), r"R: expected shape \(4, 4\), got \(3, 3\)"),
        (np.ones(15), np.eye(4), r"Q: expected shape \(15, 15\), got \(15,\)"),
        (non_symmetric_q(), np.eye(4), r"Q: expected a symmetric matrix"),
        (np.eye(15), np.array([[1.0, 0.5, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]), "R: expected a symmetric"),
        (indefinite_q(), np.eye(4), r"Q: expected positive semi-definite"),
        (np.eye(15), -np.eye(4), r"R: expected positive definite"),
        (np.eye(15), np.diag([1.0, 1.0, 1.0, 0.0]), r"R: expected positive definite"),
        (np.full((15, 15), np.nan), np.eye(4), r"Q: expected finite entries"),
    ],
)
def test_bad_weights_raise_config_error(design: str, q: np.ndarray, r: np.ndarray, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        if design == "discrete":
            lqri_gains(A, B, q, r, DT)
        else:
            continuous_lqri_gains(A, B, q, r)


def test_bad_model_shapes_raise_config_error() -> None:
    with pytest.raises(ConfigError, match=r"A: expected shape \(12, 12\), got \(11, 11\)"):
        lqri_gains(np.eye(11), B, CONFIG.q, CONFIG.r, DT)
    with pytest.raises(ConfigError, match=r"B: expected shape \(12, 4\), got \(12, 3\)"):
        lqri_gains(A, B[:, :3], CONFIG.q, CONFIG.r, DT)


@pytest.mark.parametrize("dt", [0.0, -0.01])
def test_non_positive_period_raises_config_error(dt: float) -> None:
    with pytest.raises(ConfigError, match="dt: expected a finite value > 0"):
        lqri_gains(A, B, CONFIG.q, CONFIG.r, dt)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"law": "pid"}, r"law: expected one of \['paper', 'tracking'\], got 'pid'"),
        ({"q_diagonal": (1.0,) * 12}, r"q_diagonal: expected shape \(15,\), got \(12,\)"),
        ({"q_diagonal": (-1.0, *APPENDIX_Q_DIAGONAL[1:])}, r"q_diagonal: expected values >= 0"),
        ({"r_diagonal": (1.0, 1.0, 1.0, 0.0)}, r"r_diagonal: expected values > 0"),
    ],
)
def test_invalid_lqri_config_raises_config_error(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        LQRIConfig(**kwargs)  # type: ignore[arg-type]

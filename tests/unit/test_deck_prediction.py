"""Deck-motion prediction: known answers for the history predictor and the oracle, shapes, bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from swarm_env.errors import ConfigError
from swarm_env.physics.deck import deck_points, surface_at
from swarm_env.physics.sea import ShipResponseConfig, evaluate, realise, sea_motion_at, sea_state
from swarm_env.physics.sensors import DeckSensingConfig
from swarm_env.swarm.deck_prediction import (
    FORECAST_NAMES,
    DeckMotionLimits,
    HistoryPredictor,
    OraclePredictor,
    deck_motion_at,
    make_predictor,
)
from swarm_env.swarm.scenario import make_scenario
from swarm_env.swarm.simulator import SwarmSimulator

POINTS = np.array([[2.0, 2.0], [-20.0, 5.0], [30.0, -4.0]])
DECISION = 0.1


def _steps(sim: SwarmSimulator) -> int:
    return round(DECISION / sim.dt)


def _advance(sim: SwarmSimulator, seconds: float, *predictors: object) -> None:
    """Step ``sim`` for ``seconds``, each predictor observing once per decision period."""
    for _ in range(round(seconds / DECISION)):
        for _ in range(_steps(sim)):
            sim.step()
        for p in predictors:
            p.observe(sim)  # type: ignore[attr-defined]


def _truth(sim: SwarmSimulator) -> tuple[np.ndarray, np.ndarray]:
    """(W, N) world heights and vertical velocities of the deck at POINTS now."""
    z = deck_points(sim.deck[:, None, :], POINTS[None])[..., 2]
    xy = deck_points(sim.deck[:, None, :], POINTS[None])[..., :2]
    vz = surface_at(sim.deck[:, None, :], xy)["velocity"][..., 2]
    return z, vz


@pytest.fixture(scope="module")
def sinusoid_sim() -> SwarmSimulator:
    # rough_sea: heave two sinusoids, roll and pitch one each; no deck sensing (the truth)
    return SwarmSimulator("rough_sea", 3, seed=11)


@pytest.fixture(scope="module")
def sea_scenario():
    # sea_state_4's ship and sea with every other model off: cheap to step, the same deck
    sc = make_scenario("sea_state_4")
    return sc.replace(deck_sensing=DeckSensingConfig(), sensors=dataclasses.replace(sc.sensors, enabled=False))


def test_sea_motion_at_equals_direct_evaluation() -> None:
    rng = np.random.default_rng(4)
    real = realise(sea_state(5), ShipResponseConfig(), 2.0, rng)
    t0 = 37.3
    phasor, coef = real.kernel_arrays(0.001, t0)
    tau = np.array([-60.0, -1.5, 0.0, 2.0, 9.7])
    got = sea_motion_at(phasor[None], coef[None], tau)[0]

    want = evaluate(real, t0 + tau)
    for j, name in enumerate(("heave", "roll", "pitch", "heave_rate", "roll_rate", "pitch_rate")):
        np.testing.assert_allclose(got[:, j], want[name], rtol=0, atol=1e-12 * max(1.0, np.abs(want[name]).max()))


def test_sinusoidal_deck_is_predicted_almost_exactly(sinusoid_sim: SwarmSimulator) -> None:
    sim = sinusoid_sim
    sim.reset(seeds=11)
    history = make_predictor("history", sim, DECISION)
    oracle = make_predictor("oracle", sim, DECISION)
    _advance(sim, 3.0, history, oracle)
    horizons = np.array([0.1, 1.0, 2.0, 3.0, 5.0, 7.0, 10.0, 12.0])
    fh, fo = history.forecast(POINTS, horizons), oracle.forecast(POINTS, horizons)
    # heights: the same deck (heave is about each predictor's own mean level)
    zh = fh[..., 0] + history.mean_height(POINTS)[..., None]
    zo = fo[..., 0] + oracle.mean_height(POINTS)[..., None]
    heave_amp = 1.5 * 1.2  # the terms' amplitudes, 1.2 m and 0.3 m, scaled by up to 1.2
    assert np.max(np.abs(zh - zo)) < 1e-4 * heave_amp
    assert np.max(np.abs(fh[..., 1] - fo[..., 1])) < 1e-4
    assert np.max(np.abs(fh[..., 2:] - fo[..., 2:])) < 1e-6  # rad; roll amplitude 3 deg = 0.05 rad


def test_oracle_is_the_deck_the_simulator_reaches(sea_scenario) -> None:
    sim = SwarmSimulator(sea_scenario, 2, seed=5)
    oracle = OraclePredictor(sim, DECISION)
    oracle.reset(sim)
    _advance(sim, 1.0, oracle)
    forecast = oracle.forecast(POINTS, np.array([2.0]))[:, :, 0, :]
    rest = oracle.mean_height(POINTS)
    _advance(sim, 2.0, oracle)
    z, vz = _truth(sim)
    np.testing.assert_allclose(forecast[..., 0] + rest, z, rtol=0, atol=1e-9)
    np.testing.assert_allclose(forecast[..., 1], vz, rtol=0, atol=1e-9)
    np.testing.assert_allclose(forecast[..., 2], np.broadcast_to(sim.deck[:, None, 6], z.shape), rtol=0, atol=1e-12)
    np.testing.assert_allclose(forecast[..., 3], np.broadcast_to(sim.deck[:, None, 7], z.shape), rtol=0, atol=1e-12)
    assert np.std(z) > 0 or np.abs(forecast[..., 0]).max() > 0.05  # the deck does move


def test_past_deck_motion_matches_what_the_simulator_sensed(sea_scenario) -> None:
    # deck_motion_at's past (the warm-up's source) is the deck the simulator went through
    sim = SwarmSimulator(sea_scenario, 2, seed=8)
    z0 = sim.deck[:, 2].copy()
    roll0 = sim.deck[:, 6].copy()
    _advance(sim, 1.5)
    past = deck_motion_at(sim, np.array([-1.5]))[:, 0]
    level = sim.world.deck_origin[:, 2]
    np.testing.assert_allclose(past[:, 0] + level, z0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(past[:, 1], roll0, rtol=0, atol=1e-12)


def test_error_grows_with_horizon_on_an_irregular_sea(sea_scenario) -> None:
    sim = SwarmSimulator(sea_scenario, 8, seed=21)
    history = make_predictor("history", sim, DECISION)
    oracle = make_predictor("oracle", sim, DECISION)
    horizons = np.array([1.0, 3.0, 7.0])
    errors = []
    for _ in range(6):  # forecasts issued 5 s apart, compared with the oracle (the truth)
        _advance(sim, 5.0, history, oracle)
        zh = history.forecast(POINTS, horizons)[..., 0] + history.mean_height(POINTS)[..., None]
        zo = oracle.forecast(POINTS, horizons)[..., 0] + oracle.mean_height(POINTS)[..., None]
        errors.append(zh - zo)
    rms = np.sqrt(np.mean(np.square(errors), axis=(0, 1, 2)))
    assert rms[0] < rms[1] < rms[2], rms
    assert rms[0] < 0.1  # m, against an RMS heave of ~0.4 m at the pad in sea state 4


def test_shapes_dtypes_and_information(sinusoid_sim: SwarmSimulator) -> None:
    sim = sinusoid_sim
    for kind, info in (("history", "deck history"), ("oracle", "oracle")):
        p = make_predictor(kind, sim, DECISION)
        assert p.information == info
        f = p.forecast(POINTS, [1.0, 2.5])
        assert f.shape == (sim.n_worlds, len(POINTS), 2, len(FORECAST_NAMES))
        assert f.dtype == np.float64
        q = p.quiescence(POINTS, 10.0)
        assert q.shape == (sim.n_worlds, len(POINTS))
        assert np.all(np.isfinite(q)) and np.all(q >= 0)
        assert p.mean_height(POINTS).shape == (sim.n_worlds, len(POINTS))


def test_quiescence_index_known_answer(sinusoid_sim: SwarmSimulator) -> None:
    # roll of amplitude A has RMS A/sqrt(2) over whole periods: Q = (A/sqrt 2)/limit when roll dominates
    sim = sinusoid_sim
    oracle = make_predictor("oracle", sim, DECISION)
    window = 8.0  # rough_sea's roll period
    f = oracle.forecast(POINTS, np.arange(1, 81) * 0.1)
    lim = DeckMotionLimits()
    want = np.max(
        np.stack(
            [
                np.sqrt(np.mean(f[..., 2] ** 2, axis=2)) / math.radians(lim.roll_deg),
                np.sqrt(np.mean(f[..., 3] ** 2, axis=2)) / math.radians(lim.pitch_deg),
                np.sqrt(np.mean(f[..., 1] ** 2, axis=2)) / lim.heave_rate_mps,
            ]
        ),
        axis=0,
    )
    np.testing.assert_allclose(oracle.quiescence(POINTS, window, step_s=0.1), want, rtol=1e-12)
    roll_rms = np.sqrt(np.mean(f[..., 2] ** 2, axis=2))
    amplitude = math.radians(3.0) * np.array([0.8, 1.2])  # the episode's amplitude scale
    assert np.all((roll_rms > amplitude[0] / math.sqrt(2) * 0.95) & (roll_rms < amplitude[1] / math.sqrt(2) * 1.05))
    loose = oracle.quiescence(POINTS, window, limits=DeckMotionLimits(roll_deg=100, pitch_deg=100, heave_rate_mps=100))
    assert np.all(loose < 1.0)


def test_reset_of_some_worlds_keeps_the_others(sinusoid_sim: SwarmSimulator) -> None:
    sim = sinusoid_sim
    sim.reset(seeds=40)
    history = make_predictor("history", sim, DECISION)
    _advance(sim, 1.0, history)
    before = history.forecast(POINTS, [2.0])
    sim.reset(seeds=np.array([99]), worlds=np.array([1]))
    history.reset(sim, worlds=np.array([1]))
    after = history.forecast(POINTS, [2.0])
    np.testing.assert_array_equal(after[[0, 2]], before[[0, 2]])
    assert not np.allclose(after[1], before[1])
    oracle = make_predictor("oracle", sim, DECISION)
    np.testing.assert_allclose(after[1, :, :, 1:], oracle.forecast(POINTS, [2.0])[1, :, :, 1:], rtol=0, atol=1e-4)


def test_bad_input_is_one_line(sinusoid_sim: SwarmSimulator) -> None:
    sim = sinusoid_sim
    with pytest.raises(ConfigError, match=r"kind: expected one of \['history', 'oracle'\], got 'kalman'"):
        make_predictor("kalman", sim, DECISION)
    p = make_predictor("history", sim, DECISION)
    for bad in ([0.0], [-1.0], [1.0, 30.0], [], [math.nan]):
        with pytest.raises(ConfigError, match=r"horizons_s: expected horizons in \(0, 12\] s, got"):
            p.forecast(POINTS, bad)
    with pytest.raises(ValueError, match=r"points_deck_xy: expected shape \(N, 2\), got \(3,\)"):
        p.forecast(np.zeros(3), [1.0])
    with pytest.raises(ConfigError, match="window_s"):
        p.quiescence(POINTS, 0.0)
    with pytest.raises(ConfigError, match=r"order: expected an integer in \[2, 60\], got 1"):
        HistoryPredictor(3, DECISION, order=1)
    with pytest.raises(ConfigError, match="decision_period_s: expected a finite value > 0, got 0"):
        HistoryPredictor(3, 0)
    with pytest.raises(TypeError, match="unexpected keyword argument 'lag'"):
        make_predictor("history", sim, DECISION, lag=3)
    with pytest.raises(ValueError, match="sim: expected a simulator of 5 worlds, got 3"):
        HistoryPredictor(5, DECISION).reset(sim)
    for message in ("kind", "horizons_s", "points_deck_xy"):
        assert "\n" not in message


def test_sensed_history_forecasts_stay_bounded() -> None:
    # sea_state_4's rtk deck sensing (0.2 deg attitude bias, 0.05 m/s velocity noise): the fit on the
    # clean warm-up must not amplify the sensed samples' errors (unregularised, 10 s forecasts ran
    # to 5x the signal's std in sea state 3)
    sim = SwarmSimulator("sea_state_4", 4, seed=2)
    history = HistoryPredictor(sim.n_worlds, DECISION)
    history.reset(sim)
    oracle = make_predictor("oracle", sim, DECISION)
    assert history.noise_std[1] > math.radians(0.19)  # the attitude bias counts
    errors, truth = [], []
    for _ in range(4):
        _advance(sim, 5.0, history, oracle)
        fh, fo = history.forecast(POINTS, [1.0, 10.0]), oracle.forecast(POINTS, [1.0, 10.0])
        errors.append(fh[..., 2:] - fo[..., 2:])
        truth.append(fo[..., 2:])
    rms = np.sqrt(np.mean(np.square(errors), axis=(0, 1, 2, 3)))
    assert np.all(rms < 1.5 * np.std(truth, axis=(0, 1, 2, 3))), rms

"""The operating envelope (physics) and each episode's classification (swarm): known answers and bad input."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from swarm_env.errors import ConfigError
from swarm_env.physics.airframe import HEAVY_MARITIME, PAPER_QUAD, tilt_in_wind
from swarm_env.physics.deck import deck_points, ship_deck_pose_into
from swarm_env.physics.envelope import (
    GO,
    HOLD,
    NO_FLY,
    VERDICT_LABELS,
    EnvelopeCriteria,
    EnvelopeVerdict,
    assess_wind,
    compute_envelope,
    deck_within_limits,
    window_mean_square,
)
from swarm_env.physics.quadrotor import trim_in_wind
from swarm_env.physics.wind import AirwakeConfig, WindConfig, sigma_uv_at
from swarm_env.swarm.airframes import apply_airframe
from swarm_env.swarm.envelope_check import classify_worlds, hold_height_m
from swarm_env.swarm.scenario import make_scenario
from swarm_env.swarm.simulator import SwarmSimulator

_G = 9.81


def _closed_form_tilt(airframe, speed: float) -> float:
    """tan(lambda) = c U^2 / (m g): the identified drag's trim with no horizontal linear term (airframe module)."""
    return math.degrees(math.atan(airframe.drag_quadratic[0] * speed**2 / (airframe.mass_kg * _G)))


# ------------------------------------------------------------------ criteria and verdicts
def test_verdict_codes_and_labels() -> None:
    assert (GO, HOLD, NO_FLY) == (0, 1, 2)
    assert [v.label for v in EnvelopeVerdict] == list(VERDICT_LABELS) == ["go", "hold", "no_fly"]


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"control_margin_deg": 40.0}, r"control_margin_deg: expected a value in \[0, attitude_limit_deg = 35\)"),
        ({"control_margin_deg": 35.0}, r"control_margin_deg: expected"),
        ({"control_margin_deg": -1.0}, r"control_margin_deg: expected"),
        ({"attitude_limit_deg": 0.0}, r"attitude_limit_deg: expected a value in \(0, 80\]"),
        ({"thrust_margin": 1.0}, r"thrust_margin: expected a fraction in \[0, 1\)"),
        ({"gust_factor": -0.5}, r"gust_factor"),
        ({"roll_rms_limit_deg": 0.0}, r"roll_rms_limit_deg"),
        ({"heave_velocity_rms_limit_mps": float("nan")}, r"heave_velocity_rms_limit_mps"),
        ({"descent_heights_m": ()}, r"descent_heights_m: expected one or more heights"),
        ({"descent_heights_m": (1.0, -2.0)}, r"descent_heights_m"),
    ],
)
def test_criteria_that_cannot_be_met_are_one_line_errors_naming_the_key(changes: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        EnvelopeCriteria(**changes)
    assert "\n" not in str(info.value)


def test_stanag_4154_defaults() -> None:
    c = EnvelopeCriteria()
    assert (c.roll_rms_limit_deg, c.pitch_rms_limit_deg, c.heave_velocity_rms_limit_mps) == (2.5, 1.5, 1.0)
    assert c.landing_tilt_limit_deg == 25.0
    assert "STANAG 4154" in dict(c.sources)["roll_rms_limit_deg"]
    assert deck_within_limits(2.5, 1.5, 1.0, c) and not deck_within_limits(2.51, 1.0, 0.5, c)
    assert not deck_within_limits(1.0, 1.51, 0.5, c) and not deck_within_limits(1.0, 1.0, 1.01, c)


def test_chart_turbulence_intensity_is_mil_8785c_paired_with_its_wind_at_15_m() -> None:
    # sigma_w = 0.1 W20; sigma_u at 15 m over the wind there (profile 0.11 from 20 ft)
    intensity = sigma_uv_at(0.1, 15.0) / (15.0 / 6.096) ** 0.11
    assert EnvelopeCriteria().turbulence_intensity == pytest.approx(intensity, abs=5e-4)


# ------------------------------------------------------------------ the trim the envelope uses
@pytest.mark.parametrize("airframe", [PAPER_QUAD, HEAVY_MARITIME], ids=lambda a: a.name)
def test_the_envelope_tilt_is_the_simulators_trim_at_the_gust_allowance(airframe) -> None:
    speeds = np.array([0.0, 5.0, 9.0, 12.0, 18.0])
    sigma = 0.2 * speeds
    got = assess_wind(airframe, speeds, 0.0, sigma)
    gust = speeds + 2.0 * sigma
    trim = trim_in_wind(np.column_stack([-gust, 0 * gust, 0 * gust]), np.zeros(5), params=airframe.quad,
                        drag=airframe.drag_coefficients)  # fmt: skip
    np.testing.assert_allclose(got.hold_tilt_deg, trim.tilt_deg, atol=1e-9)
    np.testing.assert_allclose(got.hold_thrust_ratio, trim.thrust / airframe.thrust_max_n, atol=1e-12)
    np.testing.assert_allclose(got.hold_tilt_deg, [_closed_form_tilt(airframe, u) for u in gust], atol=1e-6)
    # without an air wake the descent sees the hold point's air
    np.testing.assert_array_equal(got.tilt_deg, got.hold_tilt_deg)


def test_paper_quad_tilt_at_9_and_12_mps_with_the_identified_drag() -> None:
    # the issue's 20 and 27 deg were v0.2's hand-set drag; the identified drag (35 deg at 20 m/s) gives these
    tilt = assess_wind(PAPER_QUAD, np.array([9.0, 12.0, 20.0]), 0.0, 0.0).hold_tilt_deg
    np.testing.assert_allclose(tilt, tilt_in_wind(PAPER_QUAD, np.array([9.0, 12.0, 20.0])), atol=1e-9)
    np.testing.assert_allclose(tilt, [8.07, 14.15, 35.0], atol=0.01)


def test_a_symmetric_quad_trims_alike_from_every_azimuth_without_a_wake() -> None:
    res = assess_wind(PAPER_QUAD, 12.0, np.arange(0.0, 360.0, 15.0), 2.0)
    assert np.ptp(res.tilt_deg) < 1e-9 and np.ptp(res.thrust_ratio) < 1e-12


# ------------------------------------------------------------------ the envelope
@pytest.mark.parametrize("airframe", [PAPER_QUAD, HEAVY_MARITIME], ids=lambda a: a.name)
def test_envelope_is_monotone_in_speed(airframe) -> None:
    env = compute_envelope(airframe, speeds_mps=np.arange(0.0, 40.0, 0.5), azimuths_deg=np.arange(0.0, 360.0, 45.0))
    assert env.verdict.shape == (80, 8) and env.verdict.dtype == np.int8
    assert np.all(np.diff(env.verdict.astype(int), axis=0) >= 0)
    assert np.all(np.diff(env.tilt_deg, axis=0) > 0) and np.all(np.diff(env.thrust_ratio, axis=0) > 0)
    assert env.verdict[0, 0] == GO and env.verdict[-1, 0] == NO_FLY and np.any(env.verdict == HOLD)


def test_go_limit_known_answer_from_the_tilt_criterion() -> None:
    # with the thrust margin off, GO ends where tan(25 deg) = c (U (1 + 2 I))^2 / (m g)
    crit = EnvelopeCriteria(thrust_margin=0.0)
    c, m = PAPER_QUAD.drag_quadratic[0], PAPER_QUAD.mass_kg
    expected = math.sqrt(math.tan(math.radians(25.0)) * m * _G / c) / (1 + 2 * crit.turbulence_intensity)
    env = compute_envelope(PAPER_QUAD, speeds_mps=np.arange(0.0, 20.0, 0.01), azimuths_deg=[0.0], criteria=crit)
    assert env.go_limit_mps[0] == pytest.approx(expected, abs=0.011)
    assert expected == pytest.approx(12.23, abs=0.01)
    # and NO_FLY where the gust allowance needs the 35 deg attitude limit itself
    flyable = math.sqrt(math.tan(math.radians(35.0)) * m * _G / c) / (1 + 2 * crit.turbulence_intensity)
    assert env.fly_limit_mps[0] == pytest.approx(flyable, abs=0.011)


def test_thrust_margin_binds_before_the_tilt_for_both_airframes() -> None:
    for airframe in (PAPER_QUAD, HEAVY_MARITIME):
        speeds = np.arange(0.0, 30.0, 0.01)
        both = compute_envelope(airframe, speeds_mps=speeds, azimuths_deg=[0.0]).go_limit_mps[0]
        tilt_only = compute_envelope(airframe, speeds_mps=speeds, azimuths_deg=[0.0],
                                     criteria=EnvelopeCriteria(thrust_margin=0.0)).go_limit_mps[0]  # fmt: skip
        assert both < tilt_only < both + 0.5


def test_heavy_maritime_reaches_higher_winds_by_froude_scaling() -> None:
    speeds = np.arange(0.0, 40.0, 0.01)
    paper = compute_envelope(PAPER_QUAD, speeds_mps=speeds, azimuths_deg=[0.0])
    heavy = compute_envelope(HEAVY_MARITIME, speeds_mps=speeds, azimuths_deg=[0.0])
    n = (HEAVY_MARITIME.mass_kg / PAPER_QUAD.mass_kg) ** (1 / 3)
    # dynamically similar: the same tilt and thrust ratio in a wind sqrt(n) times faster
    assert heavy.go_limit_mps[0] == pytest.approx(math.sqrt(n) * paper.go_limit_mps[0], abs=0.03)
    assert heavy.fly_limit_mps[0] == pytest.approx(math.sqrt(n) * paper.fly_limit_mps[0], abs=0.03)
    assert paper.go_limit_mps[0] == pytest.approx(12.05, abs=0.015) and heavy.go_limit_mps[0] == pytest.approx(
        19.65, abs=0.015
    )


@pytest.mark.parametrize("airframe", [PAPER_QUAD, HEAVY_MARITIME], ids=lambda a: a.name)
def test_control_margin_covers_the_3_sigma_peak_gust_at_the_go_limit(airframe) -> None:
    crit = EnvelopeCriteria()
    go = compute_envelope(airframe, speeds_mps=np.arange(0.0, 30.0, 0.01), azimuths_deg=[0.0]).go_limit_mps[0]
    peak = assess_wind(airframe, go, 0.0, 1.5 * crit.turbulence_intensity * go)  # k = 2 times 1.5: 3 sigma
    assert peak.hold_tilt_deg < crit.attitude_limit_deg


def test_the_air_wake_enters_over_the_bow_only() -> None:
    sc = make_scenario("sea_state_4")
    slots = sc.formation.slots
    plain = compute_envelope(PAPER_QUAD, speeds_mps=[8.0, 12.0], azimuths_deg=[0.0, 90.0, 180.0])
    # the presets' wake shelters more than it adds: the same envelope as without it
    wake = compute_envelope(PAPER_QUAD, speeds_mps=[8.0, 12.0], azimuths_deg=[0.0, 90.0, 180.0],
                            airwake=sc.airwake, pads_deck_xy=slots)  # fmt: skip
    np.testing.assert_allclose(wake.tilt_deg, plain.tilt_deg, atol=1e-9)
    # a wake of pure turbulence (no deficit) raises the descent's tilt for a headwind, not from astern
    rough = dataclasses.replace(sc.airwake, deficit=0.0, downdraft=0.0, turbulence_intensity=0.5)
    worse = compute_envelope(PAPER_QUAD, speeds_mps=[8.0, 12.0], azimuths_deg=[0.0, 90.0, 180.0],
                             airwake=rough, pads_deck_xy=slots)  # fmt: skip
    assert np.all(worse.tilt_deg[:, 0] > plain.tilt_deg[:, 0] + 1.0)
    np.testing.assert_allclose(worse.tilt_deg[:, 2], plain.tilt_deg[:, 2], atol=1e-9)
    np.testing.assert_array_equal(worse.hold_tilt_deg, plain.hold_tilt_deg)
    assert worse.verdict[1, 0] == HOLD and worse.verdict[1, 2] == GO
    with pytest.raises(ConfigError, match=r"pads_deck_xy: expected"):
        compute_envelope(PAPER_QUAD, speeds_mps=[8.0], azimuths_deg=[0.0], airwake=AirwakeConfig(enabled=True))


def test_envelope_to_json_round_trips_its_grid() -> None:
    env = compute_envelope(HEAVY_MARITIME, speeds_mps=[0.0, 10.0, 30.0], azimuths_deg=[0.0, 180.0])
    data = env.to_json()
    assert data["airframe"] == "heavy_maritime" and data["verdict_codes"] == {"go": 0, "hold": 1, "no_fly": 2}
    assert data["verdict"] == env.verdict.tolist() and data["speeds_mps"] == [0.0, 10.0, 30.0]
    assert data["go_limit_mps"] == [10.0, 10.0] and data["criteria"]["attitude_limit_deg"] == 35.0
    with pytest.raises(ValueError):
        env.verdict[0, 0] = 2  # read-only


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"speeds_mps": [-1.0, 2.0]}, r"speeds_mps: expected finite speeds >= 0 m/s, got -1\.0"),
        ({"speeds_mps": [float("nan")]}, r"speeds_mps: expected finite speeds"),
        ({"azimuths_deg": [float("inf")]}, r"azimuths_deg: expected finite azimuths, deg, got inf"),
        ({"speeds_mps": []}, r"speeds_mps: expected one or more values"),
        ({"criteria": "strict"}, r"criteria: expected an EnvelopeCriteria"),
    ],
)
def test_bad_envelope_input_is_one_line_naming_the_key(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message) as info:
        compute_envelope(PAPER_QUAD, **kwargs)
    assert "\n" not in str(info.value)
    with pytest.raises(ConfigError, match=r"airframe: expected an AirframeConfig"):
        compute_envelope("paper_quad")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"gust_sigma_mps: expected finite values >= 0 m/s, got -1\.0"):
        assess_wind(PAPER_QUAD, 5.0, 0.0, -1.0)
    with pytest.raises(ConfigError, match=r"speed_mps: expected finite values >= 0 m/s, got -2\.0"):
        assess_wind(PAPER_QUAD, -2.0, 0.0, 1.0)


# ------------------------------------------------------------------ deck statistics over a window
def test_window_mean_square_equals_the_sampled_average() -> None:
    rng = np.random.default_rng(3)
    b = rng.normal(size=(2, 3, 7)) + 1j * rng.normal(size=(2, 3, 7))
    omega = rng.uniform(-1.5, 1.5, size=(2, 7))
    omega[0, 2] = 0.0  # a steady component
    omega[1, 3] = -omega[1, 4]  # a pair whose sum frequency is zero
    window = 40.0
    tau = np.linspace(-window, 0.0, 400_001)
    y = np.einsum("wsk,wtk->wst", b, np.exp(1j * omega[:, None, :] * tau[None, :, None])).real
    sampled = np.trapezoid(y**2, tau, axis=-1) / window
    np.testing.assert_allclose(window_mean_square(b, omega, window), sampled, rtol=1e-8)


def _ship_world(seed: int = 5) -> tuple:
    sc = make_scenario("sea_state_6")
    return sc, SwarmSimulator(sc, n_worlds=3, seed=seed)


def test_deck_motion_over_the_window_is_the_sampled_rms_of_the_true_deck_at_the_slots() -> None:
    sc, sim = _ship_world()
    window = 60.0
    got = classify_worlds(sc, sim, window_s=window)
    w = 1
    phasor, coef = sim.world.sea_phasor[w], sim.world.sea_coef[w]
    tau = np.arange(-window, 0.0 + 1e-9, 0.05)
    turn = np.exp(1j * coef[6][None, :] * tau[:, None])  # (T, K)
    amp = (coef[0:3] + 1j * coef[3:6]) * (phasor[0] + 1j * phasor[1])  # (3, K) heave, roll, pitch now
    motion = (turn @ amp.T).real  # (T, 3)
    rates = (turn @ (1j * coef[6] * amp).T).real
    roll = math.degrees(math.sqrt(np.trapezoid(motion[:, 1] ** 2, tau) / window))
    pitch = math.degrees(math.sqrt(np.trapezoid(motion[:, 2] ** 2, tau) / window))
    assert got.roll_rms_deg[w] == pytest.approx(roll, rel=1e-3)
    assert got.pitch_rms_deg[w] == pytest.approx(pitch, rel=1e-3)
    # the heave velocity of the slots, from the deck's exact kinematics (finite differences of the slot's height)
    cor_deck = np.asarray(sc.ship.centre_of_rotation, dtype=np.float64)
    pose = np.array(sim.world.deck[w])
    z = np.empty((tau.size, sc.formation.n_drones))
    for i in range(tau.size):  # a test's reference, time by time
        m = (*motion[i], *rates[i])
        ship_deck_pose_into(0.0, sim.world.ship_cor0[w], np.zeros(3), cor_deck, m, pose)
        z[i] = deck_points(pose, sc.formation.slots)[:, 2]
    vz = np.gradient(z, tau, axis=0)
    each = [math.sqrt(np.trapezoid(vz[:, j] ** 2, tau) / window) for j in range(z.shape[1])]
    np.testing.assert_allclose(got.slot_heave_velocity_rms_mps[w], each, rtol=0.01)
    assert got.heave_velocity_rms_mps[w] == got.slot_heave_velocity_rms_mps[w].max()


def test_classify_one_world_equals_its_row_of_the_batch() -> None:
    sc, sim = _ship_world()
    every = classify_worlds(sc, sim)
    one = classify_worlds(sc, sim, worlds=np.array([2]))
    for name in ("verdict", "wind_speed_mps", "wind_azimuth_deg", "roll_rms_deg", "heave_velocity_rms_mps", "tilt_deg"):
        np.testing.assert_array_equal(getattr(one, name), getattr(every, name)[2:3])
    with pytest.raises(ConfigError, match=r"window_s"):
        classify_worlds(sc, sim, window_s=0.0)


# ------------------------------------------------------------------ the wind the ship reports
def test_relative_wind_at_the_hold_height_known_answer() -> None:
    base = make_scenario("sea_state_4")
    ship = dataclasses.replace(base.ship, speed_range_mps=(2.0, 2.0), course_range_deg=(30.0, 30.0))
    wind = WindConfig(enabled=True, mean_speed_mps=8.0, direction_deg=180.0 - 40.0, turbulence="mean_wind")
    sc = base.replace(ship=ship, wind=wind)
    sim = SwarmSimulator(sc, n_worlds=2, seed=0)
    got = classify_worlds(sc, sim)
    height = hold_height_m(sc) + sc.ship.deck_height_m  # above the sea
    u = 8.0 * (height / 6.096) ** 0.11
    # relative to the course: the air moves towards 140 deg from the bow (from 40 deg to starboard), the ship at 2 m/s
    air = u * np.array([math.cos(math.radians(140.0)), math.sin(math.radians(140.0))]) - np.array([2.0, 0.0])
    np.testing.assert_allclose(got.wind_speed_mps, np.hypot(*air), rtol=1e-12)
    np.testing.assert_allclose(got.wind_azimuth_deg, math.degrees(math.atan2(air[1], -air[0])) % 360, atol=1e-9)
    assert got.wind_azimuth_deg[0] == pytest.approx(35.0, abs=5.0)  # from the starboard bow
    np.testing.assert_allclose(got.gust_sigma_mps, sigma_uv_at(0.8, height), rtol=1e-12)  # sigma_w = 0.1 W20


def test_sea_state_6_is_no_fly_for_the_paper_quad_and_reasons_name_the_figures() -> None:
    sc, sim = _ship_world()
    got = classify_worlds(sc, sim)
    assert np.all(got.verdict == NO_FLY) and got.verdict.dtype == np.int8
    assert all(r.startswith("no_fly: hold tilt ") and "deg > 35" in r for r in got.reasons)
    record = got.record(0)
    assert record["envelope"] == "no_fly" and record["envelope_wind_speed_mps"] > 15.0


def test_deck_limits_turn_a_go_wind_into_hold() -> None:
    sc = apply_airframe(make_scenario("sea_state_6"), "heavy_maritime")
    sim = SwarmSimulator(sc, n_worlds=3, seed=5)
    calm = EnvelopeCriteria(attitude_limit_deg=80.0, control_margin_deg=0.0, thrust_margin=0.0)
    loose = dataclasses.replace(calm, roll_rms_limit_deg=90.0, pitch_rms_limit_deg=90.0,
                                heave_velocity_rms_limit_mps=100.0)  # fmt: skip
    assert np.all(classify_worlds(sc, sim, criteria=loose).verdict == GO)
    held = classify_worlds(sc, sim, criteria=dataclasses.replace(loose, roll_rms_limit_deg=0.01))
    assert np.all(held.verdict == HOLD) and all(r.startswith("hold: RMS roll ") for r in held.reasons)


def test_paper_deck_of_sinusoids_known_answer() -> None:
    sc = make_scenario("paper")
    sim = SwarmSimulator(sc, n_worlds=1, seed=0)
    got = classify_worlds(sc, sim, window_s=2 * math.pi / 0.1 * 3)  # three whole periods of the paper's heave
    # heave 1 m at 0.1 rad/s, no roll or pitch: RMS heave velocity 0.1 / sqrt(2)
    assert got.heave_velocity_rms_mps[0] == pytest.approx(0.1 / math.sqrt(2), rel=1e-9)
    assert got.roll_rms_deg[0] == 0.0 and got.verdict[0] == GO
    assert got.wind_speed_mps[0] == pytest.approx(math.hypot(0.5, 0.5))  # still air, the deck's 0.5, 0.5 m/s

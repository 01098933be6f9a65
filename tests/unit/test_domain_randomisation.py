"""Domain randomisation: the per-episode draws, their ranges, their validation, the trimmed start in wind."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from swarm_env.errors import ConfigError
from swarm_env.physics.params import QuadParams
from swarm_env.physics.quadrotor import body_to_inertial, derivative_aero, hover_trim_in_wind
from swarm_env.physics.sea import BALES_NORTH_ATLANTIC
from swarm_env.physics.wind import DragConfig
from swarm_env.swarm.episode import domain_draw, start_episode
from swarm_env.swarm.scenario import RandomisationConfig, make_scenario
from swarm_env.swarm.simulator import SwarmSimulator

FULL = RandomisationConfig(
    sea_state=(3.0, 6.0), wave_heading_deg=(0.0, 360.0), ship_speed_mps=(0.0, 3.0), course_deg=(0.0, 360.0),
    wind_speed_factor=(0.7, 1.3), wind_direction_deg=(120.0, 240.0), turbulence=("light", "moderate", "severe"),
    rotor_time_constant_factor=(0.8, 1.2), rotor_thrust_factor=(0.8, 1.2), mass_factor=(0.9, 1.1),
    inertia_factor=(0.8, 1.2), sensor_noise_factor=(0.5, 2.0), link_delay_steps=(1, 8), link_loss=(0.0, 0.05),
)  # fmt: skip
BASE = make_scenario("sea_state_4")
SC = BASE.replace(randomisation=FULL)


def test_every_draw_lands_in_its_range() -> None:
    rng = np.random.default_rng(0)
    for _ in range(200):
        ep, quad, wind_factor = domain_draw(SC, rng)
        hs, tp = ep.sea.significant_wave_height, ep.sea.peak_period
        assert BALES_NORTH_ATLANTIC[3].hs <= hs <= BALES_NORTH_ATLANTIC[6].hs
        assert BALES_NORTH_ATLANTIC[3].tp <= tp <= BALES_NORTH_ATLANTIC[6].tp
        lo, hi = ep.ship.speed_range_mps
        assert lo == hi and 0.0 <= lo <= 3.0
        assert ep.wind.turbulence in ("light", "moderate", "severe") and 0.7 <= wind_factor <= 1.3
        assert 120.0 <= ep.wind.direction_deg <= 240.0
        assert 0.04 - 1e-12 <= ep.rotors.time_constant_s <= 0.06 + 1e-12
        nominal = BASE.rotors.rotor_thrust_max(BASE.quad)
        assert 0.8 * nominal - 1e-9 <= ep.rotors.rotor_thrust_max(BASE.quad) <= 1.2 * nominal + 1e-9
        assert 0.72 - 1e-12 <= quad.mass <= 0.88 + 1e-12
        assert quad.inertia_x / BASE.quad.inertia_x == pytest.approx(quad.inertia_z / BASE.quad.inertia_z)
        assert ep.link.delay_steps == (1, 8) and 0.0 <= ep.link.loss_probability <= 0.05


def test_the_sea_state_index_interpolates_bales_table() -> None:
    rng = np.random.default_rng(1)
    point = SC.replace(randomisation=RandomisationConfig(sea_state=(4.5, 4.5)))
    ep, _, _ = domain_draw(point, rng)
    ss4, ss5 = BALES_NORTH_ATLANTIC[4], BALES_NORTH_ATLANTIC[5]
    assert ep.sea.significant_wave_height == pytest.approx((ss4.hs + ss5.hs) / 2)
    assert ep.sea.peak_period == pytest.approx((ss4.tp + ss5.tp) / 2)


def test_the_world_arrays_carry_each_episodes_draws() -> None:
    sim = SwarmSimulator(SC, 8, seed=100)
    masses = sim.world.quad[:, 0]
    assert np.all((masses >= 0.72) & (masses <= 0.88)) and np.unique(masses).size == 8
    assert np.unique(sim.world.rotor_limits[:, 0]).size == 8
    assert np.all(sim.world.link_delays[:, 1:] >= 1) and np.all(sim.world.link_delays[:, 1:] <= 8)
    # the rotors start at hover for the drone's true mass
    np.testing.assert_allclose(sim.rotor_thrust[:, 0, 0], masses * 9.81 / 4)
    # the same seed, the same episode; no randomisation, no draw from that stream
    again = SwarmSimulator(SC, 8, seed=100)
    np.testing.assert_array_equal(again.world.quad, sim.world.quad)
    assert not BASE.randomisation.domain and SC.randomisation.domain


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"sea_state": (1.0, 6.0)}, "sea_state: expected 2.0 <= low <= high <= 8.0"),
        ({"mass_factor": (1.2, 0.9)}, "mass_factor: expected"),
        ({"turbulence": ("hurricane",)}, "turbulence: expected one of"),
        ({"link_delay_steps": (3, 2)}, "link_delay_steps: expected two integers"),
        ({"link_loss": (0.0, 1.0)}, "link_loss: expected"),
    ],
)
def test_bad_ranges_are_named(changes: dict, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        RandomisationConfig(**changes)


def test_a_draw_needs_its_model_on() -> None:
    with pytest.raises(ConfigError, match=r"randomisation.sea_state: expected sea.enabled = true"):
        make_scenario("rough_sea").replace(randomisation=RandomisationConfig(sea_state=(3.0, 4.0)))


def test_the_wind_trim_holds_a_drone_still() -> None:
    quad, drag = QuadParams(), DragConfig(enabled=True).coefficients
    air = np.array([[10.0, 0.0, 0.0], [0.0, -8.0, 1.0], [5.0, 5.0, -1.0], [0.0, 0.0, 0.0]])
    yaw = np.array([0.0, 0.3, -1.0, 0.2])
    theta, phi, thrust = hover_trim_in_wind(air, yaw, params=quad, drag=drag)
    for i in range(4):
        s = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, theta[i], phi[i], yaw[i], 0.0, 0.0, 10.0)
        acc = derivative_aero(s, (thrust[i], 0.0, 0.0, 0.0), quad.constants_tuple, tuple(air[i]), drag)
        np.testing.assert_allclose(acc[:6], 0.0, atol=1e-9)
    assert theta[3] == 0.0 and phi[3] == 0.0 and thrust[3] == pytest.approx(quad.hover_thrust)
    assert theta[0] > 0.0  # a wind along +x: pitched so thrust leans into it (positive pitch, eq. 1)


def test_a_swarm_that_starts_with_the_deck_flies_at_its_velocity_trimmed_in_the_relative_air() -> None:
    # sea_state_4's ship and drag in still air: every drone starts at the ship's ground velocity,
    # tilted against the drag of its own motion, with zero acceleration (eq. 1 with drag, known answer)
    sc = BASE.replace(wind=dataclasses.replace(BASE.wind, enabled=False), randomisation=RandomisationConfig(),
                      airwake=dataclasses.replace(BASE.airwake, enabled=False))  # fmt: skip
    assert sc.formation.start_with_deck
    ep = start_episode(sc, 1_000_000_002, np.zeros((10, 3)), np.array(sc.formation.parents))
    quad, drag = QuadParams(), sc.drag.coefficients
    assert np.linalg.norm(ep.deck_velocity) > 0.9  # the ship makes 1-3 m/s
    assert ep.trim is not None
    for i in range(10):
        s = tuple(ep.state[i])
        m = np.array(body_to_inertial(s)).reshape(3, 3)
        np.testing.assert_allclose(m @ ep.state[i, 0:3], ep.deck_velocity, atol=1e-9)
        acc = derivative_aero(s, (ep.trim[i, 0], 0.0, 0.0, 0.0), quad.constants_tuple, (0.0, 0.0, 0.0), drag)
        np.testing.assert_allclose(acc[:6], 0.0, atol=1e-9)
    # the paper's start: at rest
    at_rest = start_episode(make_scenario("rough_sea"), 5, np.zeros((10, 3)), np.array(sc.formation.parents))
    assert make_scenario("rough_sea").formation.start_with_deck is False
    assert np.all(np.abs(at_rest.state[:, 0:3]) < 0.5)  # only the preset's 0.1 m/s perturbation


def test_a_curriculum_stage_narrows_roughness_from_the_mild_end_and_the_rest_about_the_middle() -> None:
    half = FULL.narrowed(0.5)
    assert half.sea_state == (3.0, 4.5) and half.ship_speed_mps == (0.0, 1.5)
    assert half.wind_speed_factor == pytest.approx((0.7, 1.0)) and half.link_loss == pytest.approx((0.0, 0.025))
    assert half.sensor_noise_factor == pytest.approx((0.5, 1.25))
    assert half.wave_heading_deg == (90.0, 270.0) and half.course_deg == (90.0, 270.0)
    assert half.wind_direction_deg == (150.0, 210.0) and half.mass_factor == pytest.approx((0.95, 1.05))
    assert half.link_delay_steps == (1, 4) and half.turbulence == ("light", "moderate")
    mildest = FULL.narrowed(0.0)
    assert mildest.sea_state == (3.0, 3.0) and mildest.turbulence == ("light",) and mildest.link_delay_steps == (1, 1)
    assert mildest.inertia_factor == (1.0, 1.0) and mildest.course_deg == (180.0, 180.0)
    assert FULL.narrowed(1.0) == FULL
    with pytest.raises(ConfigError, match=r"fraction: expected a value in \[0.0, 1.0\], got 1.5"):
        FULL.narrowed(1.5)


def test_a_simulator_draws_later_resets_from_a_new_stage_and_refuses_draws_that_do_not_fit() -> None:
    sim = SwarmSimulator(SC, 4, seed=100)
    sim.set_randomisation(FULL.narrowed(0.0))
    sim.reset(seeds=100)
    # the mildest point: nominal mass, the sea state 3 of Bales' table on every world
    assert np.allclose(sim.world.quad[:, 0], BASE.quad.mass)
    assert sim.scenario.randomisation.sea_state == (3.0, 3.0)
    sim.set_randomisation(FULL)
    sim.reset(seeds=100)
    assert np.array_equal(sim.world.quad, SwarmSimulator(SC, 4, seed=100).world.quad)
    with pytest.raises(ValueError, match="link_history"):
        sim.set_randomisation(dataclasses.replace(FULL, link_delay_steps=(1, 20)))
    with pytest.raises(TypeError, match="expected a RandomisationConfig"):
        sim.set_randomisation({"sea_state": (3.0, 4.0)})  # type: ignore[arg-type]

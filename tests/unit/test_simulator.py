"""The batched swarm simulator: the paper's landing, batching, contact, failures, residuals, energies."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from swarm_env.errors import ConfigError
from swarm_env.physics.deck import DeckConfig, deck_point, surface_at
from swarm_env.physics.quadrotor import dynamics, hover_control
from swarm_env.swarm.formation import FormationConfig
from swarm_env.swarm.kernel import FINAL_DESCENT_HEIGHT_M
from swarm_env.swarm.outcomes import FAILURE_REASONS, Failure, SafetyThresholds, Touchdown
from swarm_env.swarm.scenario import make_scenario
from swarm_env.swarm.simulator import FAILED, FLYING, LANDED, SwarmSimulator
from swarm_env.swarm.step_parts import leader_reference

G, MASS = 9.81, 0.8
X, Y, Z = 9, 10, 11
PHI = 7


@pytest.fixture(scope="module")
def paper_landing() -> SwarmSimulator:
    sim = SwarmSimulator("paper", seed=0)
    sim.run()
    return sim


@pytest.fixture(scope="module")
def tracking_landing() -> SwarmSimulator:
    sim = SwarmSimulator("paper", law="tracking", seed=0)
    sim.run()
    return sim


def hover_everyone(sim: SwarmSimulator) -> np.ndarray:
    """A ``direct`` input holding every drone at hover thrust, (n_worlds, n_drones, 4)."""
    return np.broadcast_to(hover_control(sim.scenario.quad), (sim.n_worlds, sim.n_drones, 4)).copy()


# ------------------------------------------------------------------ the paper's landing


def test_paper_law_lands_all_ten_drones_softly(paper_landing: SwarmSimulator) -> None:
    sim = paper_landing
    np.testing.assert_array_equal(sim.status[0], LANDED)
    np.testing.assert_array_equal(sim.failure[0], 0)
    td = sim.touchdown[0]
    assert np.all(td[:, Touchdown.TIME] > 15.0)  # after the landing command
    assert np.all((td[:, Touchdown.NORMAL_SPEED] > 0.0) & (td[:, Touchdown.NORMAL_SPEED] < 1.0))
    assert np.all(td[:, Touchdown.IMPACT_ENERGY] < 0.1)
    assert np.all(td[:, Touchdown.TILT] < 1.0)


def test_paper_law_lands_in_a_line_7_m_apart_in_x(paper_landing: SwarmSimulator) -> None:
    deck_x = np.sort(paper_landing.touchdown[0, :, Touchdown.DECK_X])
    np.testing.assert_allclose(np.diff(deck_x), 7.0, atol=0.1)


def test_paper_law_lands_each_tree_level_at_one_deck_y(paper_landing: SwarmSimulator) -> None:
    # Recorded behaviour: each level lands on its own line in y (the paper's law lags the deck's
    # y motion, and Table II's offsets correct x only), so the levels' y differ from each other.
    deck_y = paper_landing.touchdown[0, :, Touchdown.DECK_Y]
    for level in range(4):
        on_level = deck_y[paper_landing.levels == level]
        assert np.ptp(on_level) < 0.05, (level, on_level)


def test_landed_drones_ride_the_deck(paper_landing: SwarmSimulator) -> None:
    sim = paper_landing
    surface = surface_at(sim.deck[0], sim.state[0, :, X:Z])
    np.testing.assert_allclose(sim.state[0, :, Z], surface["height"], atol=1e-9)
    np.testing.assert_allclose(
        surface["deck_xy"], sim.touchdown[0, :, Touchdown.DECK_X : Touchdown.DECK_Y + 1], atol=1e-9
    )
    inertial_velocity = dynamics(sim.state[0], hover_control(sim.scenario.quad), params=sim.scenario.quad)[:, X : Z + 1]
    np.testing.assert_allclose(inertial_velocity, surface["velocity"], atol=1e-9)


def test_outcomes_report_the_touchdown_record(paper_landing: SwarmSimulator) -> None:
    outcomes = paper_landing.outcomes(0)
    assert [o.id for o in outcomes] == [f"drone_{i}" for i in range(10)]
    assert [o.role for o in outcomes] == ["leader"] + ["follower"] * 9
    assert [o.parent for o in outcomes] == [None, "drone_0", "drone_0", "drone_1", "drone_1", "drone_1",
                                            "drone_2", "drone_2", "drone_4", "drone_6"]  # fmt: skip
    assert [o.level for o in outcomes] == [0, 1, 1, 2, 2, 2, 2, 2, 3, 3]
    for i, o in enumerate(outcomes):
        td = paper_landing.touchdown[0, i]
        assert o.landed
        assert o.failure is None
        assert o.impact_energy_j == td[Touchdown.IMPACT_ENERGY]
        assert o.normal_speed_mps == td[Touchdown.NORMAL_SPEED]
        assert o.touchdown_deck_xy == (td[Touchdown.DECK_X], td[Touchdown.DECK_Y])
        slot = paper_landing.slots[i]
        assert o.landing_error_m == pytest.approx(math.dist(o.touchdown_deck_xy, slot), abs=1e-12)


def test_tracking_law_lands_all_ten_drones(tracking_landing: SwarmSimulator) -> None:
    sim = tracking_landing
    np.testing.assert_array_equal(sim.status[0], LANDED)
    assert np.all(sim.touchdown[0, :, Touchdown.NORMAL_SPEED] < 1.0)
    assert np.all(sim.touchdown[0, :, Touchdown.IMPACT_ENERGY] < 0.5)
    assert sim.touchdown[0, 0, Touchdown.LANDING_ERROR] < 0.05  # the leader lands on its slot


def test_first_command_of_the_paper_law_is_hover() -> None:
    sim = SwarmSimulator("paper", seed=0)
    sim.step()
    np.testing.assert_allclose(sim.baseline_command[0], np.tile(sim.u_trim, (10, 1)), atol=1e-8)


def test_step_applies_eq13_and_integrates_the_position_error() -> None:
    sim = SwarmSimulator("paper", seed=0)
    rng = np.random.default_rng(0)
    sim.state[0] += rng.normal(scale=0.1, size=(10, 12))
    x0, xi0 = sim.state[0].copy(), sim.integrators[0].copy()
    sim.step()
    # eq. (13), absolute state fed back: u = u_trim + Ki xi - Kp x
    expected = sim.u_trim + xi0 @ sim.gains.ki.T - x0 @ sim.gains.kp.T
    np.testing.assert_allclose(sim.baseline_command[0], expected, rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(sim.command[0], sim.baseline_command[0])
    # references at t = 0: the leader's slot (2, 2) on the deck at the origin, altitude 10 m;
    # each follower its parent's measured position plus its Table II offset
    parents = sim.scenario.formation.parent_array
    expected_ref = x0[parents, X : Z + 1] + np.asarray(sim.scenario.formation.offsets)
    expected_ref[0] = (2.0, 2.0, 10.0)
    np.testing.assert_allclose(sim.reference[0, :, :3], expected_ref, atol=1e-12)
    np.testing.assert_allclose(sim.integrators[0], xi0 + sim.dt * (expected_ref - x0[:, X : Z + 1]), atol=1e-12)


# ------------------------------------------------------------------ batching and seeds


def test_batched_worlds_equal_one_world_runs() -> None:
    seeds = (5, 6, 7)
    batched = SwarmSimulator("rough_sea", 3, seed=seeds[0])
    np.testing.assert_array_equal(batched.seeds, seeds)
    n_steps = 5000  # past every touchdown, with landed drones riding the deck since
    for _ in range(n_steps):
        batched.step()
    assert batched.done.all()
    for w, seed in enumerate(seeds):
        single = SwarmSimulator("rough_sea", 1, seed=seed)
        for _ in range(n_steps):
            single.step()
        np.testing.assert_array_equal(batched.state[w], single.state[0])
        np.testing.assert_array_equal(batched.status[w], single.status[0])
        np.testing.assert_array_equal(batched.failure[w], single.failure[0])
        np.testing.assert_array_equal(batched.touchdown[w], single.touchdown[0])
        np.testing.assert_array_equal(batched.integrators[w], single.integrators[0])
        np.testing.assert_array_equal(batched.deck[w], single.deck[0])
    assert not np.array_equal(batched.state[0], batched.state[1])


def test_run_ends_each_world_when_it_is_done() -> None:
    # The same seed should give the same episode whatever the batch it runs in, including its
    # length and final state: a world that is done should not be stepped on while others fly.
    batched = SwarmSimulator("rough_sea", 3, seed=5)
    batched.run()
    for w, seed in enumerate((5, 6, 7)):
        single = SwarmSimulator("rough_sea", 1, seed=seed)
        single.run()
        assert batched.step_count[w] == single.step_count[0], (w, batched.step_count, single.step_count)
        np.testing.assert_array_equal(batched.state[w], single.state[0])


def test_resetting_one_world_gives_the_seeds_episode() -> None:
    sim = SwarmSimulator("rough_sea", 3, seed=5)
    for _ in range(50):
        sim.step()
    sim.reset(seeds=[6], worlds=[1])
    fresh = SwarmSimulator("rough_sea", 1, seed=6)
    np.testing.assert_array_equal(sim.state[1], fresh.state[0])
    np.testing.assert_array_equal(sim.deck[1], fresh.deck[0])
    assert sim.step_count.tolist() == [50, 0, 50]


def test_inactive_worlds_do_not_move() -> None:
    sim = SwarmSimulator("paper", 2, seed=0)
    before = sim.state.copy()
    sim.step(active=np.array([True, False]))
    assert not np.array_equal(sim.state[0], before[0])
    np.testing.assert_array_equal(sim.state[1], before[1])
    assert sim.step_count.tolist() == [1, 0]


# ------------------------------------------------------------------ contact and failures


@pytest.mark.parametrize(
    ("deck", "surface_velocity"),
    [
        (DeckConfig(velocity=(0.0, 0.0, 0.0), heave=()), lambda t: np.zeros(3)),
        (DeckConfig(), lambda t: np.array([0.5, 0.5, 0.1 * math.cos(0.1 * t)])),
    ],
    ids=["still_deck", "paper_deck"],
)
def test_touchdown_record_of_a_dropped_drone(deck: DeckConfig, surface_velocity) -> None:  # type: ignore[no-untyped-def]
    sim = SwarmSimulator(make_scenario("paper", deck=deck), seed=0)
    sim.state[0, 0, X : Z + 1] = (2.0, 2.0, 0.5)  # above the leader's slot, at rest
    command = hover_everyone(sim)
    command[0, 0, 0] = 0.0  # the leader falls freely
    for _ in range(100):
        sim.step(command, direct=True)
        if sim.status[0, 0] != FLYING:
            break
    assert sim.status[0, 0] == LANDED
    td = sim.touchdown[0, 0]
    t = td[Touchdown.TIME]
    z_deck = math.sin(0.1 * t) if deck.heave else 0.0
    # first control step whose end is at or below the deck
    assert 0.5 - G * t**2 / 2 <= z_deck < 0.5 - G * (t - 0.01) ** 2 / 2
    relative = np.array([0.0, 0.0, -G * t]) - surface_velocity(t)
    assert td[Touchdown.NORMAL_SPEED] == pytest.approx(-relative[2], abs=1e-9)
    assert td[Touchdown.TANGENTIAL_SPEED] == pytest.approx(math.hypot(relative[0], relative[1]), abs=1e-9)
    assert td[Touchdown.IMPACT_ENERGY] == pytest.approx(0.5 * MASS * relative @ relative, abs=1e-9)
    deck_xy = np.array([2.0, 2.0]) - np.asarray(deck.velocity[:2]) * t
    np.testing.assert_allclose(td[[Touchdown.DECK_X, Touchdown.DECK_Y]], deck_xy, atol=1e-9)
    assert td[Touchdown.LANDING_ERROR] == pytest.approx(math.dist(deck_xy, (2.0, 2.0)), abs=1e-9)
    assert td[Touchdown.TILT] == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_array_equal(sim.status[0, 1:], FLYING)


def test_a_drone_over_the_water_fails_with_water() -> None:
    sim = SwarmSimulator("paper", seed=0)
    deck_x = sim.deck[0, 0]
    assert deck_x + 80.0 > sim.scenario.deck.extent[1]  # beyond the deck's far edge
    sim.state[0, 5, X : Z + 1] = (deck_x + 80.0, 0.0, 0.05)
    command = hover_everyone(sim)
    command[0, 5, 0] = 0.0
    for _ in range(50):
        sim.step(command, direct=True)
        if sim.status[0, 5] != FLYING:
            break
    assert sim.status[0, 5] == FAILED
    assert FAILURE_REASONS[sim.failure[0, 5]] == "water"
    outcome = sim.outcomes(0)[5]
    assert outcome.failure == "water"
    assert not outcome.landed
    assert outcome.touchdown_time_s is None and outcome.impact_energy_j is None
    assert np.all(np.isnan(sim.touchdown[0, 5]))
    assert sim.status[0].tolist().count(FLYING) == 9


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        ({PHI: math.radians(70.0)}, "tilt_limit"),
        ({X: 250.0}, "out_of_arena"),
        ({Z: 61.0}, "out_of_arena"),
    ],
)
def test_failure_modes(change: dict[int, float], reason: str) -> None:
    sim = SwarmSimulator("paper", seed=0)
    for k, value in change.items():
        sim.state[0, 3, k] = value
    sim.step(hover_everyone(sim), direct=True)
    assert sim.status[0, 3] == FAILED
    assert sim.outcomes(0)[3].failure == reason
    assert sim.status[0].tolist().count(FLYING) == 9


def test_two_drones_closer_than_the_safe_distance_both_fail_with_collision() -> None:
    sim = SwarmSimulator("paper", seed=0)
    assert sim.scenario.contact.safe_distance == 1.0
    sim.state[0, 1, X : Z + 1] = sim.state[0, 0, X : Z + 1] + (0.5, 0.0, 0.0)
    sim.step(hover_everyone(sim), direct=True)
    assert [FAILURE_REASONS[c] for c in sim.failure[0, :2]] == ["collision", "collision"]
    np.testing.assert_array_equal(sim.status[0, :2], FAILED)
    np.testing.assert_array_equal(sim.status[0, 2:], FLYING)
    assert [o.failure for o in sim.outcomes(0)[:2]] == ["collision", "collision"]


def test_drones_just_beyond_the_safe_distance_do_not_collide() -> None:
    sim = SwarmSimulator("paper", seed=0)
    sim.state[0, 1, X : Z + 1] = sim.state[0, 0, X : Z + 1] + (0.0, 0.6, 0.85)  # 1.04 m apart
    sim.step(hover_everyone(sim), direct=True)
    np.testing.assert_array_equal(sim.status[0], FLYING)


def test_a_nan_residual_fails_the_drone_and_keeps_its_last_finite_state() -> None:
    sim = SwarmSimulator("paper", seed=0)
    residual = np.zeros((1, 10, 4))
    residual[0, 3, 0] = np.nan
    before = sim.state[0, 3].copy()
    sim.step(residual)
    assert sim.status[0, 3] == FAILED
    assert FAILURE_REASONS[sim.failure[0, 3]] == "non_finite_state"
    assert sim.outcomes(0)[3].failure == "non_finite_state"
    np.testing.assert_array_equal(sim.state[0, 3], before)
    for _ in range(10):
        sim.step(residual)
    assert np.all(np.isfinite(sim.state))
    np.testing.assert_array_equal(sim.state[0, 3], before)
    assert sim.status[0].tolist().count(FLYING) == 9


def test_still_flying_at_truncation_is_a_timeout() -> None:
    sim = SwarmSimulator(make_scenario("paper", max_time=1.0), seed=0)
    sim.run()
    assert sim.step_count[0] == 100
    assert sim.truncated[0] and not sim.done[0]
    assert {o.failure for o in sim.outcomes(0)} == {"timeout"}


# ------------------------------------------------------------------ residuals and set-points


def test_zero_residual_reproduces_the_baseline_exactly() -> None:
    baseline = SwarmSimulator("paper", seed=0)
    zero = SwarmSimulator("paper", seed=0)
    for _ in range(300):
        baseline.step()
        zero.step(np.zeros((1, 10, 4)), np.zeros((1, 10, 4)))
    np.testing.assert_array_equal(zero.state, baseline.state)
    np.testing.assert_array_equal(zero.command, baseline.command)
    np.testing.assert_array_equal(zero.integrators, baseline.integrators)


def test_a_thrust_residual_adds_to_the_command_and_changes_the_trajectory() -> None:
    baseline = SwarmSimulator("paper", seed=0)
    pushed = SwarmSimulator("paper", seed=0)
    residual = np.zeros((1, 10, 4))
    residual[..., 0] = 1.0  # N
    for _ in range(100):
        baseline.step()
        pushed.step(residual)
    np.testing.assert_array_equal(pushed.command, pushed.baseline_command + residual)
    assert np.all(pushed.state[0, :, Z] > baseline.state[0, :, Z] + 0.005)  # m, after 1 s


def test_a_setpoint_offset_moves_the_reference() -> None:
    sim = SwarmSimulator("paper", seed=0)
    setpoint = np.zeros((1, 10, 4))
    setpoint[0, :, 2] = 1.5
    sim.step(setpoint=setpoint)
    assert sim.reference[0, 0, 2] == pytest.approx(10.0 + 1.5)


@pytest.mark.parametrize("name", ["residual", "setpoint"])
def test_inputs_of_the_wrong_shape_raise_value_error(name: str) -> None:
    sim = SwarmSimulator("paper", seed=0)
    with pytest.raises(ValueError, match=rf"{name}: expected shape \(1, 10, 4\), got \(10, 4\)"):
        sim.step(**{name: np.zeros((10, 4))})


# ------------------------------------------------------------------ energies


def test_energies_at_the_start_are_potential_only() -> None:
    ke, pe = SwarmSimulator("paper", 2, seed=0).swarm_energies()
    np.testing.assert_array_equal(ke, [0.0, 0.0])
    np.testing.assert_allclose(pe, 10 * MASS * G * 10.0, rtol=1e-15)  # ten drones at 10 m: 784.8 J


def test_energies_are_half_m_v_squared_and_m_g_z_summed() -> None:
    sim = SwarmSimulator("rough_sea", 2, seed=3)
    for _ in range(1800):
        sim.step()
    quad = sim.scenario.quad
    inertial_velocity = dynamics(sim.state, hover_control(quad), params=quad)[..., X : Z + 1]
    ke, pe = sim.swarm_energies()
    speed_squared = np.sum(inertial_velocity**2, axis=-1)
    assert np.all(speed_squared.sum(axis=1) > 1.0)  # the swarm is moving
    np.testing.assert_allclose(ke, [0.5 * MASS * speed_squared[w].sum() for w in range(2)], rtol=1e-12)
    np.testing.assert_allclose(pe, [MASS * G * sim.state[w, :, Z].sum() for w in range(2)], rtol=1e-12)


def test_parallel_step_equals_serial_step() -> None:
    # the same source compiled with numba.prange over worlds: bit-identical results
    rng = np.random.default_rng(0)
    serial = SwarmSimulator("rough_sea", 8, seed=3)
    parallel = SwarmSimulator("rough_sea", 8, seed=3, parallel=True)
    for _ in range(400):
        residual = rng.normal(0.0, 0.3, (8, 10, 4))
        serial.step(residual)
        parallel.step(residual)
    np.testing.assert_array_equal(serial.state, parallel.state)
    np.testing.assert_array_equal(serial.status, parallel.status)
    np.testing.assert_array_equal(serial.touchdown, parallel.touchdown)


# ------------------------------------------------------------------ a failed parent's followers


def orphaned_run(on_parent_failure: str, fail_at_s: float = 5.0) -> SwarmSimulator:
    """The paper's scenario on the tracking law, f1 (drone 1; children f3, f4, f5, grandchild f8)
    failing at ``fail_at_s``, run to the end."""
    base = make_scenario("paper")
    sc = base.replace(formation=dataclasses.replace(base.formation, on_parent_failure=on_parent_failure))
    sim = SwarmSimulator(sc, law="tracking", seed=0)
    sim.run(max_steps=round(fail_at_s / sim.dt))
    sim.status[0, 1], sim.failure[0, 1] = FAILED, Failure.COLLISION
    sim.run()
    return sim


ORPHANS = [3, 4, 5, 8]


def test_a_follower_of_a_failed_parent_rejoins_and_lands_on_its_slot(tracking_landing: SwarmSimulator) -> None:
    sim = orphaned_run("rejoin")
    assert sim.status[0, 1] == FAILED
    assert np.all(sim.status[0, ORPHANS] == LANDED)
    # on the slot, and no farther from it than in the intact formation: an orphan's reference
    # chain is one measured position shorter (the failed parent's reference, not its position)
    error = sim.touchdown[0, ORPHANS, Touchdown.LANDING_ERROR]
    intact = tracking_landing.touchdown[0, ORPHANS, Touchdown.LANDING_ERROR]
    assert np.all(error <= intact + 0.01)
    assert np.all(error <= SafetyThresholds().on_slot_error_m)


def test_rejoining_followers_track_the_failed_parents_reference() -> None:
    base = make_scenario("paper")
    sc = base.replace(formation=dataclasses.replace(base.formation, on_parent_failure="rejoin"))
    sim = SwarmSimulator(sc, law="tracking", seed=0)
    sim.run(max_steps=500)
    sim.status[0, 1] = FAILED
    leader = sim.state[0, 0, 9:12].copy()  # the positions the step's references start from
    sim.step()
    ref, off = sim.reference[0, :, :3], sim.offsets
    # f1's formation reference: the leader's (measured = true) position plus f1's offset
    np.testing.assert_array_equal(ref[1], leader + off[1])
    for child in (3, 4, 5):
        np.testing.assert_array_equal(ref[child], ref[1] + off[child])


def test_holding_followers_of_a_failed_parent_hover_until_the_time_limit() -> None:
    sim = orphaned_run("hold")
    # the paper's rule: the last known position of f1 plus the offset, a point the deck leaves behind
    assert np.all(sim.status[0, ORPHANS] == FLYING)
    assert sim.truncated[0]
    assert {o.failure for o in sim.outcomes(0) if o.id in {f"drone_{i}" for i in ORPHANS}} == {"timeout"}


def test_the_realism_presets_rejoin_and_the_paper_presets_hold() -> None:
    assert make_scenario("sea_state_4").formation.on_parent_failure == "rejoin"
    assert make_scenario("sea_state_6").formation.on_parent_failure == "rejoin"
    assert make_scenario("paper").formation.on_parent_failure == "hold"
    assert make_scenario("rough_sea").formation.on_parent_failure == "hold"


# ------------------------------------------------------------------ the touchdown sink


def test_the_altitude_step_aims_the_touchdown_sink_below_the_deck() -> None:
    base = make_scenario("paper")
    sc = base.replace(formation=dataclasses.replace(base.formation, touchdown_sink_m=0.5))
    sim = SwarmSimulator(sc, seed=0)
    fp, slot = sim.params.formation, sim.slots[0]
    deck_z = deck_point(sim.deck[0], slot[0], slot[1])[2]
    before = leader_reference(sim.deck[0], 14.99, 10.0, slot[0], slot[1], fp, sim.dt)
    after = leader_reference(sim.deck[0], 15.0, 10.0, slot[0], slot[1], fp, sim.dt)
    assert before[2] == sc.formation.initial_altitude_reference
    assert after[2] == pytest.approx(deck_z - 0.5, abs=1e-12)


def test_a_touchdown_sink_brings_the_paper_swarm_down_sooner_and_as_softly(paper_landing: SwarmSimulator) -> None:
    base = make_scenario("paper")
    sim = SwarmSimulator(base.replace(formation=dataclasses.replace(base.formation, touchdown_sink_m=0.1)), seed=0)
    sim.run()
    assert np.all(sim.status[0] == LANDED)
    sunk, level = sim.touchdown[0], paper_landing.touchdown[0]
    assert np.all(sunk[:, Touchdown.TIME] < level[:, Touchdown.TIME])
    assert np.all(sunk[:, Touchdown.NORMAL_SPEED] <= SafetyThresholds().safe_normal_speed_mps)


def test_the_touchdown_sink_is_off_but_in_the_real_sea_presets_and_not_negative() -> None:
    assert FormationConfig().touchdown_sink_m == 0.0
    assert (
        make_scenario("paper").formation.touchdown_sink_m == make_scenario("rough_sea").formation.touchdown_sink_m == 0
    )
    assert (
        make_scenario("sea_state_4").formation.touchdown_sink_m
        == make_scenario("sea_state_6").formation.touchdown_sink_m
    )
    assert make_scenario("sea_state_6").formation.touchdown_sink_m == 0.1
    with pytest.raises(ConfigError, match=r"touchdown_sink_m: expected .*got -0.5"):
        dataclasses.replace(FormationConfig(), touchdown_sink_m=-0.5)


def test_a_follower_low_over_the_deck_with_its_parent_down_aims_the_sink_below_itself() -> None:
    base = make_scenario("paper")
    sink = 0.1
    sim = SwarmSimulator(base.replace(formation=dataclasses.replace(base.formation, touchdown_sink_m=sink)), seed=0)
    parents, checked = sim.parents, 0
    while not sim.done[0] and checked == 0:
        before, below = sim.state[0].copy(), sim.world.below[0, :, 2].copy()
        status = sim.status[0].copy()
        sim.step()
        for i in range(1, sim.n_drones):
            p = parents[i]
            if status[i] == FLYING and status[p] == LANDED and below[i] < FINAL_DESCENT_HEIGHT_M:
                expected = min(before[p, Z] + sim.offsets[i, 2], before[i, Z] - sink)
                assert sim.reference[0, i, 2] == expected
                checked += 1
    assert checked > 0

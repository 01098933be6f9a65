"""Observations: each feature against the physical quantity it scales, on hand-set simulator arrays.

The task's simulator arrays (drone states, deck pose, altitude filter, step count, LQR-I
command) are overwritten by hand, then :meth:`LandingTask.observe` is compared with the
quantity each feature of :data:`OBS_FEATURES` stands for, divided by its scale (written out
here, so that a changed scale fails a test).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from swarm_env.physics.deck import DeckConfig, deck_kinematics_into
from swarm_env.rl.observations import OBS_DIM, OBS_FEATURES, OBS_LIMIT
from swarm_env.rl.task import LandingTask, TaskConfig
from swarm_env.swarm.formation import FormationConfig
from swarm_env.swarm.scenario import ScenarioConfig, make_scenario

IDX = {name: k for k, (name, _, _) in enumerate(OBS_FEATURES)}
X, Y, Z = 9, 10, 11  # state columns of the position
VX, VY, VZ, WX, WY, WZ, THETA, PHI, PSI = range(9)
HOVER = 0.8 * 9.81  # Table I: m g, N
#: paper formation (Table II): the followers' parents and depths in the tree
PARENTS = (-1, 0, 0, 1, 1, 1, 2, 2, 4, 6)
LEVELS = (0, 1, 1, 2, 2, 2, 2, 2, 3, 3)


def close(actual: float, expected: float) -> None:
    """Equal to float32 rounding."""
    assert actual == pytest.approx(expected, rel=1e-6, abs=1e-7)


def still_deck_scenario(formation: FormationConfig | None = None) -> ScenarioConfig:
    """The paper's scenario with a deck at rest at the origin (no translation, no heave)."""
    return ScenarioConfig(
        name="still", deck=DeckConfig(velocity=(0.0, 0.0, 0.0), heave=()), formation=formation or FormationConfig()
    )


def make_task(formation: FormationConfig | None = None, baseline: str = "paper") -> LandingTask:
    task = LandingTask(TaskConfig(still_deck_scenario(formation), baseline=baseline), 1)  # type: ignore[arg-type]
    # every drone level and at rest, far from one another (so that neighbours are the ones a test places)
    s = task.sim.state[0]
    s[:] = 0.0
    s[:, X] = -500.0 - 60.0 * np.arange(task.n_drones)
    s[:, Z] = 10.0
    return task


def set_deck(
    task: LandingTask,
    *,
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0),
    heave: tuple[float, float] = (0.0, 0.0),
    roll: tuple[float, float] = (0.0, 0.0),
    pitch: tuple[float, float] = (0.0, 0.0),
) -> None:
    """Write a deck pose into world 0: each of heave, roll, pitch as (value, rate) at t = 0.

    A term ``a sin(t + phase)`` with ``a = hypot(value, rate)`` and ``phase = atan2(value, rate)``
    has that value and that rate at t = 0.
    """
    waves = np.zeros((3, 1, 3))
    for dof, (value, rate) in enumerate((heave, roll, pitch)):
        waves[dof, 0] = (math.hypot(value, rate), 1.0, math.atan2(value, rate))
    deck_kinematics_into(0.0, np.array(origin, dtype=float), np.array(velocity, dtype=float), waves, task.sim.deck[0])


def obs_of(task: LandingTask, drone: int) -> dict[str, float]:
    obs = task.observe()
    assert obs.shape == (1, task.n_drones, OBS_DIM) and obs.dtype == np.float32
    return {name: float(obs[0, drone, k]) for name, k in IDX.items()}


def test_feature_table() -> None:
    assert len(OBS_FEATURES) == OBS_DIM == 37
    assert OBS_LIMIT == 10.0
    assert len(set(IDX)) == OBS_DIM


# ------------------------------------------------------------------ own motion


def test_body_velocity_rates_and_attitude_are_scaled() -> None:
    task = make_task()
    task.sim.state[0, 3, 0:9] = (1.5, -2.0, 0.5, 0.4, -0.2, 0.1, 0.05, -0.1, 0.3)
    o = obs_of(task, 3)
    close(o["vx"], 1.5 / 5.0)
    close(o["vy"], -2.0 / 5.0)
    close(o["vz"], 0.5 / 5.0)
    close(o["wx"], 0.4 / 2.0)
    close(o["wy"], -0.2 / 2.0)
    close(o["wz"], 0.1 / 2.0)
    close(o["theta"], 0.05 / 0.5)
    close(o["phi"], -0.1 / 0.5)
    close(o["psi"], 0.3 / 0.5)


# ------------------------------------------------------------------ the slot and the deck


def test_a_drone_3_m_east_of_its_slot() -> None:
    task = make_task()
    set_deck(task)
    slot = task.sim.slots[1]  # (9, 2): Table II's 7 m from the leader's (2, 2)
    np.testing.assert_array_equal(slot, [9.0, 2.0])
    task.sim.state[0, 1, X:] = (slot[0] + 3.0, slot[1], 5.0)
    o = obs_of(task, 1)
    close(o["slot_dx"], 0.3)
    close(o["slot_dy"], 0.0)
    close(o["height"], 5.0 / 10.0)
    assert task.slot_distance[0, 1] == pytest.approx(3.0, abs=1e-12)


def test_slot_offsets_are_in_deck_coordinates_of_a_moved_deck() -> None:
    task = make_task()
    set_deck(task, origin=(10.0, -4.0, 1.5), velocity=(0.5, 0.5, 0.0))
    slot = task.sim.slots[1]
    # 2 m south and 4 m above the slot on a deck whose origin is at (10, -4, 1.5)
    task.sim.state[0, 1, X:] = (10.0 + slot[0], -4.0 + slot[1] - 2.0, 1.5 + 4.0)
    o = obs_of(task, 1)
    close(o["slot_dx"], 0.0)
    close(o["slot_dy"], -0.2)
    close(o["height"], 0.4)
    assert task.slot_distance[0, 1] == pytest.approx(2.0, abs=1e-12)


def test_a_deck_rolled_2_degrees() -> None:
    task = make_task()
    roll = math.radians(2.0)
    set_deck(task, roll=(roll, 0.0))
    # positive roll tilts the deck's y axis up: 12 m north of the axis the surface is 12 tan(2 deg) higher
    task.sim.state[0, 1, X:] = (9.0, 12.0, 5.0)
    o = obs_of(task, 1)
    close(o["deck_roll"], roll / 0.1)  # 0.349
    close(o["deck_pitch"], 0.0)
    close(o["height"], (5.0 - 12.0 * math.tan(roll)) / 10.0)
    close(o["slot_dy"], (12.0 / math.cos(roll) - 2.0) / 10.0)  # along the tilted deck
    close(o["slot_dx"], 0.0)


def test_a_deck_pitched_1_5_degrees() -> None:
    task = make_task()
    pitch = math.radians(1.5)
    set_deck(task, pitch=(pitch, 0.0))
    # positive pitch tilts the deck's x axis down: 30 m east the surface is 30 tan(1.5 deg) lower
    task.sim.state[0, 4, X:] = (30.0, 2.0, 5.0)
    o = obs_of(task, 4)
    close(o["deck_pitch"], pitch / 0.1)
    close(o["deck_roll"], 0.0)
    close(o["height"], (5.0 + 30.0 * math.tan(pitch)) / 10.0)
    close(o["slot_dx"], (30.0 / math.cos(pitch) - task.sim.slots[4, 0]) / 10.0)


def test_height_and_slot_offsets_on_a_rolled_and_pitched_deck() -> None:
    # the deck point below the drone from R = Ry(pitch) Rx(roll), solved independently of the kernel
    task = make_task()
    roll, pitch, origin = math.radians(2.0), math.radians(-1.5), np.array([3.0, -1.0, 0.7])
    set_deck(task, origin=tuple(origin), roll=(roll, 0.0), pitch=(pitch, 0.0))
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    rot = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]]) @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    pos = np.array([25.0, 8.0, 6.0])
    task.sim.state[0, 5, X:] = pos
    dxy = np.linalg.solve(rot[:2, :2], pos[:2] - origin[:2])
    z_surface = origin[2] + rot[2, :2] @ dxy
    o = obs_of(task, 5)
    close(o["slot_dx"], (dxy[0] - task.sim.slots[5, 0]) / 10.0)
    close(o["slot_dy"], (dxy[1] - task.sim.slots[5, 1]) / 10.0)
    close(o["height"], (pos[2] - z_surface) / 10.0)


def test_deck_velocity_below_the_drone_and_vertical_speed_relative_to_it() -> None:
    task = make_task()
    # translating at (0.5, 0.5, 0), heaving up at 0.4 m/s, rolling at 0.05 rad/s (level at this instant)
    set_deck(task, velocity=(0.5, 0.5, 0.0), heave=(0.0, 0.4), roll=(0.0, 0.05))
    # drone 2 at y = 6 m, descending at 1 m/s (body z points down)
    task.sim.state[0, 2, X:] = (-5.0, 6.0, 3.0)
    task.sim.state[0, 2, VZ] = 1.0
    o = obs_of(task, 2)
    deck_vz = 0.4 + 0.05 * 6.0  # heave rate plus roll rate times the lever arm along y
    close(o["deck_vx"], 0.5 / 2.0)
    close(o["deck_vy"], 0.5 / 2.0)
    close(o["deck_vz"], deck_vz / 2.0)
    close(o["rel_vz"], (-1.0 - deck_vz) / 2.0)
    close(o["vz"], 1.0 / 5.0)  # the body velocity itself, z down


def test_a_pitching_deck_moves_down_ahead_of_its_axis() -> None:
    task = make_task()
    set_deck(task, pitch=(0.0, 0.02))
    task.sim.state[0, 3, X:] = (10.0, 2.0, 3.0)
    o = obs_of(task, 3)
    close(o["deck_vz"], -0.02 * 10.0 / 2.0)  # 0.2 m/s down 10 m ahead
    close(o["deck_vx"], 0.0)
    close(o["rel_vz"], 0.2 / 2.0)  # a hovering drone rises relative to it


def test_vertical_speed_of_a_tilted_drone_is_inertial() -> None:
    # pitched 10 deg nose up (theta > 0) and flying forward at 2 m/s in the body frame: climbs at 2 sin(10 deg)
    task = make_task()
    set_deck(task)
    theta = math.radians(10.0)
    task.sim.state[0, 6, [VX, THETA]] = (2.0, theta)
    task.sim.state[0, 6, X:] = (-20.0, 2.0, 4.0)
    o = obs_of(task, 6)
    close(o["rel_vz"], 2.0 * math.sin(theta) / 2.0)


# ------------------------------------------------------------------ the formation


def test_leader_tracks_its_slot_at_the_filtered_altitude() -> None:
    task = make_task()
    set_deck(task, origin=(1.0, -3.0, 0.5), velocity=(0.5, 0.25, 0.0), heave=(0.0, 0.1))
    task.sim.altitude_filter[0] = 7.0
    task.sim.state[0, 0, X:] = (0.0, 0.0, 10.0)
    o = obs_of(task, 0)
    # the leader's slot (2, 2) on a level deck with its origin at (1, -3): world (3, -1)
    close(o["ref_err_x"], 3.0 / 10.0)
    close(o["ref_err_y"], -1.0 / 10.0)
    close(o["ref_err_z"], -3.0 / 10.0)
    # the leader's "parent" velocity is the deck's at its slot
    close(o["parent_vx"], 0.5 / 5.0)
    close(o["parent_vy"], 0.25 / 5.0)
    close(o["parent_vz"], 0.1 / 5.0)


@pytest.mark.parametrize(("baseline", "offset_x"), [("paper", 9.0), ("tracking", 7.0)])
def test_follower_tracks_its_parent_plus_the_laws_offset(baseline: str, offset_x: float) -> None:
    # drone 1's parent is the leader; Table II's offset is 9 m, the tracking law keeps the 7 m spacing
    task = make_task(baseline=baseline)
    set_deck(task)
    task.sim.state[0, 0, X:] = (0.0, 1.0, 10.0)
    task.sim.state[0, 1, X:] = (6.0, 0.0, 12.0)
    o = obs_of(task, 1)
    close(o["ref_err_x"], (offset_x - 6.0) / 10.0)
    close(o["ref_err_y"], 1.0 / 10.0)
    close(o["ref_err_z"], -2.0 / 10.0)


def test_parent_velocity_is_the_parents_inertial_velocity() -> None:
    task = make_task()
    set_deck(task)
    # the leader yawed 90 deg, flying forward at 1 m/s and descending at 1 m/s (body z down): north and down
    task.sim.state[0, 0, [VX, VZ, PSI]] = (1.0, 1.0, math.pi / 2)
    o1, o2 = obs_of(task, 1), obs_of(task, 2)
    for o in (o1, o2):
        close(o["parent_vx"], 0.0)
        close(o["parent_vy"], 1.0 / 5.0)
        close(o["parent_vz"], -1.0 / 5.0)
    # drone 3's parent is drone 1, at rest
    o3 = obs_of(task, 3)
    assert (o3["parent_vx"], o3["parent_vy"], o3["parent_vz"]) == (0.0, 0.0, 0.0)


def test_two_nearest_neighbours() -> None:
    task = make_task()
    set_deck(task)
    s = task.sim.state[0]
    s[4, X:] = (50.0, 5.0, 10.0)
    s[5, X:] = (53.0, 1.0, 12.0)  # 5.39 m away
    s[6, X:] = (48.0, 8.0, 9.0)  # 3.74 m away: the nearest
    s[7, X:] = (44.0, 5.0, 10.0)  # 6 m away: third, not observed
    o = obs_of(task, 4)
    close(o["nb1_dx"], -0.2)
    close(o["nb1_dy"], 0.3)
    close(o["nb1_dz"], -0.1)
    close(o["nb2_dx"], 0.3)
    close(o["nb2_dy"], -0.4)
    close(o["nb2_dz"], 0.2)
    o6 = obs_of(task, 6)  # from drone 6: drone 4 (3.74 m), then drone 7 (5 m)
    close(o6["nb1_dx"], 0.2)
    close(o6["nb2_dx"], -0.4)
    close(o6["nb2_dy"], -0.3)
    close(o6["nb2_dz"], 0.1)


def test_a_pair_has_one_neighbour_observed_twice() -> None:
    formation = FormationConfig(parents=(-1, 0), initial_positions=((0.0, 0.0, 10.0), (7.0, 0.0, 10.0)),
                                offsets=((0.0, 0.0, 0.0), (7.0, 0.0, 0.0)))  # fmt: skip
    task = make_task(formation)
    set_deck(task)
    task.sim.state[0, :, X:] = ((0.0, 0.0, 10.0), (3.0, -4.0, 11.0))
    o = obs_of(task, 0)
    for prefix in ("nb1", "nb2"):
        close(o[f"{prefix}_dx"], 0.3)
        close(o[f"{prefix}_dy"], -0.4)
        close(o[f"{prefix}_dz"], 0.1)


def test_a_lone_drone_has_no_neighbour_offset() -> None:
    formation = FormationConfig(parents=(-1,), initial_positions=((0.0, 0.0, 10.0),), offsets=((0.0, 0.0, 0.0),))
    task = make_task(formation)
    set_deck(task)
    o = obs_of(task, 0)
    assert all(o[f"nb{k}_d{c}"] == 0.0 for k in (1, 2) for c in "xyz")


def test_role_and_level() -> None:
    task = make_task()
    obs = task.observe()[0]
    np.testing.assert_array_equal(task.sim.parents, PARENTS)
    np.testing.assert_array_equal(obs[:, IDX["is_leader"]], [1.0] + [0.0] * 9)
    np.testing.assert_allclose(obs[:, IDX["level"]], np.array(LEVELS) / 3.0, rtol=1e-6)


# ------------------------------------------------------------------ the LQR-I command and the clock


def test_lqri_command_features() -> None:
    task = make_task()
    # at reset the last command is hover: thrust feature 0
    np.testing.assert_array_equal(task.observe()[0, :, IDX["lqri_thrust"]], 0.0)
    task.sim.baseline_command[0, 2] = (1.1 * HOVER, 0.01, -0.02, 0.005)
    task.sim.baseline_command[0, 3] = (0.0, 0.0, 0.0, 0.0)
    o2, o3 = obs_of(task, 2), obs_of(task, 3)
    close(o2["lqri_thrust"], 0.1)
    close(o2["lqri_mx"], 0.01 / 0.05)
    close(o2["lqri_my"], -0.02 / 0.05)
    close(o2["lqri_mz"], 0.005 / 0.05)
    close(o3["lqri_thrust"], -1.0)  # no thrust at all


def test_lqri_command_is_the_baseline_not_the_applied_input() -> None:
    task = make_task()
    task.sim.command[0, 2] = (2.0 * HOVER, 0.3, 0.3, 0.3)  # what a residual added; not observed
    o = obs_of(task, 2)
    assert (o["lqri_thrust"], o["lqri_mx"], o["lqri_my"], o["lqri_mz"]) == (0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize(("steps", "expected"), [(0, -15.0 / 30.0), (1500, 0.0), (2000, 5.0 / 30.0), (9000, 2.5)])
def test_time_since_the_landing_command(steps: int, expected: float) -> None:
    task = make_task()  # landing command at 15 s, control period 0.01 s
    task.sim.step_count[0] = steps
    obs = task.observe()[0, :, IDX["t_since_land_cmd"]]
    np.testing.assert_allclose(obs, expected, rtol=1e-6, atol=1e-7)


def test_time_since_the_landing_command_follows_the_formation() -> None:
    task = make_task(FormationConfig(landing_command_time=5.0))
    task.sim.step_count[0] = 100
    close(obs_of(task, 0)["t_since_land_cmd"], (1.0 - 5.0) / 30.0)


# ------------------------------------------------------------------ clipping and non-finite values


def test_features_are_clipped_and_nan_becomes_zero() -> None:
    task = make_task()
    s = task.sim.state[0, 1]
    s[[VX, VY, WX, WY, WZ]] = (100.0, -1e3, math.nan, math.inf, -math.inf)
    o = obs_of(task, 1)
    assert o["vx"] == OBS_LIMIT  # 20 clipped
    assert o["vy"] == -OBS_LIMIT
    assert o["wx"] == 0.0  # NaN
    assert o["wy"] == OBS_LIMIT  # +inf
    assert o["wz"] == -OBS_LIMIT  # -inf
    assert np.all(np.isfinite(task.observe()))
    assert np.all(np.abs(task.observe()) <= OBS_LIMIT)


def test_a_non_finite_drone_gives_finite_observations_to_all() -> None:
    task = make_task()
    task.sim.state[0, 0, :] = math.nan  # the leader: parent of drones 1 and 2, a neighbour to all
    obs = task.observe()
    assert np.all(np.isfinite(obs))
    assert np.all(np.abs(obs) <= OBS_LIMIT)
    np.testing.assert_array_equal(obs[0, 0, IDX["vx"] : IDX["psi"] + 1], 0.0)


def test_far_drone_clips_its_offsets() -> None:
    task = make_task()
    set_deck(task)
    task.sim.state[0, 1, X:] = (9.0 + 250.0, 2.0, 150.0)  # 250 m east of its slot, 150 m up
    o = obs_of(task, 1)
    assert o["slot_dx"] == OBS_LIMIT
    assert o["height"] == OBS_LIMIT
    assert task.slot_distance[0, 1] == pytest.approx(250.0)  # the distance itself is not clipped


# ------------------------------------------------------------------ worlds


def test_observe_fills_only_the_listed_worlds() -> None:
    task = LandingTask(TaskConfig(still_deck_scenario()), 2)
    full = task.observe()
    out = np.full_like(full, 7.0)
    task.observe(worlds=np.array([1]), out=out)
    np.testing.assert_array_equal(out[1], full[1])
    np.testing.assert_array_equal(out[0], 7.0)


def test_slot_distances_without_features() -> None:
    task = make_task()
    set_deck(task)
    task.sim.state[0, 1, X:] = (12.0, 6.0, 5.0)  # (3, 4) from its slot (9, 2)
    out = np.full((1, task.n_drones, OBS_DIM), 7.0, dtype=np.float32)
    task.observe(out=out, features=False)
    assert task.slot_distance[0, 1] == pytest.approx(5.0, abs=1e-12)
    np.testing.assert_array_equal(out, 7.0)  # untouched


# ------------------------------------------------------------------ the formation reference is the controller's

FAILED, LANDED = 2, 1  # Status


def flying_task(*, rejoin: bool = False, sink: float = 0.0, action_mode: str = "residual") -> LandingTask:
    """The paper's scenario 1 s into the approach (100 steps), with the given formation rules."""
    base = make_scenario("paper")
    formation = dataclasses.replace(
        base.formation, on_parent_failure="rejoin" if rejoin else "hold", touchdown_sink_m=sink
    )
    task = LandingTask(TaskConfig(base.replace(formation=formation), action_mode=action_mode), 1)  # type: ignore[arg-type]
    task.reset(seeds=0)
    zero = np.zeros((1, task.n_drones, 4))
    for _ in range(100):
        task.step(zero)
    return task


def observed_and_tracked(task: LandingTask, action: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Each drone's formation reference as observed now (``ref_err`` plus the sensed position), and
    as the next step's controller tracks it (its reference, less the set-point offset for a drone
    that flies; NaN where the controller computed none: a landed drone, or a failed one that nobody rejoins)."""
    sim = task.sim
    obs = task.observe()
    observed = obs[0, :, 9:12].astype(np.float64) * 10.0 + sim.measured_state[0, :, 9:12]
    inputs = task.simulator_inputs(np.zeros((1, task.n_drones, 4)) if action is None else action)
    flying = sim.status[0] == 0
    sim.reference[:] = np.nan  # a rejoining child reads its failed parent's, computed first in the step
    task.advance(inputs)
    tracked = sim.reference[0, :, :3].copy()
    if inputs.setpoint is not None:  # a flying drone's reference includes it, a failed one's not
        tracked[flying] -= inputs.setpoint[0, flying, :3]
    return observed, tracked


def position(task: LandingTask, drone: int) -> np.ndarray:
    return task.sim.measured_state[0, drone, 9:12].copy()


def offset(task: LandingTask, drone: int) -> np.ndarray:
    return task.sim.world.offsets[0, drone].copy()


def assert_same_reference(observed: np.ndarray, tracked: np.ndarray, drones: list[int]) -> None:
    """Equal to the observation's float32 rounding (ref_err is at most 100 m: ~1e-5 m)."""
    np.testing.assert_allclose(observed[drones], tracked[drones], rtol=0, atol=1e-4)


def test_the_issues_case_rejoin_after_the_parent_failed_and_moved() -> None:
    # issue 22: the controller's error for drone_3 was [4, 0, 0] m, the observed one [32, 0, -10]
    task = flying_task(rejoin=True)
    task.sim.status[0, 1] = FAILED
    task.sim.state[0, 1, X] += 30.0
    expected = observed_and_tracked(flying_task(rejoin=True))[0][1] + offset(task, 3)  # f1's reference, intact
    observed, tracked = observed_and_tracked(task)
    assert_same_reference(observed, tracked, list(range(10)))
    np.testing.assert_allclose(observed[3], expected, atol=1e-4)
    assert abs(observed[3][0] - position(task, 3)[0]) < 5.0  # not the 30 m the failed f1 moved


def test_hold_a_failed_parents_followers_track_where_it_is() -> None:
    task = flying_task()
    task.sim.status[0, 1] = FAILED
    task.sim.state[0, 1, X] += 30.0
    f1 = position(task, 1)
    observed, tracked = observed_and_tracked(task)
    flying = [0, *range(2, 10)]
    assert_same_reference(observed, tracked, flying)
    assert np.isnan(tracked[1]).all()  # a failed drone that nobody rejoins has no reference
    for child in (3, 4, 5):
        np.testing.assert_allclose(observed[child], f1 + offset(task, child), atol=1e-4)


def test_rejoin_through_two_failed_levels_and_a_failed_leader() -> None:
    task = flying_task(rejoin=True)
    task.sim.status[0, [0, 1, 4]] = FAILED  # the leader, f1 and f1's child f4 (f8's parent)
    task.sim.state[0, [0, 1, 4], Z] -= 5.0
    f2 = position(task, 2)
    observed, tracked = observed_and_tracked(task)
    assert_same_reference(observed, tracked, list(range(10)))  # failed drones keep a reference for their children
    leader = observed[0]
    np.testing.assert_allclose(leader[:2], tracked[0][:2])
    np.testing.assert_allclose(observed[1], leader + offset(task, 1), atol=1e-4)
    np.testing.assert_allclose(observed[8], leader + offset(task, 1) + offset(task, 4) + offset(task, 8), atol=1e-4)
    np.testing.assert_allclose(observed[2], leader + offset(task, 2), atol=1e-4)
    np.testing.assert_allclose(observed[6], f2 + offset(task, 6), atol=1e-4)  # f2 flies


@pytest.mark.parametrize("rejoin", [False, True])
def test_a_landed_parents_followers_track_its_position(rejoin: bool) -> None:
    task = flying_task(rejoin=rejoin)
    task.sim.status[0, 1] = LANDED
    f1 = position(task, 1)
    observed, tracked = observed_and_tracked(task)
    assert_same_reference(observed, tracked, [0, *range(2, 10)])
    assert np.isnan(tracked[1]).all()  # a landed drone is no longer controlled
    np.testing.assert_allclose(observed[3], f1 + offset(task, 3), atol=1e-4)


@pytest.mark.parametrize(("height", "sinks"), [(0.3, True), (2.0, False)])
def test_the_touchdown_sink_of_a_follower_low_over_the_deck(height: float, sinks: bool) -> None:
    task = flying_task(sink=0.1)
    task.sim.status[0, 1] = LANDED
    task.sim.state[0, 3, Z] = task.sim.state[0, 1, Z]  # level with its landed parent: the sink is lower
    task.sim.world.below[0, 3, 2] = height  # as the last contact check found it
    f1, f3 = position(task, 1), position(task, 3)
    observed, tracked = observed_and_tracked(task)
    assert_same_reference(observed, tracked, [0, *range(2, 10)])
    expected_z = f3[2] - 0.1 if sinks else f1[2] + offset(task, 3)[2]
    assert observed[3][2] == pytest.approx(expected_z, abs=1e-4)
    np.testing.assert_allclose(observed[3][:2], (f1 + offset(task, 3))[:2], atol=1e-4)


def test_set_point_actions_move_the_tracked_point_not_the_observed_reference() -> None:
    task = flying_task(rejoin=True, action_mode="setpoint")
    task.sim.status[0, 1] = FAILED
    before = task.observe()[0, :, 9:12] * 10.0 + task.sim.measured_state[0, :, 9:12]
    action = np.random.default_rng(1).uniform(-1.0, 1.0, (1, task.n_drones, 4))
    observed, tracked = observed_and_tracked(task, action)
    np.testing.assert_allclose(observed, before, atol=1e-4)  # the last action's offsets are not in it
    assert_same_reference(observed, tracked, list(range(10)))
    assert np.all(np.abs(task.sim.reference[0, 2:, :3] - tracked[2:]) > 1e-3)  # the offsets were applied


def test_a_drone_the_recovery_has_taken_over_observes_its_station_and_descent() -> None:
    # issue 19: with the recovery procedure on, the controller tracks the hold-off station and the
    # descent (recovery_reference), not the formation; the observed ref_err must say the same
    base = make_scenario("sea_state_4")
    assert base.recovery.enabled
    # ideal deck sensing: with it on, the next step senses the deck anew (a fresh noise sample),
    # which no observation taken before it can know; the rule is the same
    base = base.replace(deck_sensing=type(base.deck_sensing)())
    task = LandingTask(TaskConfig(base), 1)  # type: ignore[arg-type]
    task.reset(seeds=0)
    zero = np.zeros((1, task.n_drones, 4))
    taken_over = np.zeros(task.n_drones, dtype=bool)
    for _ in range(3000):  # 30 s: every drone at its station, the first ones cleared and descending
        task.step(zero)
        taken_over |= task.sim.world.recovery[0, :, 0] > 0.0
        if taken_over.all():
            break
    assert taken_over.any()
    observed, tracked = observed_and_tracked(task)
    flying = [i for i in range(task.n_drones) if task.sim.status[0, i] == 0]
    assert flying
    assert_same_reference(observed, tracked, flying)

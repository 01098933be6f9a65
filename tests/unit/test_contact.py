"""The compliant-feet contact model against known answers (swarm_env.physics.contact).

Every case runs the compiled contact alone (:func:`integrate_on_deck`: one drone, still air, a
given input) on a still deck, or on the deck of a ``sea_state_4`` episode.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm_env.errors import ConfigError
from swarm_env.physics.contact import (
    G_MU_K,
    G_MU_S,
    FrictionConfig,
    GearConfig,
    SecuringConfig,
    TouchdownConfig,
    integrate_on_deck,
)
from swarm_env.physics.deck import surface_at
from swarm_env.physics.params import QuadParams

QUAD = QuadParams()
CONSTS = np.array(QUAD.constants_tuple)
M, G = QUAD.mass, QUAD.gravity
TD = TouchdownConfig(model="physical")
GEAR = TD.gear
EXT = np.array([-10.0, 10.0, -10.0, 10.0])
H = 0.01  # the simulator's physics sub-step, s
N_SUB = TD.contact_substeps
INERTIA = (QUAD.inertia_x, QUAD.inertia_y, QUAD.inertia_z)
N_SETTLED = TD.settled_substeps(M, INERTIA, H)


def still_pose(roll: float = 0.0, pitch: float = 0.0, z: float = 0.0) -> np.ndarray:
    """A deck pose (16,) at rest, rolled and pitched by constant angles."""
    return np.array(
        [0.0, 0.0, z, 0.0, 0.0, 0.0, roll, pitch, 0.0, 0.0, math.cos(roll), math.sin(roll), math.cos(pitch),
         math.sin(pitch), 1.0, 0.0]
    )  # fmt: skip


def run(state: np.ndarray, thrust: float, seconds: float, *, gp: np.ndarray | None = None, roll: float = 0.0,
        secured: bool = False) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    poses = np.tile(still_pose(roll), (round(seconds / H), 1))
    params = TD.gear_params(M) if gp is None else gp
    states, feet, _ = integrate_on_deck(state, np.array([thrust, 0.0, 0.0, 0.0]), poses, EXT, params, CONSTS, H,
                                        N_SUB, secured)  # fmt: skip
    return states, feet


def resting(roll: float = 0.0) -> np.ndarray:
    """The drone standing on its four feet on a still deck rolled by ``roll``, in static equilibrium (about)."""
    deflection = M * G / (4 * GEAR.stiffness_n_per_m)
    lift = GEAR.height_m - deflection
    s = np.zeros(12)
    s[7] = -roll  # body up along the deck normal (0, -sin r, cos r)
    s[10] = -math.sin(roll) * lift
    s[11] = math.cos(roll) * lift
    return s


def tilt_deg(states: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(np.cos(states[:, 6]) * np.cos(states[:, 7]), -1.0, 1.0)))


def energy(states: np.ndarray) -> np.ndarray:
    """Kinetic (translation and rotation) plus gravitational energy, J (the feet's springs excluded)."""
    jx, jy, jz = QUAD.inertia_x, QUAD.inertia_y, QUAD.inertia_z
    ke = 0.5 * M * np.sum(states[:, :3] ** 2, axis=1)
    ke += 0.5 * (jx * states[:, 3] ** 2 + jy * states[:, 4] ** 2 + jz * states[:, 5] ** 2)
    return ke + M * G * states[:, 11]


# ---------------------------------------------------------------- vertical drop


@pytest.mark.parametrize("drop_m", [0.02, 0.1, 0.3])
def test_a_vertical_drop_meets_the_deck_at_sqrt_2gh_and_settles_on_four_feet(drop_m: float) -> None:
    s = np.zeros(12)
    s[11] = GEAR.height_m + drop_m  # the feet drop_m above the deck
    states, feet = run(s, 0.0, 3.0)
    feet_z = states[:, 11] - GEAR.height_m
    first = int(np.argmax(feet_z <= 0.0))
    # the speed where the feet reach the deck, from the last step above it (body z is down: vz > 0
    # is falling); that step is free fall, its height and speed must fit the drop's energy
    speed = math.sqrt(states[first - 1, 2] ** 2 + 2 * G * feet_z[first - 1])
    assert speed == pytest.approx(math.sqrt(2 * G * drop_m), rel=1e-6)
    assert feet_z[first] > -0.01  # the contact stops it within a step's travel
    assert feet[-1] == 4
    # at rest on its feet, deflected by m g / (4 k)
    assert states[-1, 11] == pytest.approx(GEAR.height_m - M * G / (4 * GEAR.stiffness_n_per_m), abs=2e-4)
    assert np.all(np.abs(states[-1, :6]) < 1e-3)


def test_the_bounce_loses_energy_restitution_below_one() -> None:
    s = np.zeros(12)
    s[11] = GEAR.height_m + 0.2
    states, _ = run(s, 0.0, 1.5)
    e = energy(states)
    assert np.max(e) <= e[0] + 1e-6  # never above the start
    # the rebound apex is below the drop height: restitution < 1
    feet_z = states[:, 11] - GEAR.height_m
    first = int(np.argmax(feet_z <= 0.0))
    assert np.max(feet_z[first:]) < 0.2 * 0.5


# -------------------------------------------------------------- tipping over


def critical_speed(thrust: float, gear: GearConfig = GEAR) -> float:
    """The sideways speed above which a drone whose feet catch on the deck tips over its leading feet.

    At the catch the angular momentum about the leading feet's line, m v h, is kept: the drone turns
    about it at w = m v h / I_f, I_f = J + m r^2, r = hypot(b, h). It goes over when that energy,
    I_f w^2 / 2, exceeds the work against the net moment up to the tilt where the moment vanishes:
    gravity's m g r sin(beta - a) restoring against the thrust's T b (its line through the centre of
    mass, b from the feet), so sin(beta - a*) = T b / (m g r) and the barrier is
    m g r (cos(beta - a*) - cos beta) - T b a* (m g r (1 - cos beta) without thrust).
    """
    b, h = gear.half_width_m, gear.height_m
    r, beta = math.hypot(b, h), math.atan2(b, h)
    a_star = beta - math.asin(thrust * b / (M * G * r))
    barrier = M * G * r * (math.cos(beta - a_star) - math.cos(beta)) - thrust * b * a_star
    inertia = QUAD.inertia_x + M * r * r
    return math.sqrt(2.0 * inertia * barrier) / (M * h)


def catching_gear() -> np.ndarray:
    """Gear parameters with friction high enough that the feet catch instead of sliding."""
    gp = TD.gear_params(M)
    gp[G_MU_S] = gp[G_MU_K] = 10.0
    return gp


def tipped(speed: float, thrust: float) -> bool:
    s = resting()
    s[1] = speed  # body y = world y at level attitude
    states, _ = run(s, thrust, 2.0, gp=catching_gear())
    # the tip's direction: a roll about the leading (+y) feet
    return bool(np.max(tilt_deg(states)) > 80.0)


def test_the_critical_speed_without_thrust_is_the_energy_barrier() -> None:
    v_crit = critical_speed(0.0)
    assert v_crit == pytest.approx(1.657, abs=0.005)  # the default gear: b 0.10 m, h 0.08 m
    assert not tipped(0.85 * v_crit, 0.0)
    assert tipped(1.15 * v_crit, 0.0)


def test_thrust_near_weight_lowers_the_critical_speed() -> None:
    half = 0.5 * M * G
    v_crit, v_half = critical_speed(0.0), critical_speed(half)
    assert v_half < 0.6 * v_crit  # 0.87 against 1.66 m/s
    speed = 0.5 * (v_half + v_crit)
    assert not tipped(speed, 0.0)
    assert tipped(speed, half)
    assert not tipped(0.8 * v_half, half)


# ------------------------------------------------------------------- sliding


def tilting_deck(roll: float, ramp_s: float, hold_s: float) -> np.ndarray:
    """Poses of a deck that rolls smoothly from level to ``roll`` over ``ramp_s``, then holds it."""
    t = np.arange(1, round((ramp_s + hold_s) / H) + 1) * H
    u = np.clip(t / ramp_s, 0.0, 1.0)
    angle = roll * (3 * u**2 - 2 * u**3)
    rate = roll * (6 * u - 6 * u**2) / ramp_s
    poses = np.tile(still_pose(), (t.size, 1))
    poses[:, 6], poses[:, 8], poses[:, 10], poses[:, 11] = angle, rate, np.cos(angle), np.sin(angle)
    return poses


@pytest.mark.parametrize("n_settled", [0, N_SETTLED])
@pytest.mark.parametrize(("tan_tilt", "slides"), [(0.40, False), (0.55, False), (0.65, True), (0.75, True)])
def test_a_still_drone_on_a_tilted_deck_slides_only_when_tan_tilt_exceeds_mu_s(
    tan_tilt: float, slides: bool, n_settled: int
) -> None:
    # the deck tilts under the standing drone over 3 s (quasi-statically), then holds for 3 s; with
    # the settled gear's fewer sub-steps (n_settled) as the simulator takes them, the same answer
    roll = math.atan(tan_tilt)
    poses = tilting_deck(roll, 3.0, 3.0)
    states, feet, _ = integrate_on_deck(resting(), np.zeros(4), poses, EXT, TD.gear_params(M), CONSTS, H, N_SUB,
                                        False, n_settled)  # fmt: skip
    # the centre's deck y: the deck rolls about its x axis through the origin
    dy = states[1:, 10] * np.cos(poses[:, 6]) + states[1:, 11] * np.sin(poses[:, 6])
    hold = slice(300, None)
    if slides:
        assert dy[-1] - dy[300] < -0.2  # down the slope
    else:
        assert np.ptp(dy[hold]) < 1e-4
        assert np.all(feet[hold] == 4)


def test_the_deck_lock_holds_a_drone_that_would_slide() -> None:
    roll = math.atan(0.75)
    gp = TouchdownConfig(model="physical", securing=SecuringConfig(enabled=True)).gear_params(M)
    poses = tilting_deck(roll, 2.0, 2.0)
    free, _, _ = integrate_on_deck(resting(), np.zeros(4), poses, EXT, gp, CONSTS, H, N_SUB, False)
    held, _, _ = integrate_on_deck(resting(), np.zeros(4), poses, EXT, gp, CONSTS, H, N_SUB, True)

    def deck_y(states: np.ndarray) -> np.ndarray:
        return states[1:, 10] * np.cos(poses[:, 6]) + states[1:, 11] * np.sin(poses[:, 6])

    assert deck_y(free)[-1] < -0.2
    # held: only the feet's elastic give (a few mm), and no motion while the tilt holds
    assert abs(deck_y(held)[-1]) < 0.01
    assert np.ptp(deck_y(held)[200:]) < 1e-4


@pytest.mark.parametrize("n_settled", [0, N_SETTLED])
def test_a_settled_drone_on_a_sea_state_4_deck_at_idle_does_not_creep(n_settled: int) -> None:
    from swarm_env.swarm.simulator import SwarmSimulator

    sim = SwarmSimulator("sea_state_4", 1, seed=3)
    poses = np.empty((6000, 16))
    for k in range(6000):  # 60 s of the episode's deck, one pose per physics sub-step
        sim.step()  # a world steps on when its drones are done: the deck's motion goes on
        poses[k] = sim.deck[0]
    ext = np.array([-100.0, 100.0, -100.0, 100.0])
    pose0 = poses[0]
    # stand the drone at the deck origin, body up along the deck normal, moving with the deck
    surf = surface_at(pose0, pose0[:2])
    n = surf["normal"]
    heading = math.atan2(pose0[15], pose0[14])
    s = np.zeros(12)
    s[8] = heading
    cy, sy = math.cos(heading), math.sin(heading)
    s[6] = math.atan2(-(cy * n[0] + sy * n[1]), n[2])
    s[7] = math.asin(-sy * n[0] + cy * n[1])
    lift = GEAR.height_m - M * G / (4 * GEAR.stiffness_n_per_m)
    s[9:12] = np.array([pose0[0], pose0[1], surf["height"]]) + lift * n
    from swarm_env.physics.quadrotor import body_to_inertial

    mat = np.array(body_to_inertial(s)).reshape(3, 3)
    s[0:3] = mat.T @ surf["velocity"]
    idle = TD.idle_thrust_fraction * M * G
    states, feet, _ = integrate_on_deck(s, np.array([idle, 0.0, 0.0, 0.0]), poses[1:], ext, TD.gear_params(M),
                                        CONSTS, H, N_SUB, False, n_settled)  # fmt: skip
    # the drone's deck coordinates: its offset from the deck origin in the deck's axes
    cr, sr, cp, sp, ch, sh = (poses[1:, k] for k in range(10, 16))
    ex = np.stack([ch * cp, sh * cp, -sp], -1)
    ey = np.stack([ch * sp * sr - sh * cr, ch * cr + sh * sp * sr, cp * sr], -1)
    rel = states[1:, 9:12] - poses[1:, 0:3]
    dx, dy = np.sum(rel * ex, -1), np.sum(rel * ey, -1)
    assert np.all(feet[100:] == 4)
    settled = slice(500, None)  # after 5 s
    assert np.ptp(dx[settled]) < 2e-3 and np.ptp(dy[settled]) < 2e-3
    assert abs(dx[-1] - dx[500]) < 1e-3 and abs(dy[-1] - dy[500]) < 1e-3


# ------------------------------------------------------------ the settled gear


def test_the_stuck_gears_stiffest_mode_is_its_yaw_on_the_friction_springs_and_sets_two_sub_steps() -> None:
    # yaw about the centre on four tangential springs at r = hypot(b_x, b_y): J_z s^2 + 4 c_t r^2 s + 4 k_t r^2
    gp = TD.gear_params(M)
    r2 = GEAR.half_length_m**2 + GEAR.half_width_m**2
    yaw = np.roots([QUAD.inertia_z, 4 * gp[6] * r2, 4 * gp[5] * r2])
    modes = TD.stuck_modes(M, INERTIA)
    assert np.all(modes.real < 0)  # a stuck gear is stable
    fastest = modes[np.argmax(np.abs(modes))]
    assert fastest.real == pytest.approx(yaw.real.min(), rel=1e-9)  # -384 1/s
    # two 5 ms sub-steps put it at |lambda| h = 1.92, inside RK4's stability (2.79); one would not (3.84)
    assert N_SETTLED == 2
    # a stiffer gear needs more, never more than the full count
    stiff = TouchdownConfig(model="physical", gear=GearConfig(stiffness_n_per_m=2400.0))
    assert stiff.settled_substeps(M, INERTIA, H) == 4
    assert TouchdownConfig(model="physical", contact_substeps=1).settled_substeps(M, INERTIA, H) == 1


def test_one_sub_step_would_leave_the_stuck_gears_yaw_undamped() -> None:
    # why the settled gear may not take fewer: a yaw rate on a standing drone decays within 0.1 s in
    # two sub-steps, and not in one (the mode outside RK4's region)
    s = resting()
    s[5] = 0.5
    poses = np.tile(still_pose(), (300, 1))
    for n_sub, decays in ((N_SETTLED, True), (1, False)):
        states, _feet, _ = integrate_on_deck(s, np.zeros(4), poses, EXT, TD.gear_params(M), CONSTS, H, n_sub, False)
        assert (np.abs(states[-100:, 5]).max() < 1e-6) == decays


# ------------------------------------------------------------ energy, finiteness


def test_contact_never_adds_energy_over_random_landings() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        s = np.zeros(12)
        s[0:3] = rng.uniform(-2.0, 2.0, 3)
        s[2] = abs(s[2]) + 0.5  # falling
        s[3:6] = rng.uniform(-3.0, 3.0, 3)
        s[6:8] = rng.uniform(-0.5, 0.5, 2)
        s[8] = rng.uniform(-3.0, 3.0)
        s[11] = GEAR.height_m + rng.uniform(0.0, 0.1)
        states, _ = run(s, 0.0, 1.0)
        e = energy(states)
        # no thrust and no drag: the contact is the only force beside gravity; the feet's springs
        # may store what leaves the body, never give back more than it had
        assert np.max(e) <= e[0] + 1e-3 * max(1.0, abs(e[0]))


def test_the_step_stays_finite_for_any_contact() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        s = np.zeros(12)
        s[0:3] = rng.uniform(-30.0, 30.0, 3)
        s[3:6] = rng.uniform(-30.0, 30.0, 3)
        s[6:8] = rng.uniform(-1.4, 1.4, 2)
        s[8] = rng.uniform(-3.0, 3.0)
        s[9:11] = rng.uniform(-1.0, 1.0, 2)
        s[11] = rng.uniform(-0.2, 0.3)  # some start deep in the deck
        states, _ = run(s, rng.uniform(0.0, 20.0), 0.5, roll=rng.uniform(-0.3, 0.3))
        assert np.all(np.isfinite(states))


# ------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    ("make", "key"),
    [
        (lambda: GearConfig(stiffness_n_per_m=-100.0), "gear.stiffness_n_per_m"),
        (lambda: GearConfig(height_m=0.0), "gear.height_m"),
        (lambda: FrictionConfig(static=-0.1), "friction.static"),
        (lambda: FrictionConfig(static=0.4, kinetic=0.5), "friction.kinetic"),
        (lambda: FrictionConfig(preset="ice"), "friction.preset"),
        (lambda: SecuringConfig(force_n=-1.0), "securing.force_n"),
        (lambda: TouchdownConfig(model="bouncy"), "touchdown.model"),
        (lambda: TouchdownConfig(contact_substeps=0), "touchdown.contact_substeps"),
        (lambda: TouchdownConfig(min_feet=5), "touchdown.min_feet"),
    ],
)
def test_bad_values_name_their_key(make: object, key: str) -> None:
    with pytest.raises(ConfigError, match=key) as info:
        make()  # type: ignore[operator]
    assert "\n" not in str(info.value)


def test_gear_outside_the_airframe_and_a_dwell_past_the_episode_are_refused() -> None:
    from swarm_env.swarm.scenario import make_scenario

    wide = TouchdownConfig(model="physical", gear=GearConfig(half_length_m=0.2, half_width_m=0.2))
    with pytest.raises(ConfigError, match=r"^gear\.half_length_m: expected feet within the airframe"):
        make_scenario("sea_state_4", touchdown=wide)
    # on paper's 90 s episode (sea_state_4's recovery procedure sets its max_time to the budget plus the dwell)
    with pytest.raises(ConfigError, match=r"^touchdown\.dwell_s: expected less than"):
        make_scenario("paper", touchdown=TouchdownConfig(model="physical", dwell_s=120.0))


def test_friction_presets() -> None:
    assert (FrictionConfig(preset="cap437").static, FrictionConfig(preset="cap437").kinetic) == (0.60, 0.50)
    wet = FrictionConfig(preset="wet_steel")
    assert wet.static < 0.6 and wet.kinetic <= wet.static
    assert GEAR.tip_angle_deg == pytest.approx(51.34, abs=0.01)

"""The named inputs of the compiled step: per-world arrays, scenario parameters, this step's inputs.

:class:`WorldArrays` are the arrays of the batched simulator (W worlds, N drones) that the step
reads and writes; :class:`StepParams` what the scenario fixes; :class:`StepInputs` this step's
residual, set-point offsets and active mask. They are built once per simulator by
:class:`~swarm_env.swarm.simulator.SwarmSimulator`, and :func:`check_bundles` checks every
field's shape and dtype against the others, so that two same-typed arrays swapped fail at
construction instead of running silently wrong.

A realism model that is off has its arrays sized zero along their model axis (no sea
components, no sensor history...) and its flag in :class:`StepParams` at 0: the step never
touches them.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from swarm_env.physics.contact import N_GEAR_STATE
from swarm_env.physics.deck import N_POSE
from swarm_env.physics.quadrotor import N_CONTROLS, N_STATES
from swarm_env.physics.wind import N_SCALES, N_WIND_PARAMS
from swarm_env.swarm.outcomes import N_TOUCHDOWN
from swarm_env.swarm.touchdown import N_LAND, N_TD_PARAMS

__all__ = [
    "N_CONTACT",
    "N_FORMATION",
    "N_KEYS",
    "N_QUAD",
    "N_RECOVERY",
    "StepInputs",
    "StepParams",
    "WorldArrays",
    "check_bundles",
]

#: Columns of :attr:`StepParams.formation`: landing-command time, filter coefficient, initial altitude
#: reference, 1 where a follower rejoins the tree when its parent fails (else 0), the touchdown sink.
N_FORMATION = 5
#: Columns of :attr:`StepParams.contact`: safe distance, cos tilt limit, arena radius, ceiling, water level.
N_CONTACT = 5
#: Columns of :attr:`WorldArrays.quad`: m, g, Jx, Jy, Jz.
N_QUAD = 5
#: Columns of :attr:`WorldArrays.keys`: the per-step random streams wind, sensors, deck sensing, links.
N_KEYS = 4
KEY_WIND, KEY_SENSORS, KEY_DECK, KEY_LINK = 0, 1, 2, 3
#: Columns of :attr:`WorldArrays.recovery` (:mod:`swarm_env.swarm.recovery`'s ``R_*``).
N_RECOVERY = 7
#: Columns of :attr:`WorldArrays.rotor_limits`: per-rotor thrust limit, lag, mean lag, rotor radius,
#: ground-effect floor.
N_ROTOR_LIMITS = 5


class WorldArrays(NamedTuple):
    """The per-world arrays of the batched simulator; the step updates them in place.

    Attributes:
        state: (W, N, 12) true drone states, eq. (5) order.
        integrators: (W, N, 3) LQR-I integrators of the x, y, z errors.
        altitude_filter: (W,) the leader's filtered altitude reference Gzr, m.
        step_count: (W,) int64 control steps since reset.
        status: (W, N) int8 :class:`~swarm_env.swarm.outcomes.Status`.
        failure: (W, N) int8 :class:`~swarm_env.swarm.outcomes.Failure`.
        touchdown: (W, N, 8) touchdown records (:class:`~swarm_env.swarm.outcomes.Touchdown` columns).
        ride: (W, N, 2) deck coordinates where a landed drone sits, m.
        command: (W, N, 4) the input commanded in the last step (after limits and allocation).
        baseline_command: (W, N, 4) the LQR-I command of the last step, before the residual.
        reference: (W, N, 4) position (m) and yaw (rad) reference of the last step.
        deck: (W, 16) true deck pose (``DECK_POSE_NAMES``), at the end of the last step.
        deck_origin: (W, 3) the deck origin at t = 0, m.
        waves: (W, 3, K, 3) the episode's deck sinusoids (no sea).
        deck_velocity: (W, 3) the deck's (the ship's) translation velocity, m/s.
        offsets: (W, N, 3) follower offsets to the parent in world axes (the deck heading's), m.
        quad: (W, 5) the drones' true ``(m, g, Jx, Jy, Jz)`` (the controller keeps the nominal ones).
        sea_phasor: (W, 2, K) the sea components' phasors at the deck's time.
        sea_coef: (W, 10, K) the sea components' coefficients (``SeaRealisation.kernel_arrays``).
        ship_cor0: (W, 3) world position of the ship's centre of rotation at t = 0, m.
        measured: (W, N, 12) the drones' measured states (what the LQR-I and the agent see).
        sensor_ring: (W, N, H, 12) the drones' recent true states, for the sensors' delays.
        sensor_bias: (W, N, 12) the sensors' biases.
        deck_measured: (W, 16) the deck pose as the drones sense it.
        deck_ring: (W, Hd, 16) recent true deck poses, for the deck sensing's delays.
        deck_bias: (W, 10) the deck sensing's biases.
        link_history: (W, N, HL, 3) the positions each drone transmitted recently, m.
        link_received: (W, N, 3) each follower's last received parent position, m.
        link_delays: (W, N) int64 each link's delay, control steps.
        wind: (W, N_WIND_PARAMS) the episode's wind parameters (``WIND_PARAM_NAMES``).
        wind_factors: (W, 2, N, N) the gusts' spatial correlation factors.
        wind_scales: (W, N, N_SCALES) mean wind speed, sigma_u and the Dryden filters at each drone's height.
        turbulence: (W, N, 5) the Dryden filter states.
        wind_noise: (W, N, 5) scratch of the turbulence step.
        gust: (W, N, 3) the unit gusts of the last step.
        air: (W, N, 3) the true air velocity at each drone in the last step, world axes, m/s.
        rotor_thrust: (W, N, 4) the rotors' thrusts, N.
        rotor_command: (W, N, 4) the rotors' thrust commands, N.
        below: (W, N, 3) the deck point below each drone at the last sub-step: deck x, deck y (m)
            and the drone's height above the surface (m).
        keys: (W, 4) uint64 the per-step random streams' keys (wind, sensors, deck sensing, links).
        rotor_limits: (W, 5) per-rotor thrust limit (N), lag and mean-lag coefficients of a
            sub-step, rotor radius (m), ground-effect floor (rotor radii): the episode's rotors.
        sensor_channels: (W, 12, 4) the drone sensors' channel table (the episode's noise levels).
        deck_channels: (W, 10, 4) the deck sensing's channel table.
        link_loss: (W,) each link's per-step packet loss probability.
        gear: (W, N, 12) each drone's gear state: per foot the friction anchor's deck x, y (m) and mode
            (0 free, 1 stuck, 2 sliding) (:mod:`swarm_env.physics.contact`; physical touchdown model).
        land: (W, N, 4) each drone's land detector: first-contact time (s, NaN before), thrust then (N),
            yaw then (rad), the gear's friction use at its last contact sub-step (NaN before contact)
            (:mod:`swarm_env.swarm.touchdown`).
        recovery: (W, N, 7) the recovery manager's per-drone station and descent
            (:data:`swarm_env.swarm.recovery.N_RECOVERY` columns); no rows without recovery.
    """

    state: np.ndarray
    integrators: np.ndarray
    altitude_filter: np.ndarray
    step_count: np.ndarray
    status: np.ndarray
    failure: np.ndarray
    touchdown: np.ndarray
    ride: np.ndarray
    command: np.ndarray
    baseline_command: np.ndarray
    reference: np.ndarray
    deck: np.ndarray
    deck_origin: np.ndarray
    waves: np.ndarray
    deck_velocity: np.ndarray
    offsets: np.ndarray
    quad: np.ndarray
    sea_phasor: np.ndarray
    sea_coef: np.ndarray
    ship_cor0: np.ndarray
    measured: np.ndarray
    sensor_ring: np.ndarray
    sensor_bias: np.ndarray
    deck_measured: np.ndarray
    deck_ring: np.ndarray
    deck_bias: np.ndarray
    link_history: np.ndarray
    link_received: np.ndarray
    link_delays: np.ndarray
    wind: np.ndarray
    wind_factors: np.ndarray
    wind_scales: np.ndarray
    turbulence: np.ndarray
    wind_noise: np.ndarray
    gust: np.ndarray
    air: np.ndarray
    rotor_thrust: np.ndarray
    rotor_command: np.ndarray
    below: np.ndarray
    keys: np.ndarray
    rotor_limits: np.ndarray
    sensor_channels: np.ndarray
    deck_channels: np.ndarray
    link_loss: np.ndarray
    gear: np.ndarray
    land: np.ndarray
    recovery: np.ndarray


class StepParams(NamedTuple):
    """What the scenario fixes for every step.

    Attributes:
        consts: (5,) the controller's nominal ``(m, g, Jx, Jy, Jz)`` (Table I).
        dt: control period, s.
        substeps: RK4 sub-steps per control period.
        law: 0 the paper's law, 1 the tracking law (index in ``LAWS``).
        kp: (4, 12) state-feedback gain.
        ki: (4, 3) integral gain.
        u_trim: (4,) hover input.
        u_min: (4,) input lower bounds (``-inf`` when off).
        u_max: (4,) input upper bounds (``inf`` when off).
        parents: (N,) int64 parent indices, -1 for the leader.
        slots: (N, 2) landing slots in deck coordinates, m.
        formation: (5,) landing-command time (s), altitude filter coefficient, initial altitude reference (m),
            1.0 where a follower of a failed parent rejoins the tree (``FormationConfig.on_parent_failure``),
            the touchdown sink (m, ``FormationConfig.touchdown_sink_m``).
        deck_extent: (4,) deck rectangle ``(x_min, x_max, y_min, y_max)``, m.
        contact: (5,) safe distance (m), cos of the tilt limit, arena radius (m), ceiling (m), water level (m).
        sea_on, wind_on, drag_on, rotors_on, ground_effect_on, sensors_on, deck_sensing_on, link_on:
            1 when the model is on, else 0.
        airwake: (17,) the air wake's parameters (``AirwakeConfig.params``; its first entry 0 when off).
        drag: (6,) drag coefficients (``DragConfig.coefficients``).
        rotor_mixer: (4, 4) rotor thrusts to ``(T, Mx, My, Mz)``.
        rotor_inverse: (4, 4) its inverse.
        sensor_groups: (4, 6) int64, the drone sensors' group table.
        deck_groups: (4, 6) int64, the deck sensing's group table.
        centre_of_rotation: (3,) the ship's centre of rotation in deck coordinates, m.
        touchdown_on: 1 for the physical touchdown model, 0 for the instant one (v0.1's).
        touchdown: (N_TD_PARAMS,) the physical model's parameters (:func:`swarm_env.swarm.setup.touchdown_params`).
        recovery_on: 1 when the recovery procedure sets the references of drones it has taken over.
        recovery: (2,) the recovery descent's speed and its final segment's speed, m/s.
    """

    consts: np.ndarray
    dt: float
    substeps: int
    law: int
    kp: np.ndarray
    ki: np.ndarray
    u_trim: np.ndarray
    u_min: np.ndarray
    u_max: np.ndarray
    parents: np.ndarray
    slots: np.ndarray
    formation: np.ndarray
    deck_extent: np.ndarray
    contact: np.ndarray
    sea_on: int
    wind_on: int
    drag_on: int
    rotors_on: int
    ground_effect_on: int
    sensors_on: int
    deck_sensing_on: int
    link_on: int
    airwake: np.ndarray
    drag: np.ndarray
    rotor_mixer: np.ndarray
    rotor_inverse: np.ndarray
    sensor_groups: np.ndarray
    deck_groups: np.ndarray
    centre_of_rotation: np.ndarray
    touchdown_on: int
    touchdown: np.ndarray
    recovery_on: int
    recovery: np.ndarray


class StepInputs(NamedTuple):
    """This step's inputs.

    Attributes:
        residual: (W, N, 4) input added to the LQR-I command, or the input itself when ``direct``.
        setpoint: (W, N, 4) offsets (dx, dy, dz in m, dpsi in rad) on each drone's reference.
        direct: apply ``residual`` as the whole input, no LQR-I.
        active: (W,) bool, the worlds to advance.
    """

    residual: np.ndarray
    setpoint: np.ndarray
    direct: bool
    active: np.ndarray


def _world_shapes(world: WorldArrays) -> dict[str, tuple[tuple[int, ...], Any]]:
    w, n = world.state.shape[:2]
    k = world.waves.shape[2] if world.waves.ndim == 4 else -1
    ks = world.sea_coef.shape[2] if world.sea_coef.ndim == 3 else -1
    sw = world.measured.shape[0]  # W when the sensors are on, else 0
    h = world.sensor_ring.shape[2] if world.sensor_ring.ndim == 4 else -1
    dw = world.deck_measured.shape[0]
    hd = world.deck_ring.shape[1] if world.deck_ring.ndim == 3 else -1
    lw = world.link_received.shape[0]
    hl = world.link_history.shape[2] if world.link_history.ndim == 4 else -1
    ww = world.wind.shape[0]
    rw = world.rotor_thrust.shape[0]
    f8 = np.float64
    return {
        "state": ((w, n, N_STATES), f8),
        "integrators": ((w, n, 3), f8),
        "altitude_filter": ((w,), f8),
        "step_count": ((w,), np.int64),
        "status": ((w, n), np.int8),
        "failure": ((w, n), np.int8),
        "touchdown": ((w, n, N_TOUCHDOWN), f8),
        "ride": ((w, n, 2), f8),
        "command": ((w, n, N_CONTROLS), f8),
        "baseline_command": ((w, n, N_CONTROLS), f8),
        "reference": ((w, n, 4), f8),
        "deck": ((w, N_POSE), f8),
        "deck_origin": ((w, 3), f8),
        "waves": ((w, 3, k, 3), f8),
        "deck_velocity": ((w, 3), f8),
        "offsets": ((w, n, 3), f8),
        "quad": ((w, N_QUAD), f8),
        "sea_phasor": ((w, 2, ks), f8),
        "sea_coef": ((w, 10, ks), f8),
        "ship_cor0": ((w, 3), f8),
        "measured": ((sw, n, N_STATES), f8),
        "sensor_ring": ((sw, n, h, N_STATES), f8),
        "sensor_bias": ((sw, n, N_STATES), f8),
        "deck_measured": ((dw, N_POSE), f8),
        "deck_ring": ((dw, hd, N_POSE), f8),
        "deck_bias": ((dw, 10), f8),
        "link_history": ((lw, n, hl, 3), f8),
        "link_received": ((lw, n, 3), f8),
        "link_delays": ((lw, n), np.int64),
        "wind": ((ww, N_WIND_PARAMS), f8),
        "wind_factors": ((ww, 2, n, n), f8),
        "wind_scales": ((ww, n, N_SCALES), f8),
        "turbulence": ((ww, n, 5), f8),
        "wind_noise": ((ww, n, 5), f8),
        "gust": ((ww, n, 3), f8),
        "air": ((w, n, 3), f8),
        "rotor_thrust": ((rw, n, 4), f8),
        "rotor_command": ((rw, n, 4), f8),
        "below": ((w, n, 3), f8),
        "keys": ((w, N_KEYS), np.uint64),
        "rotor_limits": ((w, N_ROTOR_LIMITS), f8),
        "sensor_channels": ((w, 12, 4), f8),
        "deck_channels": ((w, 10, 4), f8),
        "link_loss": ((w,), f8),
        "gear": ((w, n, N_GEAR_STATE), f8),
        "land": ((w, n, N_LAND), f8),
        "recovery": ((world.recovery.shape[0], n, N_RECOVERY), f8),
    }


def check_bundles(world: WorldArrays, params: StepParams) -> None:
    """Check every field's shape and dtype against the others, naming the first that is wrong.

    A model's arrays have W rows when its flag in ``params`` is on and none when it is off.

    Raises:
        ValueError: e.g. ``"WorldArrays.integrators: expected shape (4, 10, 3) float64, got (4, 10, 12) float64"``.
    """
    for name, (shape, dtype) in _world_shapes(world).items():
        arr = getattr(world, name)
        if arr.shape != shape or arr.dtype != dtype or not arr.flags.c_contiguous:
            raise ValueError(
                f"WorldArrays.{name}: expected shape {shape} {np.dtype(dtype)} (C-contiguous), "
                f"got {arr.shape} {arr.dtype}"
            )
    w, n = world.state.shape[:2]
    for name, flag, first in (
        ("measured", params.sensors_on, world.measured), ("deck_measured", params.deck_sensing_on, world.deck_measured),
        ("link_received", params.link_on, world.link_received), ("wind", params.wind_on, world.wind),
        ("rotor_thrust", params.rotors_on, world.rotor_thrust), ("recovery", params.recovery_on, world.recovery),
    ):  # fmt: skip
        expected = w if flag else 0
        if first.shape[0] != expected:
            raise ValueError(f"WorldArrays.{name}: expected {expected} rows (the model is {'on' if flag else 'off'}), "
                             f"got {first.shape[0]}")  # fmt: skip
    if params.sea_on and world.sea_coef.shape[2] == 0:
        raise ValueError("WorldArrays.sea_coef: expected sea components (the sea is on), got none")
    for name, shape in (
        ("consts", (N_QUAD,)), ("kp", (N_CONTROLS, N_STATES)), ("ki", (N_CONTROLS, 3)), ("u_trim", (N_CONTROLS,)),
        ("u_min", (N_CONTROLS,)), ("u_max", (N_CONTROLS,)), ("parents", (n,)), ("slots", (n, 2)),
        ("formation", (N_FORMATION,)), ("deck_extent", (4,)), ("contact", (N_CONTACT,)), ("airwake", (17,)),
        ("drag", (6,)), ("rotor_mixer", (4, 4)), ("rotor_inverse", (4, 4)), ("sensor_groups", (4, 6)),
        ("deck_groups", (4, 6)), ("centre_of_rotation", (3,)), ("touchdown", (N_TD_PARAMS,)),
        ("recovery", (2,)),
    ):  # fmt: skip
        arr = getattr(params, name)
        if arr.shape != shape:
            raise ValueError(f"StepParams.{name}: expected shape {shape}, got {arr.shape}")
    for name in ("parents", "sensor_groups", "deck_groups"):
        if getattr(params, name).dtype != np.int64:
            raise ValueError(f"StepParams.{name}: expected int64, got {getattr(params, name).dtype}")

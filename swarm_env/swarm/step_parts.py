"""The parts of one control step, as compiled pure functions of scalars and tuples.

Each is inlined into :func:`swarm_env.swarm.kernel.step_world`, which owns the arrays and stores
the results: in the per-drone loop, arrays handed to a helper cost reference counting, so the
helpers take what they read as arguments and return what they compute.

* :func:`formation_reference` — a drone's formation reference (paper section 3), for the step and
  the observations alike;
* :func:`leader_reference` — the leader's slot, altitude input and the formation's velocity;
* :func:`lqri_law` — the LQR-I command (paper eq. 13, or the tracking law);
* :func:`limit_and_integrate` — the actuator box, the rotor allocation and the anti-windup;
* :func:`contact` — touchdown or failure after a sub-step;
* :func:`ride_deck` — a landed drone moving with the deck;
* :func:`collisions` — drones closer than the safe distance.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from swarm_env._numba import NO_ALLOCATION
from swarm_env.physics.deck import deck_point, surface_below
from swarm_env.physics.quadrotor import body_to_inertial, load_state
from swarm_env.physics.rotors import allocate
from swarm_env.swarm.outcomes import Failure, Status

__all__ = [
    "FINAL_DESCENT_HEIGHT_M",
    "NO_CONTACT",
    "TOUCHED_DOWN",
    "collisions",
    "contact",
    "formation_reference",
    "leader_reference",
    "limit_and_integrate",
    "lqri_law",
    "recovery_reference",
    "ride_deck",
]

_JIT = {**NO_ALLOCATION, "inline": "always"}
FLYING, LANDED, FAILED = int(Status.FLYING), int(Status.LANDED), int(Status.FAILED)
WATER, COLLISION, TILT_LIMIT = int(Failure.WATER), int(Failure.COLLISION), int(Failure.TILT_LIMIT)
OUT_OF_ARENA = int(Failure.OUT_OF_ARENA)
LAW_PAPER, LAW_TRACKING = 0, 1
#: What :func:`contact` returns besides a failure code.
TOUCHED_DOWN, NO_CONTACT = -1, int(Failure.NONE)
# columns of StepParams.formation and StepParams.contact
F_T_LAND, F_FILTER_A, F_Z0, F_REJOIN, F_SINK = 0, 1, 2, 3, 4
C_SAFE, C_COS_TILT, C_ARENA, C_CEILING, C_WATER = 0, 1, 2, 3, 4
#: Height above the deck below which a follower whose parent has landed aims the touchdown sink
#: below itself (``FormationConfig.touchdown_sink_m``), m: within the reach of ground effect.
FINAL_DESCENT_HEIGHT_M = 0.5


@nb.njit(**_JIT)
def formation_reference(
    i: int, status: np.ndarray, parents: np.ndarray, positions: np.ndarray, link_on: bool, received: np.ndarray,
    references: np.ndarray, offset: tuple[float, float, float], leader: tuple[float, float, float], height: float,
    fp: np.ndarray,
) -> tuple[float, float, float]:  # pragma: no cover - compiled  # fmt: skip
    """Drone ``i``'s formation reference (paper section 3, with the rules for a parent that is down).

    The one definition of a drone's position reference: the step's controller tracks it plus
    the caller's set-point offset, and the observation's ``ref_err`` is it minus the sensed
    position. The leader tracks its slot on the deck at the filtered altitude; a follower tracks
    its parent's position as it knows it (measured, or received over the link) plus its
    offset, but

    * with ``on_parent_failure = "rejoin"``, a follower whose parent has failed tracks the point
      the parent was to track (the parent's own formation reference, ``references[p]``), i.e.
      takes its place in the tree;
    * with a touchdown sink, a follower lower than :data:`FINAL_DESCENT_HEIGHT_M` over the deck
      whose parent has landed aims the sink below itself, not at the parent's deck height, which
      a sloping deck may hold above its own.

    Call it for the drones of a world in index order (a parent's index is below its children's
    where drones rejoin), storing each result in ``references``.

    Args:
        i: the drone.
        status: (N,) ``Status`` of the world's drones.
        parents: (N,) parent indices, -1 for the leader.
        positions: (N, >= 12) the drones' states as they know them (columns 9-11 the position), m.
        link_on: followers know their parent's position from ``received`` (else from ``positions``).
        received: (N, 3) each follower's received parent position, m (read only with ``link_on``).
        references: (N, >= 3) the formation references computed before drone ``i``'s, m.
        offset: drone ``i``'s offset to its parent, world axes, m.
        leader: the leader's slot in world axes and its filtered altitude reference, m.
        height: drone ``i``'s height above the deck point below it (a downward rangefinder's), m.
        fp: ``StepParams.formation``.
    """
    p = parents[i]
    if p < 0:
        return leader
    if fp[F_REJOIN] != 0.0 and status[p] == FAILED:
        parent = (references[p, 0], references[p, 1], references[p, 2])
    elif link_on:
        parent = (received[i, 0], received[i, 1], received[i, 2])
    else:
        parent = (positions[p, 9], positions[p, 10], positions[p, 11])
    rx, ry, rz = parent[0] + offset[0], parent[1] + offset[1], parent[2] + offset[2]
    if fp[F_SINK] > 0.0 and status[p] == LANDED and height < FINAL_DESCENT_HEIGHT_M:
        # its height as a downward rangefinder gives it: the true height above the deck point
        # below, from the last sub-step's contact check
        rz = min(rz, positions[i, 11] - fp[F_SINK])
    return rx, ry, rz


@nb.njit(**_JIT)
def leader_reference(
    pose: np.ndarray, t0: float, zf: float, slot_x: float, slot_y: float, fp: np.ndarray, dt: float
) -> tuple[float, float, float, float, float, float]:  # pragma: no cover - compiled
    """The leader's slot in world axes, its altitude input and the formation's reference velocity.

    The altitude reference is a step from its initial value to the deck height under the slot at
    the landing-command time (less ``FormationConfig.touchdown_sink_m``), passed through Gzr (a
    first-order filter). The reference velocity of the whole formation is the slot's velocity and
    the filter's rate; it is passed down the tree with the references (tracking law), because
    feeding the parent's measured velocity forward instead amplifies oscillations from level to
    level.

    Args:
        pose: the deck pose (16,) as the drones know it, at the start of the step.
        t0: time at the start of the step, s.
        zf: the filter's state, m.
        slot_x, slot_y: the leader's slot in deck coordinates, m.
        fp: ``StepParams.formation``.
        dt: control period, s.

    Returns:
        ``(lx, ly, z_in, vrx, vry, vrz)``: slot x, y (m), the filter's input (m), reference velocity (m/s).
    """
    lx, ly, lz = deck_point(pose, slot_x, slot_y)
    z_in = fp[F_Z0] if t0 < fp[F_T_LAND] else lz - fp[F_SINK]
    tau_inv = (1.0 - fp[F_FILTER_A]) / dt  # ~ 1 / tau, for the filter's rate
    sf = surface_below(pose, lx, ly)
    return lx, ly, z_in, sf[3], sf[4], (z_in - zf) * tau_inv


@nb.njit(**_JIT)
def recovery_reference(
    pose: np.ndarray, t0: float, rec: np.ndarray, rp: np.ndarray, sink: float
) -> tuple[float, float, float, float, float, float]:  # pragma: no cover - compiled
    """A drone's reference under the recovery procedure (:mod:`swarm_env.swarm.recovery`).

    Horizontally its station, a point fixed in deck coordinates (``rec``'s ``R_DX``, ``R_DY``),
    moving with the deck; vertically a descent from ``R_Z_FROM`` starting at ``R_T_START``, at the
    descent speed down to ``R_Z_GATE`` and at the final speed below it, never below the floor
    ``R_Z_FLOOR`` (NaN: the deck at the station less the touchdown sink, which the reference then
    follows down onto the deck). Holding, the start time never comes and the reference is ``R_Z_FROM``.

    Args:
        pose: the deck pose (16,) as the drone knows it, at the start of the step.
        t0: time at the start of the step, s.
        rec: the drone's row of ``WorldArrays.recovery`` (7,).
        rp: ``StepParams.recovery``: descent speed, final speed, m/s.
        sink: the touchdown sink below the deck, m.

    Returns:
        ``(rx, ry, rz, vrx, vry, vrz)``: the reference (m) and its velocity (m/s).
    """
    x, y, zd = deck_point(pose, rec[1], rec[2])
    sf = surface_below(pose, x, y)
    tau = max(0.0, t0 - rec[4])
    v1, v2 = rp[0], rp[1]
    z = rec[3] - v1 * tau
    vz = -v1 if tau > 0.0 else 0.0
    if z < rec[5]:
        z = rec[5] - v2 * (tau - (rec[3] - rec[5]) / v1)
        vz = -v2
    floor = rec[6]
    if floor != floor:  # NaN: down onto the deck
        floor = zd - sink
        if z <= floor:
            return x, y, floor, sf[3], sf[4], sf[5]
    elif z <= floor:
        return x, y, floor, sf[3], sf[4], 0.0
    return x, y, z, sf[3], sf[4], vz


@nb.njit(**_JIT)
def lqri_law(
    s: tuple, r: tuple[float, float, float, float], vr: tuple[float, float, float], xi: tuple[float, float, float],
    law: int, kp: np.ndarray, ki: np.ndarray, u_trim: np.ndarray,
) -> tuple[float, float, float, float]:  # pragma: no cover - compiled  # fmt: skip
    """The LQR-I command ``u_trim + Ki xi - Kp (x - x_ref)`` of one drone.

    Args:
        s: the drone's state as the controller knows it, 12 floats.
        r: its reference ``(x, y, z, psi)``, m and rad.
        vr: the formation's reference velocity, m/s (fed forward by the tracking law).
        xi: its integrators of the x, y, z errors.
        law: ``LAW_PAPER`` (``x_ref = 0`` but the yaw, eq. 13) or ``LAW_TRACKING`` (the reference state).
        kp, ki, u_trim: the gains and the trim.
    """
    rx, ry, rz, psi_ref = r
    if law == LAW_TRACKING:
        # body axes at level attitude: vx = dx/dt, vy = dy/dt, vz = -dz/dt
        xr = (vr[0], vr[1], -vr[2], 0.0, 0.0, 0.0, 0.0, 0.0, psi_ref, rx, ry, rz)
    else:
        xr = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, psi_ref, 0.0, 0.0, 0.0)
    ix, iy, iz = xi
    out0 = out1 = out2 = out3 = 0.0
    for c in range(4):
        acc = u_trim[c] + ki[c, 0] * ix + ki[c, 1] * iy + ki[c, 2] * iz
        for k in range(12):
            acc -= kp[c, k] * (s[k] - xr[k])
        if c == 0:
            out0 = acc
        elif c == 1:
            out1 = acc
        elif c == 2:
            out2 = acc
        else:
            out3 = acc
    return out0, out1, out2, out3


@nb.njit(**NO_ALLOCATION)
def _allocate(u: tuple, inverse: np.ndarray, mixer: np.ndarray, f_max: float) -> tuple:  # pragma: no cover - compiled
    """:func:`swarm_env.physics.rotors.allocate` behind a call: inlined, its saturation branches
    made every drone's step slower, saturated or not (measured: ~22 ns against ~6 ns)."""
    return allocate(u, inverse, mixer, f_max)


@nb.njit(**_JIT)
def limit_and_integrate(
    uc: tuple[float, float, float, float], e: tuple[float, float, float], xi: tuple[float, float, float],
    direct: bool, u_min: np.ndarray, u_max: np.ndarray, rotors_on: int, mixer: np.ndarray, inverse: np.ndarray,
    f_max: float, ki: np.ndarray, dt: float,
) -> tuple:  # pragma: no cover - compiled  # fmt: skip
    """The achievable input for a command, and the integrators after the step (anti-windup).

    The command is first clipped to the actuator box ``[u_min, u_max]``; with rotors, the box's
    output is then allocated to the four rotors within their limits
    (:func:`swarm_env.physics.rotors.allocate`), whose mix is what can be achieved. An
    integrator advances by ``dt e`` unless the channel it drives (x -> My, y -> Mx, z -> T) is
    saturated and integrating would push it further (conditional integration).

    Args:
        uc: the command (law + residual, or the direct input), 4 floats.
        e: the position errors ``r - x`` (x, y, z), m.
        xi: the integrators.
        direct: no LQR-I: the integrators stay.
        u_min, u_max: the actuator box.
        rotors_on: allocate to rotors.
        mixer, inverse, f_max: the rotor mixer, its inverse and the per-rotor limit.
        ki: the integral gain (its signs decide which way is "further").
        dt: control period, s.

    Returns:
        ``(u, f_cmd, xi_next)``: the achievable input (4), the rotor commands (4; zeros without
        rotors) and the integrators after the step (3).
    """
    sat = (
        min(max(uc[0], u_min[0]), u_max[0]),
        min(max(uc[1], u_min[1]), u_max[1]),
        min(max(uc[2], u_min[2]), u_max[2]),
        min(max(uc[3], u_min[3]), u_max[3]),
    )
    f_cmd = (0.0, 0.0, 0.0, 0.0)
    if rotors_on:
        f_cmd, sat = _allocate(sat, inverse, mixer, f_max)
    ex, ey, ez = e
    ix, iy, iz = xi
    nx, ny, nz = ix, iy, iz
    if not direct:
        excess = uc[0] - sat[0]
        if not (excess != 0.0 and ki[0, 2] * ez * excess > 0.0):
            nz = iz + dt * ez
        excess = uc[1] - sat[1]
        if not (excess != 0.0 and ki[1, 1] * ey * excess > 0.0):
            ny = iy + dt * ey
        excess = uc[2] - sat[2]
        if not (excess != 0.0 and ki[2, 0] * ex * excess > 0.0):
            nx = ix + dt * ex
    return sat, f_cmd, (nx, ny, nz)


@nb.njit(**_JIT)
def contact(
    s: tuple, t1: float, pose: np.ndarray, cp: tuple, ext: tuple, slot_x: float, slot_y: float, mass: float
) -> tuple:  # pragma: no cover - compiled
    """Touchdown or failure of a flying drone in (true) state ``s`` after a sub-step ending at ``t1``.

    Touchdown: the drone is at or below the deck surface, inside the deck rectangle. Failures, in
    this order: water (below sea level outside the deck), tilt beyond the limit, leaving the
    arena or going above the ceiling.

    Args:
        s: the drone's state, 12 floats.
        t1: time at the end of the sub-step, s.
        pose: the true deck pose (16,) at ``t1``.
        cp: the contact parameters (``StepParams.contact``) as a tuple.
        ext: the deck rectangle as a tuple.
        slot_x, slot_y: the drone's slot in deck coordinates, m.
        mass: kg.

    Returns:
        ``(code, record, below)``: :data:`TOUCHED_DOWN`, a failure code or :data:`NO_CONTACT`;
        the touchdown record (8 floats, :class:`~swarm_env.swarm.outcomes.Touchdown` order: time,
        normal speed into the deck, tangential speed relative to the deck surface, impact
        energy, landing error, deck x, deck y, tilt), zeros unless touched down; and the deck
        point below the drone: its deck coordinates and the drone's height above it, m.
    """
    sf = surface_below(pose, s[9], s[10])
    dx, dy = sf[1], sf[2]
    below = (dx, dy, s[11] - sf[0])
    on_deck = ext[0] <= dx <= ext[1] and ext[2] <= dy <= ext[3]
    if on_deck and s[11] <= sf[0]:
        m = body_to_inertial(s)
        vx = m[0] * s[0] + m[1] * s[1] + m[2] * s[2] - sf[3]
        vy = m[3] * s[0] + m[4] * s[1] + m[5] * s[2] - sf[4]
        vz = m[6] * s[0] + m[7] * s[1] + m[8] * s[2] - sf[5]
        vn = vx * sf[6] + vy * sf[7] + vz * sf[8]
        tx, ty, tz = vx - vn * sf[6], vy - vn * sf[7], vz - vn * sf[8]
        # the body's up axis is minus the third column of M
        cos_tilt = -(m[2] * sf[6] + m[5] * sf[7] + m[8] * sf[8])
        record = (
            t1,
            -vn,
            math.sqrt(tx * tx + ty * ty + tz * tz),
            0.5 * mass * (vx * vx + vy * vy + vz * vz),
            math.hypot(dx - slot_x, dy - slot_y),
            dx,
            dy,
            math.degrees(math.acos(min(1.0, max(-1.0, cos_tilt)))),
        )
        return TOUCHED_DOWN, record, below
    code = NO_CONTACT
    if not on_deck and s[11] <= cp[C_WATER]:
        code = WATER
    elif (
        # cos(t) cos(p) >= 1 - (t^2 + p^2) / 2: skip the trigonometry while far from the limit
        s[6] * s[6] + s[7] * s[7] > 2.0 * (1.0 - cp[C_COS_TILT]) and math.cos(s[6]) * math.cos(s[7]) < cp[C_COS_TILT]
    ):
        code = TILT_LIMIT
    elif (s[9] - pose[0]) ** 2 + (s[10] - pose[1]) ** 2 > cp[C_ARENA] * cp[C_ARENA] or s[11] > cp[C_CEILING]:
        code = OUT_OF_ARENA
    return code, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), below


@nb.njit(**_JIT)
def ride_deck(sw: np.ndarray, i: int, pose: np.ndarray, dx: float, dy: float) -> None:  # pragma: no cover - compiled
    """A landed drone rides the deck: on its touchdown point (dx, dy), moving with it, attitude kept,
    rates zero, body velocity = M^T (surface velocity)."""
    x, y, z = deck_point(pose, dx, dy)
    sf = surface_below(pose, x, y)
    m = body_to_inertial(load_state(sw, i))
    sw[i, 0] = m[0] * sf[3] + m[3] * sf[4] + m[6] * sf[5]
    sw[i, 1] = m[1] * sf[3] + m[4] * sf[4] + m[7] * sf[5]
    sw[i, 2] = m[2] * sf[3] + m[5] * sf[4] + m[8] * sf[5]
    sw[i, 3] = 0.0
    sw[i, 4] = 0.0
    sw[i, 5] = 0.0
    sw[i, 9] = x
    sw[i, 10] = y
    sw[i, 11] = z


@nb.njit(**_JIT)
def collisions(
    sw: np.ndarray, st: np.ndarray, fl: np.ndarray, safe_distance: float, landed_collide: bool
) -> None:  # pragma: no cover - compiled
    """Drones closer than the safe distance collide: two flying drones fail both; a flying drone that
    hits a landed one fails alone, unless landed drones are physical (``landed_collide``, the
    physical touchdown model: they stay on their gear), where both fail, landed or not.

    Args:
        sw: the world's states (N, 12).
        st: the world's status (N,), updated.
        fl: the world's failure codes (N,), updated.
        safe_distance: m.
        landed_collide: a landed drone in a collision fails too.
    """
    n_drones = sw.shape[0]
    safe2 = safe_distance * safe_distance
    for i in range(n_drones):
        for k in range(i + 1, n_drones):
            si, sk = st[i], st[k]
            if si == FAILED or sk == FAILED or (si != FLYING and sk != FLYING and not landed_collide):
                continue
            ddx = sw[i, 9] - sw[k, 9]
            ddy = sw[i, 10] - sw[k, 10]
            ddz = sw[i, 11] - sw[k, 11]
            if ddx * ddx + ddy * ddy + ddz * ddz < safe2:
                if si == FLYING or landed_collide:
                    st[i] = FAILED
                    fl[i] = COLLISION
                if sk == FLYING or landed_collide:
                    st[k] = FAILED
                    fl[k] = COLLISION

"""The compiled control step of the batched simulator: references, LQR-I, RK4 and contact.

One call advances every world by one control period. Per world it evaluates the deck once
per physics sub-step and, per drone, the formation reference (from the parent's measured
state at the start of the step), the LQR-I command plus the caller's residual, the actuator
limits with anti-windup, the RK4 sub-steps and the touchdown and failure checks. The loops
are compiled (numba); no Python runs per drone or per world.

Everything here works on plain arrays; :mod:`swarm_env.swarm.simulator` owns them.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from swarm_env._numba import compile_twice
from swarm_env.physics.deck import deck_kinematics_into, deck_point, surface_below
from swarm_env.physics.quadrotor import body_to_inertial, load_state, rk4, store_state

# drone status codes
FLYING, LANDED, FAILED = 0, 1, 2
# failure codes, indices into scenario.FAILURE_REASONS
WATER, COLLISION, TILT_LIMIT, OUT_OF_ARENA, NON_FINITE = 1, 2, 3, 4, 5
# columns of the touchdown record
TD_TIME, TD_NORMAL, TD_TANGENTIAL, TD_ENERGY, TD_ERROR, TD_DECK_X, TD_DECK_Y, TD_TILT = range(8)
N_TD = 8
# law codes
LAW_PAPER, LAW_TRACKING = 0, 1
# columns of the formation parameters
F_T_LAND, F_FILTER_A, F_Z0 = 0, 1, 2
# columns of the contact parameters
C_SAFE, C_COS_TILT, C_ARENA, C_CEILING, C_WATER = 0, 1, 2, 3, 4


@nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def formation_reference(
    sw: np.ndarray, i: int, parents: np.ndarray, offsets: np.ndarray, lx: float, ly: float, zf: float
) -> tuple[float, float, float]:  # pragma: no cover - compiled
    """Position reference of drone ``i`` of one world (paper section 3).

    The leader tracks its slot on the deck, ``(lx, ly)`` in world axes, at the filtered
    altitude ``zf``; a follower tracks its parent's measured position plus its offset.

    Args:
        sw: the world's states (n_drones, 12).
        i: drone index.
        parents: (n_drones,) parent indices, -1 for the leader.
        offsets: (n_drones, 3) offsets to the parent, m.
        lx, ly: the leader's slot in world axes, m.
        zf: the leader's filtered altitude reference, m.
    """
    p = parents[i]
    if p < 0:
        return lx, ly, zf
    return sw[p, 9] + offsets[i, 0], sw[p, 10] + offsets[i, 1], sw[p, 11] + offsets[i, 2]


def step_worlds(
    state: np.ndarray,  # (W, N, 12) in/out
    integ: np.ndarray,  # (W, N, 3) in/out
    zfilt: np.ndarray,  # (W,) in/out
    step_count: np.ndarray,  # (W,) int64 in/out
    status: np.ndarray,  # (W, N) int8 in/out
    failure: np.ndarray,  # (W, N) int8 in/out
    touchdown: np.ndarray,  # (W, N, 8) out on touchdown
    ride: np.ndarray,  # (W, N, 2) deck coordinates of a landed drone
    command: np.ndarray,  # (W, N, 4) out: applied input
    baseline: np.ndarray,  # (W, N, 4) out: the LQR-I command before the residual
    reference: np.ndarray,  # (W, N, 4) out: position reference and yaw reference
    deck: np.ndarray,  # (W, 14) in/out: deck pose, advanced to the end of the step
    residual: np.ndarray,  # (W, N, 4) additive input, or the input itself when direct
    setpoint: np.ndarray,  # (W, N, 4) offsets (dx, dy, dz, dpsi) on the reference
    direct: bool,
    active: np.ndarray,  # (W,) bool: worlds to advance
    consts: tuple,  # (m, g, Jx, Jy, Jz)
    dt: float,
    substeps: int,
    law: int,
    kp: np.ndarray,  # (4, 12)
    ki: np.ndarray,  # (4, 3)
    u_trim: np.ndarray,  # (4,)
    u_min: np.ndarray,  # (4,)
    u_max: np.ndarray,  # (4,)
    parents: np.ndarray,  # (N,) int64
    offsets: np.ndarray,  # (N, 3)
    slots: np.ndarray,  # (N, 2)
    fparams: np.ndarray,  # (3,) t_land, filter a, z0 reference
    deck_p0: np.ndarray,  # (W, 3)
    deck_vel: np.ndarray,  # (3,)
    waves: np.ndarray,  # (W, 3, K, 3)
    extent: np.ndarray,  # (4,)
    cparams: np.ndarray,  # (5,) safe distance, cos tilt limit, arena radius, ceiling, water level
) -> None:  # pragma: no cover - compiled
    """Advance every active world by one control period (shapes in the comments above)."""
    n_worlds, n_drones = state.shape[0], state.shape[1]
    mass = consts[0]
    h = dt / substeps
    filter_a = fparams[F_FILTER_A]
    tau_inv = (1.0 - filter_a) / dt  # ~ 1 / tau, for the filter's rate
    arena2 = cparams[C_ARENA] * cparams[C_ARENA]
    tilt_fast = 2.0 * (1.0 - cparams[C_COS_TILT])
    for w in nb.prange(n_worlds):  # a plain range unless compiled with parallel=True
        if not active[w]:
            continue
        pose = deck[w]  # the world's deck pose, advanced in place to the end of the step
        sw = state[w]
        t0 = step_count[w] * dt
        deck_kinematics_into(t0, deck_p0[w], deck_vel, waves[w], pose)
        # The leader's altitude reference: a step to the deck height at t_land, through Gzr.
        lx, ly, lz = deck_point(pose, slots[0, 0], slots[0, 1])
        z_in = fparams[F_Z0] if t0 < fparams[F_T_LAND] else lz
        zf = zfilt[w]
        # The reference velocity of the whole formation - the leader's slot velocity and the
        # filter's rate - passed down the tree with the references (tracking law); feeding the
        # parent's measured velocity forward instead amplifies oscillations from level to level.
        sf = surface_below(pose, lx, ly)
        vrx, vry, vrz = sf[3], sf[4], (z_in - zf) * tau_inv
        for i in range(n_drones):
            if status[w, i] != FLYING:
                continue
            s = load_state(sw, i)
            rx, ry, rz = formation_reference(sw, i, parents, offsets, lx, ly, zf)
            rx += setpoint[w, i, 0]
            ry += setpoint[w, i, 1]
            rz += setpoint[w, i, 2]
            psi_ref = setpoint[w, i, 3]
            reference[w, i, 0] = rx
            reference[w, i, 1] = ry
            reference[w, i, 2] = rz
            reference[w, i, 3] = psi_ref
            ex, ey, ez = rx - s[9], ry - s[10], rz - s[11]
            # x_ref: zero for the paper's law (absolute state), the reference state for tracking
            if law == LAW_TRACKING:
                # body axes at level attitude: vx = dx/dt, vy = dy/dt, vz = -dz/dt
                xr = (vrx, vry, -vrz, 0.0, 0.0, 0.0, 0.0, 0.0, psi_ref, rx, ry, rz)
            else:
                xr = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, psi_ref, 0.0, 0.0, 0.0)
            ix, iy, iz = integ[w, i, 0], integ[w, i, 1], integ[w, i, 2]
            u0 = u1 = u2 = u3 = 0.0
            for c in range(4):
                acc = u_trim[c] + ki[c, 0] * ix + ki[c, 1] * iy + ki[c, 2] * iz
                for k in range(12):
                    acc -= kp[c, k] * (s[k] - xr[k])
                baseline[w, i, c] = acc
                uc = residual[w, i, c] if direct else acc + residual[w, i, c]
                sat = min(max(uc, u_min[c]), u_max[c])
                command[w, i, c] = sat
                # Conditional integration: freeze the integrator that drives a saturated
                # channel (x -> My, y -> Mx, z -> T) when integrating would push it further.
                excess = uc - sat
                if c == 0:
                    u0 = sat
                    if not direct and not (excess != 0.0 and ki[0, 2] * ez * excess > 0.0):
                        integ[w, i, 2] = iz + dt * ez
                elif c == 1:
                    u1 = sat
                    if not direct and not (excess != 0.0 and ki[1, 1] * ey * excess > 0.0):
                        integ[w, i, 1] = iy + dt * ey
                elif c == 2:
                    u2 = sat
                    if not direct and not (excess != 0.0 and ki[2, 0] * ex * excess > 0.0):
                        integ[w, i, 0] = ix + dt * ex
                else:
                    u3 = sat
            # the step's input, held over the physics sub-steps (zero-order hold)
            command[w, i, 0], command[w, i, 1], command[w, i, 2], command[w, i, 3] = u0, u1, u2, u3
        zfilt[w] = filter_a * zf + (1.0 - filter_a) * z_in
        for j in range(substeps):
            t1 = t0 + (j + 1) * h
            deck_kinematics_into(t1, deck_p0[w], deck_vel, waves[w], pose)
            for i in range(n_drones):
                st = status[w, i]
                if st == FLYING:
                    u = (command[w, i, 0], command[w, i, 1], command[w, i, 2], command[w, i, 3])
                    s = rk4(load_state(sw, i), u, h, consts)
                    finite = True
                    for k in range(12):
                        finite = finite and math.isfinite(s[k])
                    if not finite:
                        # keep the last finite state, so followers and metrics stay finite
                        status[w, i] = FAILED
                        failure[w, i] = NON_FINITE
                        continue
                    store_state(sw, i, s)
                    sf = surface_below(pose, s[9], s[10])
                    dx, dy = sf[1], sf[2]
                    on_deck = extent[0] <= dx <= extent[1] and extent[2] <= dy <= extent[3]
                    if on_deck and s[11] <= sf[0]:
                        m = body_to_inertial(s)
                        vx = m[0] * s[0] + m[1] * s[1] + m[2] * s[2] - sf[3]
                        vy = m[3] * s[0] + m[4] * s[1] + m[5] * s[2] - sf[4]
                        vz = m[6] * s[0] + m[7] * s[1] + m[8] * s[2] - sf[5]
                        vn = vx * sf[6] + vy * sf[7] + vz * sf[8]
                        tx, ty, tz = vx - vn * sf[6], vy - vn * sf[7], vz - vn * sf[8]
                        # the body's up axis is minus the third column of M
                        cos_tilt = -(m[2] * sf[6] + m[5] * sf[7] + m[8] * sf[8])
                        touchdown[w, i, TD_TIME] = t1
                        touchdown[w, i, TD_NORMAL] = -vn
                        touchdown[w, i, TD_TANGENTIAL] = math.sqrt(tx * tx + ty * ty + tz * tz)
                        touchdown[w, i, TD_ENERGY] = 0.5 * mass * (vx * vx + vy * vy + vz * vz)
                        touchdown[w, i, TD_ERROR] = math.hypot(dx - slots[i, 0], dy - slots[i, 1])
                        touchdown[w, i, TD_DECK_X] = dx
                        touchdown[w, i, TD_DECK_Y] = dy
                        touchdown[w, i, TD_TILT] = math.degrees(math.acos(min(1.0, max(-1.0, cos_tilt))))
                        ride[w, i, 0] = dx
                        ride[w, i, 1] = dy
                        status[w, i] = LANDED
                        st = LANDED
                    elif not on_deck and s[11] <= cparams[C_WATER]:
                        status[w, i] = FAILED
                        failure[w, i] = WATER
                    elif (
                        # cos(t) cos(p) >= 1 - (t^2 + p^2) / 2: skip the trigonometry while far from the limit
                        s[6] * s[6] + s[7] * s[7] > tilt_fast and math.cos(s[6]) * math.cos(s[7]) < cparams[C_COS_TILT]
                    ):
                        status[w, i] = FAILED
                        failure[w, i] = TILT_LIMIT
                    elif (s[9] - pose[0]) ** 2 + (s[10] - pose[1]) ** 2 > arena2 or s[11] > cparams[C_CEILING]:
                        status[w, i] = FAILED
                        failure[w, i] = OUT_OF_ARENA
                if st == LANDED:
                    # A landed drone rides the deck: on its touchdown point, moving with it,
                    # attitude kept, rates zero, body velocity = M^T (surface velocity).
                    x, y, z = deck_point(pose, ride[w, i, 0], ride[w, i, 1])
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
        # collisions, at the end of the control step
        safe2 = cparams[C_SAFE] * cparams[C_SAFE]
        for i in range(n_drones):
            for k in range(i + 1, n_drones):
                si, sk = status[w, i], status[w, k]
                if si == FAILED or sk == FAILED or (si != FLYING and sk != FLYING):
                    continue
                ddx = sw[i, 9] - sw[k, 9]
                ddy = sw[i, 10] - sw[k, 10]
                ddz = sw[i, 11] - sw[k, 11]
                if ddx * ddx + ddy * ddy + ddz * ddz < safe2:
                    if si == FLYING:
                        status[w, i] = FAILED
                        failure[w, i] = COLLISION
                    if sk == FLYING:
                        status[w, k] = FAILED
                        failure[w, k] = COLLISION
        step_count[w] += 1


#: The step with the worlds spread over numba's threads; the same results as the serial one.
#: The one-core step: the worlds one after another.
step_worlds, step_worlds_parallel = compile_twice(step_worlds)

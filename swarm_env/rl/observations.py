"""Per-drone observations: what a drone can sense or be told over its link, scaled to order one.

One compiled pass fills ``(n_worlds, n_drones, OBS_DIM)`` float32 for every drone of every
world; the PettingZoo env shows one world's rows as a dict, the vector env all rows.
Every feature is clipped to [-10, 10] (so +-inf becomes +-10) and NaN becomes 0, so an
observation is always finite.

With the scenario's recovery procedure on, the envs append :data:`RECOVERY_FEATURES` after
:data:`OBS_FEATURES` (:class:`RecoveryObserver`: the phase, the deck forecast at the slot, the
quiescence index, the envelope verdict); with it off (``paper``, ``rough_sea``) the observation is
the :data:`OBS_DIM` features alone. Appended, not interleaved: the first :data:`OBS_DIM` values mean
the same with recovery on or off.
"""

from __future__ import annotations

import math
from typing import Any

import numba as nb
import numpy as np

from swarm_env._numba import compile_twice
from swarm_env.physics.deck import deck_point, surface_below
from swarm_env.physics.quadrotor import body_to_inertial, load_state
from swarm_env.swarm.outcomes import Status
from swarm_env.swarm.step_parts import F_SINK, formation_reference, recovery_reference

__all__ = [
    "OBS_DIM", "OBS_FEATURES", "OBS_LIMIT", "PHASE_LABELS", "RECOVERY_FEATURES", "RECOVERY_HORIZONS_S",
    "RECOVERY_OBS_DIM", "RECOVERY_REFRESH_S", "RecoveryObserver", "observe_into", "recovery_enabled",
]  # fmt: skip

#: (name, scale, meaning) of each observation index; the value is ``quantity / scale``.
OBS_FEATURES: tuple[tuple[str, float, str], ...] = (
    ("vx", 5.0, "body velocity x, m/s"),
    ("vy", 5.0, "body velocity y, m/s"),
    ("vz", 5.0, "body velocity z (down), m/s"),
    ("wx", 2.0, "body rate x, rad/s"),
    ("wy", 2.0, "body rate y, rad/s"),
    ("wz", 2.0, "body rate z, rad/s"),
    ("theta", 0.5, "pitch, rad"),
    ("phi", 0.5, "roll, rad"),
    ("psi", 0.5, "yaw, rad"),
    ("ref_err_x", 10.0, "formation reference minus position, x, m"),
    ("ref_err_y", 10.0, "formation reference minus position, y, m"),
    ("ref_err_z", 10.0, "formation reference minus position, z, m"),
    ("parent_vx", 5.0, "parent's inertial velocity x (leader: deck at its slot), m/s"),
    ("parent_vy", 5.0, "parent's inertial velocity y (leader: deck at its slot), m/s"),
    ("parent_vz", 5.0, "parent's inertial velocity z (leader: deck at its slot), m/s"),
    ("slot_dx", 10.0, "position relative to the landing slot, deck x, m"),
    ("slot_dy", 10.0, "position relative to the landing slot, deck y, m"),
    ("height", 10.0, "height above the deck surface below, m"),
    ("rel_vz", 2.0, "vertical speed relative to the deck surface below, m/s"),
    ("deck_vx", 2.0, "deck surface velocity x below the drone, m/s"),
    ("deck_vy", 2.0, "deck surface velocity y below the drone, m/s"),
    ("deck_vz", 2.0, "deck surface velocity z below the drone, m/s"),
    ("deck_roll", 0.1, "deck roll, rad"),
    ("deck_pitch", 0.1, "deck pitch, rad"),
    ("nb1_dx", 10.0, "nearest other drone minus own position, x, m"),
    ("nb1_dy", 10.0, "nearest other drone minus own position, y, m"),
    ("nb1_dz", 10.0, "nearest other drone minus own position, z, m"),
    ("nb2_dx", 10.0, "second-nearest other drone minus own position, x, m"),
    ("nb2_dy", 10.0, "second-nearest other drone minus own position, y, m"),
    ("nb2_dz", 10.0, "second-nearest other drone minus own position, z, m"),
    ("is_leader", 1.0, "1 for the leader, 0 for a follower"),
    ("level", 3.0, "depth in the formation tree (0 leader ... 3)"),
    ("lqri_thrust", 1.0, "LQR-I thrust of the last step over m g, minus 1"),
    ("lqri_mx", 0.05, "LQR-I roll torque of the last step, N m"),
    ("lqri_my", 0.05, "LQR-I pitch torque of the last step, N m"),
    ("lqri_mz", 0.05, "LQR-I yaw torque of the last step, N m"),
    ("t_since_land_cmd", 30.0, "time since the landing command (negative before), s"),
)
OBS_DIM = len(OBS_FEATURES)
FAILED = int(Status.FAILED)
OBS_LIMIT = 10.0
_SCALES = np.array([1.0 / f[1] for f in OBS_FEATURES])


def observe_into(
    out: np.ndarray,  # (W, N, OBS_DIM) float32
    slot_distance: np.ndarray,  # (W, N) out: true horizontal distance to the slot, m
    truth: np.ndarray,  # (W, N, 12) true states (the slot distance, for the rewards)
    truth_deck: np.ndarray,  # (W, 16) true deck pose
    state: np.ndarray,  # (W, N, 12) measured states (the features)
    deck: np.ndarray,  # (W, 16) sensed deck pose
    received: np.ndarray,  # (W, N, 3) each follower's received parent position (no rows: links off)
    status: np.ndarray,  # (W, N) Status
    below: np.ndarray,  # (W, N, 3) the deck point below each drone (height in column 2), m
    formation: np.ndarray,  # (5,) StepParams.formation
    zfilt: np.ndarray,  # (W,)
    time: np.ndarray,  # (W,)
    baseline: np.ndarray,  # (W, N, 4)
    parents: np.ndarray,
    offsets: np.ndarray,  # (W, N, 3) world-axes offsets
    slots: np.ndarray,
    levels: np.ndarray,
    hover_thrust: float,
    t_land: float,
    inv_scale: np.ndarray,  # (OBS_DIM,)
    worlds: np.ndarray,  # (K,) worlds to fill
    features: bool,  # False: only the slot distances (a held action's inner steps)
    recovery_on: bool,  # StepParams.recovery_on
    recovery: np.ndarray,  # (W, N, 7) WorldArrays.recovery (no rows without recovery)
    recovery_params: np.ndarray,  # (2,) StepParams.recovery
) -> None:  # pragma: no cover - compiled
    """Fill the observations of the listed worlds (see :data:`OBS_FEATURES`) from what the drones
    sense (the measured states and deck, the received parent positions), and each drone's true
    horizontal distance to its slot in deck coordinates (for the rewards).

    ``ref_err`` is the formation reference the next step's controller tracks minus the sensed
    position: both come from :func:`~swarm_env.swarm.step_parts.formation_reference`, on what the
    next step starts from (the drones' status, their sensed states, the received positions, the
    altitude filter, the deck below each drone), so the rejoin rule and the touchdown sink show
    here as they act there. A drone the recovery procedure has taken over tracks its station and
    descent instead (:func:`~swarm_env.swarm.step_parts.recovery_reference`, on the sensed deck at
    the next step's start), as the step does. The reference excludes the set-point action's offset
    (the action adds it to this reference). It is computed for every drone, also one that flies no more.
    """
    n_drones = state.shape[1]
    links = received.shape[0] > 0
    for wi in nb.prange(worlds.shape[0]):  # a plain range unless compiled with parallel=True
        w = worlds[wi]
        f = np.empty(OBS_DIM)
        vel = np.empty((n_drones, 3))  # inertial velocities, computed once per drone
        tw = truth[w]
        tpose = truth_deck[w]
        if not features:
            for i in range(n_drones):
                sf = surface_below(tpose, tw[i, 9], tw[i, 10])
                slot_distance[w, i] = math.hypot(sf[1] - slots[i, 0], sf[2] - slots[i, 1])
            continue
        sw = state[w]
        pose = deck[w]
        lx, ly, _ = deck_point(pose, slots[0, 0], slots[0, 1])
        lead = surface_below(pose, lx, ly)
        leader = (lx, ly, zfilt[w])
        st = status[w]
        ref = np.empty((n_drones, 3))  # the formation references, in index order (rejoin reads a parent's)
        near = received[w] if links else sw  # links off: a stand-in of that type, never read
        for i in range(n_drones):
            s = load_state(sw, i)
            m = body_to_inertial(s)
            vel[i, 0] = m[0] * s[0] + m[1] * s[1] + m[2] * s[2]
            vel[i, 1] = m[3] * s[0] + m[4] * s[1] + m[5] * s[2]
            vel[i, 2] = m[6] * s[0] + m[7] * s[1] + m[8] * s[2]
        for i in range(n_drones):
            s = load_state(sw, i)
            for k in range(9):
                f[k] = s[k]
            off = (offsets[w, i, 0], offsets[w, i, 1], offsets[w, i, 2])
            height = below[w, i, 2]
            rx, ry, rz = formation_reference(i, st, parents, sw, links, near, ref, off, leader, height, formation)
            ref[i, 0], ref[i, 1], ref[i, 2] = rx, ry, rz  # a failed parent's, which rejoining children read
            if recovery_on and st[i] != FAILED and recovery[w, i, 0] > 0.0:
                rx, ry, rz, _, _, _ = recovery_reference(pose, time[w], recovery[w, i], recovery_params,
                                                         formation[F_SINK])  # fmt: skip
            f[9] = rx - s[9]
            f[10] = ry - s[10]
            f[11] = rz - s[11]
            p = parents[i]
            if p < 0:
                f[12], f[13], f[14] = lead[3], lead[4], lead[5]
            else:
                f[12], f[13], f[14] = vel[p, 0], vel[p, 1], vel[p, 2]
            sf = surface_below(pose, s[9], s[10])
            f[15] = sf[1] - slots[i, 0]
            f[16] = sf[2] - slots[i, 1]
            if tw is sw:
                slot_distance[w, i] = math.hypot(f[15], f[16])
            else:  # the rewards' distance is the truth's
                tf = surface_below(tpose, tw[i, 9], tw[i, 10])
                slot_distance[w, i] = math.hypot(tf[1] - slots[i, 0], tf[2] - slots[i, 1])
            f[17] = s[11] - sf[0]
            f[18] = vel[i, 2] - sf[5]
            f[19], f[20], f[21] = sf[3], sf[4], sf[5]
            f[22], f[23] = pose[6], pose[7]
            # two nearest other drones
            d1 = d2 = math.inf
            j1 = j2 = -1
            for j in range(n_drones):
                if j == i:
                    continue
                ddx, ddy, ddz = sw[j, 9] - s[9], sw[j, 10] - s[10], sw[j, 11] - s[11]
                d = ddx * ddx + ddy * ddy + ddz * ddz
                if d < d1:
                    d2, j2 = d1, j1
                    d1, j1 = d, j
                elif d < d2:
                    d2, j2 = d, j
            f[24] = sw[j1, 9] - s[9]
            f[25] = sw[j1, 10] - s[10]
            f[26] = sw[j1, 11] - s[11]
            if j2 < 0:  # a single drone has one neighbour
                j2 = j1
            f[27] = sw[j2, 9] - s[9]
            f[28] = sw[j2, 10] - s[10]
            f[29] = sw[j2, 11] - s[11]
            f[30] = 1.0 if p < 0 else 0.0
            f[31] = levels[i]
            f[32] = baseline[w, i, 0] / hover_thrust - 1.0
            f[33], f[34], f[35] = baseline[w, i, 1], baseline[w, i, 2], baseline[w, i, 3]
            f[36] = time[w] - t_land
            for k in range(OBS_DIM):
                v = f[k] * inv_scale[k]
                v = 0.0 if v != v else v  # NaN -> 0; +-inf is clipped below
                out[w, i, k] = min(max(v, -OBS_LIMIT), OBS_LIMIT)


observe_into, observe_into_parallel = compile_twice(observe_into)


def observation_scales() -> np.ndarray:
    """``1 / scale`` of each feature, (OBS_DIM,)."""
    return _SCALES.copy()


# --------------------------------------------------------------- the recovery procedure's features
#: Horizons of the deck forecast in the recovery observations, s (a descent from the hold takes ~8 s).
RECOVERY_HORIZONS_S = (1.0, 3.0, 5.0)
#: How often the recovery observations' forecast and quiescence index are recomputed, s: a forecast and a
#: quiescence index of the history predictor cost ~0.3 ms for ten slots, ~40 % of a control step if
#: recomputed every decision period (0.1 s); every 0.5 s they cost a few per cent, and the forecast
#: they hold is at most that old (the predictor itself still takes in the deck every decision period).
RECOVERY_REFRESH_S = 0.5
#: The recovery procedure's phases, in code order (:class:`~swarm_env.swarm.outcomes.Phase`).
PHASE_LABELS = ("approach", "holding", "cleared", "descending", "waved_off", "landed", "failed")
_FORECAST = (("heave", 2.0, "m"), ("heave_rate", 2.0, "m/s"), ("roll", 0.1, "rad"), ("pitch", 0.1, "rad"))

#: (name, scale, meaning) of the features appended after :data:`OBS_FEATURES` when the scenario's
#: recovery procedure is on: the drone's phase (one-hot), the deck forecast at its slot over
#: :data:`RECOVERY_HORIZONS_S`, the quiescence index over a descent, and the episode's envelope verdict.
RECOVERY_FEATURES: tuple[tuple[str, float, str], ...] = (
    *((f"phase_{label}", 1.0, f"1 in the phase {label!r} of the recovery, else 0") for label in PHASE_LABELS),
    *(
        (f"fc_{name}_{h:g}s", scale, f"predicted deck {name.replace('_', ' ')} at the slot in {h:g} s, {unit}")
        for h in RECOVERY_HORIZONS_S
        for name, scale, unit in _FORECAST
    ),
    ("quiescence", 1.0, "predicted quiescence index at the slot over a descent (<= 1: within the deck limits)"),
    ("envelope_go", 1.0, "1 when the episode is inside the operating envelope (GO), else 0"),
)
RECOVERY_OBS_DIM = len(RECOVERY_FEATURES)
_N_PHASES = len(PHASE_LABELS)
_RECOVERY_SCALES = np.array([1.0 / f[1] for f in RECOVERY_FEATURES], dtype=np.float64)


def recovery_enabled(scenario: Any) -> bool:
    """Whether a scenario has its recovery procedure on (``[recovery] enabled``)."""
    return bool(getattr(getattr(scenario, "recovery", None), "enabled", False))


class RecoveryObserver:
    """The recovery features (:data:`RECOVERY_FEATURES`) of every drone of a simulator with recovery on.

    The forecast and the quiescence index come from the deck predictor the recovery manager clears
    drones with (``clearance = "lull"``: the sensed deck history; ``"oracle"``: the true future deck,
    and the observations then carry the oracle's information too); under ``"schedule"`` the observer
    runs its own :class:`~swarm_env.swarm.deck_prediction.HistoryPredictor` on the sensed deck, so a
    drone is told nothing it could not know. The own predictor takes in the deck every decision period
    (``RecoveryConfig.decision_period_s``, 0.1 s), as the manager's does; the forecast and the
    quiescence index are recomputed every :data:`RECOVERY_REFRESH_S` (0.5 s) of each world's clock
    and at reset; the phase is read every step, the envelope verdict at each refresh.

    Args:
        sim: a :class:`~swarm_env.swarm.simulator.SwarmSimulator` whose scenario has recovery on.
    """

    def __init__(self, sim: Any) -> None:
        manager = sim.recovery
        if manager is None:
            raise ValueError("RecoveryObserver: expected a simulator with recovery enabled, got recovery off")
        cfg = sim.scenario.recovery
        self.own_predictor = manager.predictor is None
        if self.own_predictor:
            from swarm_env.swarm.deck_prediction import make_predictor

            self.predictor = make_predictor("history", sim, cfg.decision_period_s)
        else:
            self.predictor = manager.predictor
        self.every = int(manager.every)
        self.refresh_every = self.every * max(1, round(RECOVERY_REFRESH_S / cfg.decision_period_s))
        self.slots = np.ascontiguousarray(sim.slots[:, :2], dtype=np.float64)
        limit = float(getattr(self.predictor, "max_horizon_s", 12.0))
        self.horizons = np.array([h for h in RECOVERY_HORIZONS_S if h <= limit] or [limit])
        self.window_s = min(float(getattr(cfg, "descent_time_s", 8.0)), limit)
        w, n = sim.n_worlds, sim.n_drones
        # the features of every world, kept between steps: the forecast part is rewritten at the
        # decision period, the phase part every step (a row of the identity per phase code)
        self._out = np.zeros((w, n, RECOVERY_OBS_DIM), dtype=np.float32)
        self._eye = np.eye(_N_PHASES, dtype=np.float32)

    def reset(self, sim: Any, worlds: np.ndarray) -> None:
        """After ``sim.reset`` of ``worlds`` (indices): start the own predictor over, refresh the forecast."""
        if self.own_predictor:
            self.predictor.reset(sim, worlds)
        self._refresh(sim, worlds)

    def after_step(self, sim: Any) -> None:
        """After each control step: feed the own predictor at the decision period, refresh the forecast at
        :data:`RECOVERY_REFRESH_S`."""
        steps = sim.step_count
        if self.own_predictor and np.any(steps % self.every == 0):
            self.predictor.observe(sim)
        due = steps % self.refresh_every == 0
        if due.any():
            self._refresh(sim, np.flatnonzero(due))

    def _refresh(self, sim: Any, worlds: np.ndarray) -> None:
        fc = np.asarray(self.predictor.forecast(self.slots, self.horizons))  # (W, N, H, 4)
        q = np.asarray(self.predictor.quiescence(self.slots, self.window_s))  # (W, N)
        w, n = fc.shape[:2]
        deck = np.concatenate([fc.reshape(w, n, -1), q[..., None]], axis=-1)[worlds]
        deck *= _RECOVERY_SCALES[_N_PHASES:-1]
        np.nan_to_num(deck, copy=False, nan=0.0, posinf=OBS_LIMIT, neginf=-OBS_LIMIT)
        self._out[worlds, :, _N_PHASES:-1] = np.clip(deck, -OBS_LIMIT, OBS_LIMIT)
        self._out[worlds, :, -1] = (np.asarray(sim.envelope)[worlds] == 0)[:, None]

    def features(self, sim: Any) -> np.ndarray:
        """(W, N, RECOVERY_OBS_DIM) float32, scaled as :data:`RECOVERY_FEATURES`, clipped to
        [-OBS_LIMIT, OBS_LIMIT], NaN as 0 (as the other features): the observer's own buffer, which the
        next call overwrites (the envs copy it into their observations)."""
        self._out[..., :_N_PHASES] = self._eye[np.asarray(sim.phase)]
        return self._out

    def phase_labels(self, sim: Any, world: int) -> list[str]:
        """Each drone's phase label in ``world`` (``infos[agent]["phase"]``)."""
        return [PHASE_LABELS[int(p)] for p in np.asarray(sim.phase[world]).tolist()]

"""The batched swarm simulator: a thin stateful shell over the compiled control step.

:class:`SwarmSimulator` owns arrays shaped ``(n_worlds, n_drones, ...)`` and advances all
worlds by one control period per :meth:`SwarmSimulator.step`, optionally with an additive
command per drone (a residual), offsets on each drone's reference (a set-point residual), or
the command itself (``direct``). It knows nothing of RL: the PettingZoo env is a view of one
world, the SB3 vector env a view of many.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm_env import _validate as v
from swarm_env.physics.deck import deck_kinematics_into
from swarm_env.physics.quadrotor import N_CONTROLS, N_STATES, hover_control, linear_model
from swarm_env.swarm import kernel
from swarm_env.swarm.formation import agent_ids
from swarm_env.swarm.lqri import LAWS, LQRIGains, bumpless_integrators, lqri_gains
from swarm_env.swarm.scenario import FAILURE_REASONS, ScenarioConfig, make_scenario

__all__ = ["FAILED", "FLYING", "LANDED", "LANDING_FIELDS", "DroneOutcome", "SwarmSimulator"]

FLYING, LANDED, FAILED = kernel.FLYING, kernel.LANDED, kernel.FAILED


@dataclass(frozen=True)
class DroneOutcome:
    """How one drone's episode ended (the per-drone record of ``metrics.json``)."""

    id: str
    role: str
    parent: str | None
    level: int
    landed: bool
    touchdown_time_s: float | None
    landing_error_m: float | None
    normal_speed_mps: float | None
    tangential_speed_mps: float | None
    impact_energy_j: float | None
    touchdown_deck_xy: tuple[float, float] | None
    tilt_deg: float | None
    failure: str | None

    def landing_metrics(self) -> dict[str, Any]:
        """The landing fields (``landed`` ... ``failure``) by their ``metrics.json`` names."""
        return {name: getattr(self, name) for name in LANDING_FIELDS}


#: The per-drone landing fields of ``metrics.json`` and of an ended drone's ``infos``.
LANDING_FIELDS = (
    "landed", "touchdown_time_s", "landing_error_m", "normal_speed_mps", "tangential_speed_mps",
    "impact_energy_j", "touchdown_deck_xy", "tilt_deg", "failure",
)  # fmt: skip


class SwarmSimulator:
    """Many independent worlds of one scenario, stepped together.

    Args:
        scenario: a :class:`ScenarioConfig` or a preset name.
        n_worlds: number of worlds.
        law: LQR-I law, ``"paper"`` or ``"tracking"``; default the scenario's.
        seed: seed of the first reset (worlds get seeds ``seed, seed + 1, ...``).
        parallel: spread the worlds of each step over numba's threads (``numba.prange``;
            ``NUMBA_NUM_THREADS`` sets how many). The results are identical; the serial step
            (default) is the one-core kernel, and the one to call from several Python threads.

    Attributes:
        state: (n_worlds, n_drones, 12) drone states, eq. (5) order.
        integrators: (n_worlds, n_drones, 3) LQR-I integrators of the x, y, z errors.
        status: (n_worlds, n_drones) int8, :data:`FLYING`, :data:`LANDED` or :data:`FAILED`.
        failure: (n_worlds, n_drones) int8 failure codes (0 none; see ``FAILURE_REASONS``).
        touchdown: (n_worlds, n_drones, 8) touchdown record (time, normal speed, tangential
            speed, impact energy, landing error, deck x, deck y, tilt), NaN until touchdown.
        command: (n_worlds, n_drones, 4) input applied in the last step.
        baseline_command: (n_worlds, n_drones, 4) LQR-I command of the last step, before the residual.
        reference: (n_worlds, n_drones, 4) position reference (m) and yaw reference (rad) of the last step.
        parents: (n_drones,) parent of each drone, -1 for the leader.
        offsets: (n_drones, 3) offsets the followers keep to their parent under this law, m.
        deck: (n_worlds, 14) deck pose at the current time (``DECK_POSE_NAMES``).
        step_count: (n_worlds,) control steps since each world's reset.
    """

    def __init__(
        self,
        scenario: ScenarioConfig | str = "paper",
        n_worlds: int = 1,
        *,
        law: str | None = None,
        seed: int | None = None,
        parallel: bool = False,
    ) -> None:
        self.scenario = make_scenario(scenario)
        self._step_kernel = kernel.step_worlds_parallel if parallel else kernel.step_worlds
        self.n_worlds = v.positive_int("n_worlds", n_worlds)
        self.law = v.one_of("law", self.scenario.controller.law if law is None else law, LAWS)
        sc = self.scenario
        self.n_drones = sc.formation.n_drones
        self.agents = agent_ids(self.n_drones)
        self.dt = sc.control_period
        a, b = linear_model(sc.quad)
        self.gains: LQRIGains = lqri_gains(a, b, sc.controller.q, sc.controller.r, self.dt)
        self.u_trim = hover_control(sc.quad)
        self.u_min, self.u_max = sc.controller.limits.bounds
        self._consts = sc.quad.constants_tuple
        self.parents = sc.formation.parent_array
        self.offsets = sc.formation.offsets_for(self.law)
        self.slots = sc.formation.slots
        self.levels = sc.formation.levels
        self._fparams = np.array(
            [
                sc.formation.landing_command_time,
                np.exp(-self.dt / sc.formation.altitude_filter_time_constant),
                sc.formation.initial_altitude_reference,
            ]
        )
        self._deck_vel = np.asarray(sc.deck.velocity, dtype=np.float64)
        self._extent = np.asarray(sc.deck.extent, dtype=np.float64)
        ct = sc.contact
        self._cparams = np.array(
            [ct.safe_distance, np.cos(np.radians(ct.tilt_limit_deg)), ct.arena_radius, ct.ceiling, sc.deck.water_level]
        )
        w, n = self.n_worlds, self.n_drones
        self.state = np.zeros((w, n, N_STATES))
        self.integrators = np.zeros((w, n, 3))
        self.altitude_filter = np.zeros(w)
        self.step_count = np.zeros(w, dtype=np.int64)
        self.status = np.zeros((w, n), dtype=np.int8)
        self.failure = np.zeros((w, n), dtype=np.int8)
        self.touchdown = np.full((w, n, kernel.N_TD), np.nan)
        self._ride = np.zeros((w, n, 2))
        self.command = np.zeros((w, n, N_CONTROLS))
        self.baseline_command = np.zeros((w, n, N_CONTROLS))
        self.reference = np.zeros((w, n, 4))
        self.deck = np.zeros((w, 14))
        self._deck_p0 = np.tile(np.asarray(sc.deck.initial_position, dtype=np.float64), (w, 1))
        self._waves = np.tile(sc.deck.waves(), (w, 1, 1, 1))
        self._zeros = np.zeros((w, n, N_CONTROLS))
        self._all = np.ones(w, dtype=bool)
        self.seeds = np.zeros(w, dtype=np.int64)
        self.reset(seeds=None if seed is None else np.arange(w) + seed)

    # ------------------------------------------------------------------ state
    @property
    def time(self) -> np.ndarray:
        """(n_worlds,) time since each world's reset, s."""
        return self.step_count * self.dt

    @property
    def done(self) -> np.ndarray:
        """(n_worlds,) whether every drone of a world has landed or failed."""
        return np.all(self.status != FLYING, axis=1)

    @property
    def truncated(self) -> np.ndarray:
        """(n_worlds,) whether a world has reached the scenario's ``max_time``."""
        return self.step_count >= self.scenario.max_steps

    def reset(self, seeds: np.ndarray | int | None = None, worlds: np.ndarray | None = None) -> None:
        """Start new episodes.

        Args:
            seeds: one seed per reset world (or one int, giving ``seed, seed + 1, ...``);
                ``None`` draws fresh entropy. The same seed gives the same episode whatever
                the batch it runs in.
            worlds: indices (or a boolean mask) of the worlds to reset; default all.
        """
        idx = self.world_indices(worlds)
        if seeds is None:
            seeds = np.random.SeedSequence().generate_state(len(idx), dtype=np.uint32).astype(np.int64)
        elif np.ndim(seeds) == 0:
            seeds = int(seeds) + np.arange(len(idx))
        seeds = np.asarray(seeds, dtype=np.int64)
        if seeds.shape != (len(idx),):
            raise ValueError(f"seeds: expected {len(idx)} seeds for {len(idx)} worlds, got shape {seeds.shape}")
        sc = self.scenario
        fm, rnd = sc.formation, sc.randomisation
        p0 = np.asarray(fm.initial_positions, dtype=np.float64)
        for j, w in enumerate(idx):
            # Per-world draws keep an episode identical whatever batch it runs in.
            rng = np.random.default_rng(int(seeds[j]))
            s = np.zeros((self.n_drones, N_STATES))
            s[:, 9:12] = p0
            if rnd.position_std > 0:
                s[:, 9:12] += rng.normal(0.0, rnd.position_std, size=(self.n_drones, 3))
            if rnd.velocity_std > 0:
                s[:, 0:3] = rng.normal(0.0, rnd.velocity_std, size=(self.n_drones, 3))
            if rnd.attitude_std_deg > 0:
                s[:, 6:9] = np.radians(rng.normal(0.0, rnd.attitude_std_deg, size=(self.n_drones, 3)))
            self.state[w] = s
            self._waves[w] = sc.deck.waves(rng)
            self.seeds[w] = seeds[j]
        self.step_count[idx] = 0
        self.status[idx] = FLYING
        self.failure[idx] = 0
        self.touchdown[idx] = np.nan
        self._ride[idx] = 0.0
        self.command[idx] = self.u_trim
        self.baseline_command[idx] = self.u_trim
        self.altitude_filter[idx] = fm.initial_altitude_reference
        if self.law == "paper":
            # bumpless start: the first command of eq. (13) is hover
            self.integrators[idx] = bumpless_integrators(self.gains, self.state[idx])
        else:
            self.integrators[idx] = 0.0
        self.reference[idx] = 0.0
        self._refresh_deck(idx)

    def world_indices(self, worlds: np.ndarray | None) -> np.ndarray:
        """Indices of ``worlds`` (indices or a boolean mask; ``None``: all), checked."""
        if worlds is None:
            return np.arange(self.n_worlds)
        sel = np.asarray(worlds)
        if sel.dtype == bool:
            if sel.shape != (self.n_worlds,):
                raise ValueError(f"worlds: expected a mask of shape ({self.n_worlds},), got {sel.shape}")
            return np.flatnonzero(sel)
        sel = sel.astype(np.int64).reshape(-1)
        if np.any((sel < 0) | (sel >= self.n_worlds)):
            raise ValueError(f"worlds: expected indices in [0, {self.n_worlds - 1}], got {sel.tolist()}")
        return sel

    def _refresh_deck(self, idx: np.ndarray) -> None:
        for w in idx:
            deck_kinematics_into(
                self.step_count[w] * self.dt, self._deck_p0[w], self._deck_vel, self._waves[w], self.deck[w]
            )

    # ------------------------------------------------------------------- step
    def step(
        self,
        residual: np.ndarray | None = None,
        setpoint: np.ndarray | None = None,
        *,
        direct: bool = False,
        active: np.ndarray | None = None,
    ) -> None:
        """Advance the active worlds by one control period.

        Args:
            residual: (n_worlds, n_drones, 4) input added to the LQR-I command (T in N,
                torques in N m); with ``direct`` it is the input itself. Default zero.
            setpoint: (n_worlds, n_drones, 4) offsets (dx, dy, dz in m, dpsi in rad) added to
                each drone's reference before the LQR-I. Default zero.
            direct: apply ``residual`` as the whole input, no LQR-I underneath.
            active: (n_worlds,) bool, worlds to advance; default all.
        """
        res = self._input("residual", residual)
        spt = self._input("setpoint", setpoint)
        act = self._all if active is None else np.ascontiguousarray(active, dtype=bool)
        self._step_kernel(
            self.state, self.integrators, self.altitude_filter, self.step_count, self.status, self.failure,
            self.touchdown, self._ride, self.command, self.baseline_command, self.reference, self.deck,
            res, spt, bool(direct), act,
            self._consts, self.dt, self.scenario.physics_substeps, LAWS.index(self.law),
            self.gains.kp, self.gains.ki, self.u_trim, self.u_min, self.u_max,
            self.parents, self.offsets, self.slots, self._fparams,
            self._deck_p0, self._deck_vel, self._waves, self._extent, self._cparams,
        )  # fmt: skip

    def _input(self, name: str, value: np.ndarray | None) -> np.ndarray:
        if value is None:
            return self._zeros
        arr = np.asarray(value, dtype=np.float64)
        if arr.shape != self._zeros.shape:
            raise ValueError(f"{name}: expected shape {self._zeros.shape}, got {arr.shape}")
        return np.ascontiguousarray(arr)

    def run(self, residual: np.ndarray | None = None, max_steps: int | None = None) -> None:
        """Step each world until it is done or truncated (at most ``max_steps`` steps in all)."""
        limit = self.scenario.max_steps if max_steps is None else max_steps
        for _ in range(limit):
            running = ~(self.done | self.truncated)
            if not running.any():
                break
            # a finished world stays as it ended, whatever batch it runs in
            self.step(residual, active=running)

    # ---------------------------------------------------------------- metrics
    def swarm_energies(self) -> tuple[np.ndarray, np.ndarray]:
        """Kinetic and potential energy summed over each world's swarm, (n_worlds,) each, J.

        KE = 1/2 m |v|^2 and PE = m g z (paper Fig. 6c); |v| is the same in body and inertial axes.
        """
        m, g = self.scenario.quad.mass, self.scenario.quad.gravity
        ke = 0.5 * m * np.sum(self.state[..., 0:3] ** 2, axis=(1, 2))
        pe = m * g * np.sum(self.state[..., 11], axis=1)
        return ke, pe

    def outcomes(self, world: int = 0) -> list[DroneOutcome]:
        """Per-drone outcome of one world, with the names used by ``metrics.json``."""
        out = []
        for i, name in enumerate(self.agents):
            td = self.touchdown[world, i]
            landed = bool(self.status[world, i] == LANDED)
            parent = int(self.parents[i])
            rec: list[float | None] = [float(x) for x in td] if landed else [None] * kernel.N_TD
            deck_xy = (float(td[kernel.TD_DECK_X]), float(td[kernel.TD_DECK_Y])) if landed else None
            out.append(
                DroneOutcome(
                    id=name,
                    role="leader" if parent < 0 else "follower",
                    parent=None if parent < 0 else self.agents[parent],
                    level=int(self.levels[i]),
                    landed=landed,
                    touchdown_time_s=rec[kernel.TD_TIME],
                    landing_error_m=rec[kernel.TD_ERROR],
                    normal_speed_mps=rec[kernel.TD_NORMAL],
                    tangential_speed_mps=rec[kernel.TD_TANGENTIAL],
                    impact_energy_j=rec[kernel.TD_ENERGY],
                    touchdown_deck_xy=deck_xy,
                    tilt_deg=rec[kernel.TD_TILT],
                    failure=self.failure_reason(world, i),
                )
            )
        return out

    def failure_reason(self, world: int, drone: int) -> str | None:
        """The named reason a drone failed, ``"timeout"`` if still flying at truncation, else None."""
        code = int(self.failure[world, drone])
        if code:
            return FAILURE_REASONS[code]
        if self.status[world, drone] == FLYING and self.truncated[world]:
            return "timeout"
        return None

"""Reproduce the paper's section 5 run: one world, recorded step by step, and its metrics.

:func:`run_reproduction` steps a one-world :class:`~swarm_env.swarm.simulator.SwarmSimulator`
until every drone has landed or failed (or the scenario's ``max_steps``) and records, per
control step, what the paper's Fig. 6 and 7 plot. :func:`metrics_dict` turns the run into
the content of ``metrics.json``; :func:`format_table` and :func:`format_summary` print it.

Trajectory errors (Fig. 7) are taken against each drone's landing slot placed on the
moving deck: ``e = s(t) - p(t)``, where ``p`` is the drone's inertial position and ``s`` the
world position of its slot (deck coordinates ``slots[i]``) at time ``t``, so

* ``ex``, ``ey``: slot x, y minus drone x, y;
* ``ez``: the deck surface height at the slot minus the drone's z (positive while the drone
  is below the slot's height, as happens when the deck heaves up under it).

After touchdown a drone rides the deck, so its errors stay at its landing offset.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from baselines.text import fmt as _num
from swarm_env.physics.deck import N_POSE, deck_points
from swarm_env.swarm.outcomes import DroneOutcome, Status
from swarm_env.swarm.scenario import ScenarioConfig, make_scenario
from swarm_env.swarm.seeding import validate_seed
from swarm_env.swarm.simulator import SwarmSimulator

LANDED, FAILED = Status.LANDED, Status.FAILED

__all__ = [
    "DRONE_FIELDS",
    "SWARM_FIELDS",
    "Reproduction",
    "format_summary",
    "format_table",
    "metrics_dict",
    "paper_name",
    "run_reproduction",
]

#: Per-drone keys of ``metrics.json``, in order (the fields of ``DroneOutcome``).
DRONE_FIELDS = tuple(f.name for f in fields(DroneOutcome))
#: Swarm-level keys of ``metrics.json``, in order.
SWARM_FIELDS = (
    "landed", "max_landing_error_m", "mean_impact_energy_j", "mean_landing_error_m", "max_normal_speed_mps", "x_gaps_m",
)  # fmt: skip


def paper_name(drone_id: str | None) -> str | None:
    """The paper's name of a drone: ``drone_0`` -> ``"L"``, ``drone_i`` -> ``"fi"``; ``None`` stays ``None``.

    Raises:
        ValueError: for an id not of the form ``drone_<index>``.
    """
    if drone_id is None:
        return None
    prefix, _, index = drone_id.partition("_")
    if prefix != "drone" or not index.isdigit():
        raise ValueError(f"drone id: expected 'drone_<index>', got {drone_id!r}")
    return "L" if int(index) == 0 else f"f{int(index)}"


@dataclass(frozen=True)
class Reproduction:
    """One recorded landing run; T rows (the initial state, then one per control step), N drones.

    Attributes:
        scenario: the scenario run.
        law: the LQR-I law, ``"paper"`` or ``"tracking"``.
        seed: the episode's seed.
        agents: drone ids (N,), ``drone_0`` the leader.
        parents: (N,) parent index of each drone, -1 for the leader.
        time: (T,) time, s.
        positions: (T, N, 3) inertial drone positions x, y, z, m.
        status: (T, N) drone status (0 flying, 1 landed, 2 failed).
        deck: (T, 14) deck pose, ordered as ``DECK_POSE_NAMES``.
        slot_positions: (T, N, 3) world position of each drone's landing slot on the deck, m.
        kinetic_energy: (T,) swarm kinetic energy sum(1/2 m |v|^2), J.
        potential_energy: (T,) swarm potential energy sum(m g z), J.
        outcomes: each drone's outcome at the end of the run.
        truncated: whether the run stopped at ``max_steps`` with drones still flying.
    """

    scenario: ScenarioConfig
    law: str
    seed: int
    agents: tuple[str, ...]
    parents: np.ndarray
    time: np.ndarray
    positions: np.ndarray
    status: np.ndarray
    deck: np.ndarray
    slot_positions: np.ndarray
    kinetic_energy: np.ndarray
    potential_energy: np.ndarray
    outcomes: tuple[DroneOutcome, ...]
    truncated: bool

    def __post_init__(self) -> None:
        t, n = self.time.shape[0], len(self.agents)
        expected = {
            "parents": (n,),
            "time": (t,),
            "positions": (t, n, 3),
            "status": (t, n),
            "deck": (t, N_POSE),
            "slot_positions": (t, n, 3),
            "kinetic_energy": (t,),
            "potential_energy": (t,),
        }
        for name, shape in expected.items():
            actual = np.shape(getattr(self, name))
            if actual != shape:
                raise ValueError(f"{name}: expected shape {shape}, got {actual}")
        if len(self.outcomes) != n:
            raise ValueError(f"outcomes: expected {n} (one per drone), got {len(self.outcomes)}")

    @property
    def names(self) -> tuple[str, ...]:
        """The paper's drone names, ``("L", "f1", ..., "f9")``."""
        return tuple(str(paper_name(a)) for a in self.agents)

    @property
    def control_period_s(self) -> float:
        """The control period, s."""
        return float(self.scenario.control_period)

    @property
    def duration_s(self) -> float:
        """Simulated time at the end of the run, s."""
        return float(self.time[-1])

    @property
    def errors(self) -> np.ndarray:
        """(T, N, 3) trajectory errors ex, ey, ez = slot position minus drone position, m (see the module doc)."""
        return self.slot_positions - self.positions

    def first_row(self, status: int) -> np.ndarray:
        """(N,) the first row at which each drone has ``status`` (1 landed, 2 failed), -1 if never."""
        hit = self.status == status
        return np.where(hit.any(axis=0), hit.argmax(axis=0), -1)

    def positions_at(self, rows: np.ndarray) -> np.ndarray:
        """(N, 3) each drone's position at its own row ``rows[i]``, NaN where ``rows[i] < 0``, m."""
        out = self.positions[np.maximum(rows, 0), np.arange(len(self.agents))]
        return np.where((rows >= 0)[:, None], out, np.nan)

    @property
    def touchdown_positions(self) -> np.ndarray:
        """(N, 3) world position of each drone at touchdown, NaN for a drone that never landed, m."""
        return self.positions_at(self.first_row(LANDED))

    @property
    def failure_positions(self) -> np.ndarray:
        """(N, 3) world position of each drone where it failed, NaN for a drone that did not fail, m."""
        return self.positions_at(self.first_row(FAILED))


def run_reproduction(
    scenario: str | ScenarioConfig = "paper", law: str = "paper", seed: int = 0, *, progress: bool = False
) -> Reproduction:
    """Run one world until every drone is done (or ``max_steps``) and record it.

    Args:
        scenario: a preset name (see ``scenario_names()``) or a :class:`ScenarioConfig`.
        law: LQR-I law, one of ``LAWS`` (``"paper"``, ``"tracking"``).
        seed: the episode's seed, an integer >= 0.
        progress: show a progress bar (on stderr).

    Returns:
        The recorded run.

    Raises:
        ConfigError: for an unknown scenario or law.
        TypeError, ValueError: for a seed that is not an integer in [0, 2**63 - 1].
    """
    seed = validate_seed(seed)
    config = make_scenario(scenario)
    sim = SwarmSimulator(config, 1, law=law, seed=int(seed))
    n, max_steps = sim.n_drones, config.max_steps
    rows = max_steps + 1
    time = np.zeros(rows)
    positions = np.zeros((rows, n, 3))
    status = np.zeros((rows, n), dtype=np.int8)
    deck = np.zeros((rows, N_POSE))
    ke = np.zeros(rows)
    pe = np.zeros(rows)

    def record(row: int) -> None:
        time[row] = sim.time[0]
        positions[row] = sim.state[0, :, 9:12]
        status[row] = sim.status[0]
        deck[row] = sim.deck[0]
        k, p = sim.swarm_energies()
        ke[row], pe[row] = k[0], p[0]

    record(0)
    row = 0
    with tqdm(total=max_steps, desc=f"{config.name}/{law}", unit="step", disable=not progress, leave=False) as bar:
        while row < max_steps and not sim.done[0]:
            sim.step()
            row += 1
            record(row)
            bar.update()
    rows = row + 1
    # copies, so an early end does not keep the max_steps-long buffers alive
    arrays: dict[str, np.ndarray] = {
        "time": time[:rows].copy(),
        "positions": positions[:rows].copy(),
        "status": status[:rows].copy(),
        "deck": deck[:rows].copy(),
        "slot_positions": deck_points(deck[:rows, None, :], sim.slots[None, :, :]),
        "kinetic_energy": ke[:rows].copy(),
        "potential_energy": pe[:rows].copy(),
        "parents": config.formation.parent_array,
    }
    for arr in arrays.values():
        arr.setflags(write=False)
    return Reproduction(
        scenario=config,
        law=sim.law,
        seed=int(seed),
        agents=tuple(sim.agents),
        outcomes=tuple(sim.outcomes(0)),
        truncated=bool(sim.truncated[0] and not sim.done[0]),
        **arrays,
    )


def _drone_record(outcome: DroneOutcome) -> dict[str, Any]:
    xy = outcome.touchdown_deck_xy
    record = {name: getattr(outcome, name) for name in DRONE_FIELDS}
    record["touchdown_deck_xy"] = None if xy is None else [float(xy[0]), float(xy[1])]
    return record


def _max(values: list[float]) -> float | None:
    return float(max(values)) if values else None


def _mean(values: list[float]) -> float | None:
    return float(np.mean(values)) if values else None


def metrics_dict(rep: Reproduction) -> dict[str, Any]:
    """The content of ``metrics.json`` for a run.

    Swarm values are over the drones that landed (``None`` when none did). ``x_gaps_m`` are
    the deck-x distances between neighbouring touchdown points, the touchdowns sorted by
    deck x (west to east); the paper reports 7 m gaps.

    Args:
        rep: the recorded run.

    Returns:
        ``{"scenario", "law", "seed", "control_period_s", "duration_s", "drones": [...],
        "swarm": {...}}`` with the drone keys of :data:`DRONE_FIELDS` and the swarm keys of
        :data:`SWARM_FIELDS`.
    """
    landed = [o for o in rep.outcomes if o.landed]
    errors = [float(o.landing_error_m) for o in landed if o.landing_error_m is not None]
    energies = [float(o.impact_energy_j) for o in landed if o.impact_energy_j is not None]
    normal = [float(o.normal_speed_mps) for o in landed if o.normal_speed_mps is not None]
    deck_x = np.sort([o.touchdown_deck_xy[0] for o in landed if o.touchdown_deck_xy is not None])
    return {
        "scenario": rep.scenario.name,
        "law": rep.law,
        "seed": rep.seed,
        "control_period_s": rep.control_period_s,
        "duration_s": rep.duration_s,
        "drones": [_drone_record(o) for o in rep.outcomes],
        "swarm": {
            "landed": len(landed),
            "max_landing_error_m": _max(errors),
            "mean_impact_energy_j": _mean(energies),
            "mean_landing_error_m": _mean(errors),
            "max_normal_speed_mps": _max(normal),
            "x_gaps_m": np.diff(deck_x).tolist(),
        },
    }


_COLUMNS = (
    # header, width, formatter of a drone record
    ("id", 8, lambda d: d["id"]),
    ("name", 4, lambda d: paper_name(d["id"])),
    ("parent", 6, lambda d: paper_name(d["parent"]) or "-"),
    ("landed", 6, lambda d: "yes" if d["landed"] else "no"),
    ("t_td[s]", 7, lambda d: _num(d["touchdown_time_s"], ".2f")),
    ("err[m]", 7, lambda d: _num(d["landing_error_m"], ".3f")),
    ("v_n[m/s]", 8, lambda d: _num(d["normal_speed_mps"], ".3f")),
    ("v_t[m/s]", 8, lambda d: _num(d["tangential_speed_mps"], ".3f")),
    ("E[J]", 7, lambda d: _num(d["impact_energy_j"], ".4f")),
    ("deck_x[m]", 9, lambda d: _num(None if d["touchdown_deck_xy"] is None else d["touchdown_deck_xy"][0], ".2f")),
    ("deck_y[m]", 9, lambda d: _num(None if d["touchdown_deck_xy"] is None else d["touchdown_deck_xy"][1], ".2f")),
    ("tilt[deg]", 9, lambda d: _num(d["tilt_deg"], ".3f")),
    ("failure", 7, lambda d: d["failure"] or "-"),
)


def format_table(metrics: dict[str, Any]) -> str:
    """A fixed-width per-drone table of a ``metrics.json`` dict, one row per drone.

    Columns: id, paper name (L, f1..f9), parent's paper name, landed, touchdown time,
    landing error, normal and tangential touchdown speed, impact energy, touchdown deck x
    and y, tilt, failure; ``-`` where a value does not apply; with the physical touchdown model, each
    drone's outcome (``safe``, ``hard``, ``tipped``...) last.

    Raises:
        KeyError: if ``metrics`` lacks ``"drones"`` or a drone lacks a key of :data:`DRONE_FIELDS`.
    """
    columns: tuple[tuple[str, int, Any], ...] = _COLUMNS
    physical = ("hard", "unsettled", "tipped", "slid_off", "gear_fail")
    if any(d.get("peak_accel_g") is not None or d.get("outcome") in physical for d in metrics["drones"]):
        # the physical touchdown model decided the outcomes: show each drone's (the instant model's table is v0.1's)
        columns = (*_COLUMNS, ("outcome", 9, lambda d: d.get("outcome") or "-"))
    header = "  ".join(f"{h:>{w}}" if i > 3 else f"{h:<{w}}" for i, (h, w, _) in enumerate(columns))
    lines = [header, "-" * len(header)]
    for drone in metrics["drones"]:
        cells = (f"{fmt(drone)!s:>{w}}" if i > 3 else f"{fmt(drone)!s:<{w}}" for i, (_, w, fmt) in enumerate(columns))
        lines.append("  ".join(cells).rstrip())
    return "\n".join(lines)


def format_summary(metrics: dict[str, Any]) -> str:
    """One line summarising the swarm: landed count, landing errors, speeds, energy and x gaps."""
    s = metrics["swarm"]
    n = len(metrics["drones"])
    gaps = s["x_gaps_m"]
    gap_text = f"{min(gaps):.2f}-{max(gaps):.2f} m" if gaps else "-"
    return (
        f"{metrics['scenario']}/{metrics['law']} seed {metrics['seed']}: {s['landed']}/{n} landed "
        f"in {metrics['duration_s']:.2f} s; landing error mean {_num(s['mean_landing_error_m'], '.3f')} m, "
        f"max {_num(s['max_landing_error_m'], '.3f')} m; "
        f"max normal speed {_num(s['max_normal_speed_mps'], '.3f')} m/s; "
        f"mean impact energy {_num(s['mean_impact_energy_j'], '.4f')} J; deck-x gaps {gap_text}"
    )

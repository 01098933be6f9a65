"""The leader-follower formation of paper section 3 and Table II.

Table II's offsets are consistent with exactly one tree (each offset = the initial spacing to
the parent + 2 m): L -> f1, f2; f1 -> f3, f4, f5; f2 -> f6, f7; f4 -> f8; f6 -> f9. Each
follower's position reference is its parent's measured position plus its offset; the leader's
is its landing slot on the deck, with the altitude passed through the appendix filter Gzr.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swarm_env import validation as v
from swarm_env.errors import ConfigError

__all__ = [
    "PAPER_INITIAL_POSITIONS",
    "PAPER_OFFSETS",
    "PAPER_PARENTS",
    "FormationConfig",
    "agent_ids",
]

#: Parent of each drone (index 0 is the leader L, index i the follower f_i); -1 for the leader.
PAPER_PARENTS = (-1, 0, 0, 1, 1, 1, 2, 2, 4, 6)

#: Table II initial positions (m).
PAPER_INITIAL_POSITIONS = (
    (0.0, 0.0, 10.0),
    (7.0, 0.0, 10.0),
    (-7.0, 0.0, 10.0),
    (14.0, 0.0, 10.0),
    (21.0, 0.0, 10.0),
    (28.0, 0.0, 10.0),
    (-14.0, 0.0, 10.0),
    (-21.0, 0.0, 10.0),
    (35.0, 0.0, 10.0),
    (-28.0, 0.0, 10.0),
)

#: Table II offsets to the parent (m); the leader has none.
PAPER_OFFSETS = (
    (0.0, 0.0, 0.0),
    (9.0, 0.0, 0.0),
    (-5.0, 0.0, 0.0),
    (9.0, 0.0, 0.0),
    (16.0, 0.0, 0.0),
    (23.0, 0.0, 0.0),
    (-5.0, 0.0, 0.0),
    (-12.0, 0.0, 0.0),
    (16.0, 0.0, 0.0),
    (-12.0, 0.0, 0.0),
)


def agent_ids(n_drones: int) -> tuple[str, ...]:
    """PettingZoo-style ids: ``drone_0`` is the leader L, ``drone_i`` the follower f_i."""
    return tuple(f"drone_{i}" for i in range(n_drones))


@dataclass(frozen=True)
class FormationConfig:
    """The formation tree, its offsets, the landing slots and the leader's reference.

    Attributes:
        parents: parent index of each drone, -1 for the single leader at index 0.
        initial_positions: (n_drones, 3) initial positions, m.
        offsets: (n_drones, 3) offsets to the parent's measured position, m.
        leader_slot: the leader's landing slot in deck coordinates, m (paper: (2, 2)).
        landing_command_time: time of the altitude step from its initial value to the deck, s.
        altitude_filter_time_constant: time constant of the leader's altitude filter Gzr, s.
        initial_altitude_reference: the altitude reference before the step and the filter's
            initial state, m.
        tracking_offsets: offsets the tracking law's followers keep to their parent:
            ``"spacing"`` (default), the initial spacing, or ``"table"``, the offsets above.
            Table II's offsets are the spacing plus the 2 m by which the paper's law
            (eq. 13) lags a reference moving at 0.5 m/s (lag = v Kp_x / Ki_x); the tracking
            law feeds the reference velocity forward and has no such lag.
        start_with_deck: the swarm starts in formation flight at the deck's velocity (an approach
            that has matched the ship's speed, as aircraft recover to a moving ship), trimmed in
            the air relative to it; otherwise at rest, as in the paper (which the deck then
            leaves at its velocity).
        on_parent_failure: what a follower tracks once its parent has failed (crashed, collided,
            left the arena). ``"hold"`` (default; the paper, which has no failures, and v0.1):
            the parent's last known position plus the offset, a point fixed in the world that
            the ship sails away from, so the follower hovers there until the episode ends.
            ``"rejoin"``: the point the parent was tracking, so the follower takes the failed
            parent's place in the tree and keeps its own slot (a failed leader's children track
            the leader's slot reference). The failure is known at once (the parent's heartbeat
            stops); the tree must list every parent before its children.
        touchdown_sink_m: how far below the deck the final descent aims, m (default 0, the
            paper: the deck height itself). The leader's altitude step aims that far below the
            deck under its slot, so its filtered reference crosses the deck instead of creeping
            up to it; a follower within ``kernel.FINAL_DESCENT_HEIGHT_M`` (0.5 m) of the deck
            whose parent has landed aims that far below itself, instead of at its parent's deck
            height, which a pitched or rolled deck may hold above its own. A drone held off a
            calm deck by ground effect then still comes down, rather than hovering centimetres
            above it until the time limit (0.1 m is enough, docs/models.md).
    """

    parents: tuple[int, ...] = PAPER_PARENTS
    initial_positions: tuple[tuple[float, float, float], ...] = PAPER_INITIAL_POSITIONS
    offsets: tuple[tuple[float, float, float], ...] = PAPER_OFFSETS
    leader_slot: tuple[float, float] = (2.0, 2.0)
    landing_command_time: float = 15.0
    altitude_filter_time_constant: float = 12.0
    initial_altitude_reference: float = 10.0
    tracking_offsets: str = "spacing"
    start_with_deck: bool = False
    on_parent_failure: str = "hold"
    touchdown_sink_m: float = 0.0
    n_drones: int = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "parents", tuple(int(p) if isinstance(p, np.integer) else p for p in self.parents))
        n = len(self.parents)
        if n < 1:
            raise ConfigError("parents: expected at least one drone, got none")
        if self.parents[0] != -1 or any(p == -1 for p in self.parents[1:]):
            raise ConfigError(f"parents: expected -1 for drone 0 only (the leader), got {self.parents}")
        for i, p in enumerate(self.parents[1:], start=1):
            if not isinstance(p, int) or not 0 <= p < n or p == i:
                raise ConfigError(f"parents[{i}]: expected another drone's index in [0, {n - 1}], got {p!r}")
        object.__setattr__(self, "n_drones", n)
        _ = self.levels  # raises on cycles
        v.float_array("initial_positions", self.initial_positions, (n, 3))
        v.float_array("offsets", self.offsets, (n, 3))
        v.float_array("leader_slot", self.leader_slot, (2,))
        v.non_negative("landing_command_time", self.landing_command_time)
        v.positive("altitude_filter_time_constant", self.altitude_filter_time_constant)
        v.finite("initial_altitude_reference", self.initial_altitude_reference)
        v.one_of("tracking_offsets", self.tracking_offsets, ("spacing", "table"))
        if not isinstance(self.start_with_deck, bool):
            raise ConfigError(f"start_with_deck: expected true or false, got {self.start_with_deck!r}")
        v.one_of("on_parent_failure", self.on_parent_failure, ("hold", "rejoin"))
        v.non_negative("touchdown_sink_m", self.touchdown_sink_m)
        if self.on_parent_failure == "rejoin":
            late = [i for i, p in enumerate(self.parents) if p > i]
            if late:
                raise ConfigError(
                    f"parents: on_parent_failure = 'rejoin' expects each parent's index below its children's, "
                    f"got drone {late[0]} with parent {self.parents[late[0]]}"
                )

    @property
    def parent_array(self) -> np.ndarray:
        """Parents as an int64 array (n_drones,)."""
        return np.asarray(self.parents, dtype=np.int64)

    @property
    def levels(self) -> np.ndarray:
        """Depth of each drone in the tree, the leader at level 0, shape (n_drones,)."""
        n = len(self.parents)
        levels = np.zeros(n, dtype=np.int64)
        for i in range(n):
            node, depth = i, 0
            while self.parents[node] != -1:
                node = self.parents[node]
                depth += 1
                if depth > n:
                    raise ConfigError(f"parents: expected a tree, got a cycle through drone {i}")
            levels[i] = depth
        return levels

    @property
    def children(self) -> tuple[tuple[int, ...], ...]:
        """The children of each drone."""
        return tuple(tuple(j for j, p in enumerate(self.parents) if p == i) for i in range(self.n_drones))

    @property
    def slots(self) -> np.ndarray:
        """Landing slots in deck coordinates (n_drones, 2): the initial shape placed at the leader's slot."""
        p = np.asarray(self.initial_positions, dtype=np.float64)
        return np.asarray(self.leader_slot, dtype=np.float64) + (p[:, :2] - p[0, :2])

    def offsets_for(self, law: str) -> np.ndarray:
        """The offsets (n_drones, 3) the followers of ``law`` keep to their parent, m."""
        if law == "tracking" and self.tracking_offsets == "spacing":
            return self.initial_spacing_to_parent
        return np.asarray(self.offsets, dtype=np.float64)

    @property
    def initial_spacing_to_parent(self) -> np.ndarray:
        """Initial position minus the parent's (n_drones, 3), zero for the leader."""
        p = np.asarray(self.initial_positions, dtype=np.float64)
        parent = np.where(self.parent_array < 0, np.arange(self.n_drones), self.parent_array)
        return p - p[parent]

"""The formation tree reproduces Table II; invalid trees are rejected."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from swarm_env.errors import ConfigError
from swarm_env.swarm.formation import FormationConfig, agent_ids

#: Table II, typed from the paper: symbol -> (initial position, offset).
TABLE_2 = {
    "L": ((0, 0, 10), None),
    "f1": ((7, 0, 10), (9, 0, 0)),
    "f2": ((-7, 0, 10), (-5, 0, 0)),
    "f3": ((14, 0, 10), (9, 0, 0)),
    "f4": ((21, 0, 10), (16, 0, 0)),
    "f5": ((28, 0, 10), (23, 0, 0)),
    "f6": ((-14, 0, 10), (-5, 0, 0)),
    "f7": ((-21, 0, 10), (-12, 0, 0)),
    "f8": ((35, 0, 10), (16, 0, 0)),
    "f9": ((-28, 0, 10), (-12, 0, 0)),
}
SYMBOLS = list(TABLE_2)
#: The only tree consistent with Table II (DESIGN.md): child -> parent.
TREE = {"f1": "L", "f2": "L", "f3": "f1", "f4": "f1", "f5": "f1", "f6": "f2", "f7": "f2", "f8": "f4", "f9": "f6"}

PAPER = FormationConfig()
#: The 2 m in x by which Table II's offsets exceed the initial spacing.
EXTRA = np.array([2.0, 0.0, 0.0])


def test_initial_positions_and_offsets_are_table_2() -> None:
    np.testing.assert_array_equal(PAPER.initial_positions, [TABLE_2[s][0] for s in SYMBOLS])
    np.testing.assert_array_equal(PAPER.offsets[1:], [TABLE_2[s][1] for s in SYMBOLS[1:]])
    np.testing.assert_array_equal(PAPER.offsets[0], (0, 0, 0))


def test_parents_are_the_table_2_tree() -> None:
    assert PAPER.n_drones == 10
    assert PAPER.parents[0] == -1
    assert {SYMBOLS[i]: SYMBOLS[p] for i, p in enumerate(PAPER.parents) if p >= 0} == TREE
    assert PAPER.children == ((1, 2), (3, 4, 5), (6, 7), (), (8,), (), (9,), (), (), ())


@pytest.mark.parametrize("follower", SYMBOLS[1:])
def test_offset_is_initial_spacing_to_parent_plus_two_metres_in_x(follower: str) -> None:
    position, offset = TABLE_2[follower]
    parent_position = TABLE_2[TREE[follower]][0]
    spacing = np.subtract(position, parent_position)
    np.testing.assert_array_equal(offset, spacing + EXTRA)


def test_no_other_parent_explains_the_offsets() -> None:
    # Each follower's offset - 2 m matches the spacing to exactly one other drone: its parent.
    positions = np.array([TABLE_2[s][0] for s in SYMBOLS], dtype=float)
    for i, follower in enumerate(SYMBOLS[1:], start=1):
        spacing = positions[i] - positions
        matches = np.flatnonzero(np.all(spacing + EXTRA == TABLE_2[follower][1], axis=1))
        assert [SYMBOLS[j] for j in matches] == [TREE[follower]]


def test_initial_spacing_to_parent_is_offset_minus_two_metres() -> None:
    expected = np.asarray(PAPER.offsets) - EXTRA
    expected[0] = 0.0
    np.testing.assert_array_equal(PAPER.initial_spacing_to_parent, expected)


def test_levels_are_the_four_tiers() -> None:
    np.testing.assert_array_equal(PAPER.levels, [0, 1, 1, 2, 2, 2, 2, 2, 3, 3])


def test_slots_are_the_initial_shape_at_the_leader_slot() -> None:
    expected = [(2 + x, 2 + y) for (x, y, _), _ in TABLE_2.values()]
    np.testing.assert_array_equal(PAPER.slots, expected)
    np.testing.assert_array_equal(np.diff(np.sort(PAPER.slots[:, 0])), np.full(9, 7.0))


def test_offsets_for_each_law() -> None:
    np.testing.assert_array_equal(PAPER.offsets_for("paper"), PAPER.offsets)
    np.testing.assert_array_equal(PAPER.offsets_for("tracking"), PAPER.initial_spacing_to_parent)
    table = FormationConfig(tracking_offsets="table")
    np.testing.assert_array_equal(table.offsets_for("tracking"), PAPER.offsets)


def test_agent_ids() -> None:
    assert agent_ids(10) == tuple(f"drone_{i}" for i in range(10))


def small_formation(parents: tuple[int, ...]) -> FormationConfig:
    n = len(parents)
    positions = tuple((7.0 * i, 0.0, 10.0) for i in range(n))
    return FormationConfig(parents=parents, initial_positions=positions, offsets=((0.0, 0.0, 0.0),) * n)


def test_a_valid_small_tree() -> None:
    formation = small_formation((-1, 0, 1, 1))
    np.testing.assert_array_equal(formation.levels, [0, 1, 2, 2])
    assert formation.n_drones == 4


@pytest.mark.parametrize(
    ("parents", "message"),
    [
        ((-1, 2, 1), r"parents: expected a tree, got a cycle"),
        ((-1, 2, 3, 1), r"parents: expected a tree, got a cycle"),
        ((-1, -1, 0), r"parents: expected -1 for drone 0 only"),
        ((0, -1, 0), r"parents: expected -1 for drone 0 only"),
        ((-1, 5, 0), r"parents\[1\]: expected another drone's index in \[0, 2\], got 5"),
        ((-1, 0, -3), r"parents\[2\]: expected another drone's index in \[0, 2\], got -3"),
        ((-1, 1, 0), r"parents\[1\]: expected another drone's index"),  # its own parent
        ((), r"parents: expected at least one drone"),
    ],
)
def test_invalid_trees_raise_config_error(parents: tuple[int, ...], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        small_formation(parents)


def test_positions_of_the_wrong_shape_raise_config_error() -> None:
    with pytest.raises(ConfigError, match=r"initial_positions: expected shape \(10, 3\), got \(9, 3\)"):
        FormationConfig(initial_positions=FormationConfig().initial_positions[:9])


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("altitude_filter_time_constant", 0.0, "altitude_filter_time_constant"),
        ("landing_command_time", -1.0, "landing_command_time"),
        ("tracking_offsets", "parent", r"tracking_offsets: expected one of \['spacing', 'table'\]"),
        ("leader_slot", (2.0, 2.0, 0.0), r"leader_slot: expected shape \(2,\)"),
        ("on_parent_failure", "land", r"on_parent_failure: expected one of \['hold', 'rejoin'\], got 'land'"),
    ],
)
def test_invalid_formation_fields_raise_config_error(field: str, value: object, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        FormationConfig(**{field: value})


def test_rejoining_needs_each_parent_listed_before_its_children() -> None:
    with pytest.raises(ConfigError, match=r"on_parent_failure = 'rejoin' expects .* got drone 1 with parent 2"):
        dataclasses.replace(small_formation((-1, 2, 0)), on_parent_failure="rejoin")
    assert dataclasses.replace(small_formation((-1, 0, 1)), on_parent_failure="rejoin").n_drones == 3

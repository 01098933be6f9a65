"""Rewards: each term's value on hand-built arrays, the safe-touchdown rule at its thresholds, weights, config."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from swarm_env.errors import ConfigError
from swarm_env.rl.rewards import REWARD_TERMS, RewardConfig, landing_rewards
from swarm_env.swarm.outcomes import N_TOUCHDOWN, SafetyThresholds, Status, Touchdown

APPROACH, ENERGY, ERROR, SUCCESS, FAILURE, EFFORT, TILT = range(7)
FLY, LAND, FAIL = int(Status.FLYING), int(Status.LANDED), int(Status.FAILED)


def test_term_order_is_the_documented_one() -> None:
    assert REWARD_TERMS == (
        "approach", "impact_energy", "landing_error", "success", "failure", "control_effort", "touchdown_tilt"
    )  # fmt: skip


def touchdown_record(
    *, energy: float = 0.05, error: float = 0.3, normal: float = 0.5, tilt: float = 5.0, time: float = 20.0
) -> np.ndarray:
    """A touchdown record (8,) with the given columns (the deck position and tangential speed arbitrary)."""
    td = np.full(N_TOUCHDOWN, np.nan)
    td[Touchdown.TIME] = time
    td[Touchdown.NORMAL_SPEED] = normal
    td[Touchdown.TANGENTIAL_SPEED] = 0.2
    td[Touchdown.IMPACT_ENERGY] = energy
    td[Touchdown.LANDING_ERROR] = error
    td[Touchdown.DECK_X] = 2.1
    td[Touchdown.DECK_Y] = 1.9
    td[Touchdown.TILT] = tilt
    return td


def one_drone(
    config: RewardConfig,
    *,
    status: int = FLY,
    td: np.ndarray | None = None,
    distance: float = 0.0,
    action: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
    flying_before: bool = True,
    truncating: bool | None = None,
) -> tuple[float, np.ndarray]:
    """The reward and terms (6,) of one world with one drone."""
    reward, terms = landing_rewards(
        config,
        flying_before=np.array([[flying_before]]),
        status=np.array([[status]], dtype=np.int8),
        touchdown=(np.full(N_TOUCHDOWN, np.nan) if td is None else td)[None, None, :],
        horizontal_slot_distance=np.array([[distance]]),
        action=np.array([[action]], dtype=np.float32),
        truncating=None if truncating is None else np.array([truncating]),
    )
    assert reward.shape == (1, 1) and reward.dtype == np.float32
    assert terms.shape == (1, 1, len(REWARD_TERMS)) and terms.dtype == np.float32
    return float(reward[0, 0]), terms[0, 0].astype(np.float64)


def f32(x: float) -> float:
    return float(np.float32(x))


# ------------------------------------------------------------------ each term by hand


@pytest.mark.parametrize(
    ("distance", "expected"),
    [(0.0, 0.0), (5.0, -0.002 * 5.0 / 20.0), (20.0, -0.002), (30.0, -0.002), (math.inf, -0.002)],
)
def test_approach_is_the_saturated_slot_distance(distance: float, expected: float) -> None:
    reward, terms = one_drone(RewardConfig(), distance=distance)
    assert terms[APPROACH] == f32(expected)
    assert np.all(terms[[ENERGY, ERROR, SUCCESS, FAILURE, EFFORT]] == 0.0)
    assert reward == f32(expected)


def test_approach_range_sets_where_the_penalty_saturates() -> None:
    _, terms = one_drone(RewardConfig(approach=0.01, approach_range=4.0), distance=3.0)
    assert terms[APPROACH] == f32(-0.01 * 3.0 / 4.0)
    _, terms = one_drone(RewardConfig(approach=0.01, approach_range=4.0), distance=6.0)
    assert terms[APPROACH] == f32(-0.01)


def test_a_safe_touchdown_gets_its_energy_error_and_success_terms() -> None:
    # E = 0.05 J over the 0.1 J scale; 0.3 m from the slot; 0.5 m/s and 5 deg are safe
    reward, terms = one_drone(RewardConfig(), status=LAND, td=touchdown_record(), distance=0.3)
    assert terms[APPROACH] == f32(-0.002 * 0.3 / 20.0)  # the landing step still has its approach term
    assert terms[ENERGY] == f32(-1.0 * 0.05 / 0.1)
    assert terms[ERROR] == f32(-0.3)
    assert terms[SUCCESS] == f32(5.0)
    assert terms[FAILURE] == 0.0
    assert terms[EFFORT] == 0.0
    assert reward == pytest.approx(-0.00003 - 0.5 - 0.3 + 5.0, rel=1e-6)
    assert reward == pytest.approx(terms.sum(), rel=1e-6)


def test_an_unsafe_touchdown_gets_no_success_but_no_failure_either() -> None:
    _, terms = one_drone(RewardConfig(), status=LAND, td=touchdown_record(normal=2.0, energy=1.6, error=4.0))
    assert terms[ENERGY] == f32(-16.0)
    assert terms[ERROR] == f32(-4.0)
    assert terms[SUCCESS] == 0.0
    assert terms[FAILURE] == 0.0


def test_a_failure_gets_the_failure_penalty_and_no_touchdown_terms() -> None:
    # a failed drone's touchdown record, if any, is not a landing
    reward, terms = one_drone(RewardConfig(), status=FAIL, td=touchdown_record(), distance=0.0)
    assert terms[FAILURE] == f32(-10.0)
    assert np.all(terms[[ENERGY, ERROR, SUCCESS]] == 0.0)
    assert reward == f32(-10.0)


@pytest.mark.parametrize(("tilt", "expected"), [(5.0, 0.0), (20.0, 0.0), (25.0, -8.0 * 5.0 / 20.0), (40.0, -8.0)])
def test_touchdown_tilt_is_the_tilt_beyond_the_safe_limit_over_the_limit(tilt: float, expected: float) -> None:
    config = RewardConfig(touchdown_tilt=8.0)
    _, terms = one_drone(config, status=LAND, td=touchdown_record(tilt=tilt))
    assert terms[TILT] == f32(expected)
    assert terms[SUCCESS] == (f32(5.0) if tilt <= 20.0 else 0.0)
    # off by default, and never for a drone that fails or still flies
    assert one_drone(RewardConfig(), status=LAND, td=touchdown_record(tilt=tilt))[1][TILT] == 0.0
    assert one_drone(config, status=FAIL, td=touchdown_record(tilt=tilt))[1][TILT] == 0.0
    assert one_drone(config, status=FLY, truncating=True)[1][TILT] == 0.0


def test_touchdown_tilt_follows_the_safety_thresholds_tilt() -> None:
    config = RewardConfig(touchdown_tilt=1.0, safety=SafetyThresholds(safe_tilt_deg=10.0))
    _, terms = one_drone(config, status=LAND, td=touchdown_record(tilt=15.0))
    assert terms[TILT] == f32(-0.5)


@pytest.mark.parametrize(
    ("action", "mean_square"),
    [
        ((0.0, 0.0, 0.0, 0.0), 0.0),
        ((1.0, 0.0, 0.0, 0.0), 0.25),
        ((1.0, 0.5, -0.5, 0.0), 1.5 / 4.0),
        ((-1.0, -1.0, 1.0, 1.0), 1.0),
    ],
)
def test_control_effort_is_the_mean_square_action(
    action: tuple[float, float, float, float], mean_square: float
) -> None:
    reward, terms = one_drone(RewardConfig(), action=action)
    assert terms[EFFORT] == f32(-0.001 * mean_square)
    assert reward == f32(-0.001 * mean_square)


# ------------------------------------------------------------------ the safe-touchdown rule


@pytest.mark.parametrize(
    ("normal", "tilt", "safe"),
    [
        (1.0, 20.0, True),  # exactly at both defaults
        (float(np.nextafter(1.0, 2.0)), 20.0, False),  # just beyond the speed limit
        (1.0, float(np.nextafter(20.0, 30.0)), False),  # just beyond the tilt limit
        (1.01, 5.0, False),
        (0.2, 20.01, False),
        (0.0, 0.0, True),
        (math.nan, 5.0, False),  # an unknown speed is not safe
        (0.5, math.nan, False),
    ],
)
def test_success_uses_the_default_safety_thresholds(normal: float, tilt: float, safe: bool) -> None:
    config = RewardConfig()
    assert config.safety == SafetyThresholds(safe_normal_speed_mps=1.0, safe_tilt_deg=20.0)
    _, terms = one_drone(config, status=LAND, td=touchdown_record(normal=normal, tilt=tilt))
    assert terms[SUCCESS] == (5.0 if safe else 0.0)
    # the same rule as evaluation's
    td = touchdown_record(normal=normal, tilt=tilt)
    assert bool(config.safety.safe(td, np.array(LAND, dtype=np.int8))) is safe


@pytest.mark.parametrize(
    ("normal", "tilt", "safe"),
    [
        (0.6, 12.0, True),
        (float(np.nextafter(0.6, 1.0)), 12.0, False),
        (0.6, float(np.nextafter(12.0, 13.0)), False),
        (0.9, 5.0, False),  # safe under the defaults, not under these
    ],
)
def test_success_follows_custom_safety_thresholds(normal: float, tilt: float, safe: bool) -> None:
    config = RewardConfig(success=2.5, safety=SafetyThresholds(safe_normal_speed_mps=0.6, safe_tilt_deg=12.0))
    _, terms = one_drone(config, status=LAND, td=touchdown_record(normal=normal, tilt=tilt))
    assert terms[SUCCESS] == (2.5 if safe else 0.0)


# ------------------------------------------------------------------ who gets what


def test_drones_not_flying_before_the_step_get_zero() -> None:
    # already landed or failed at the start of the step: nothing, whatever the arrays say
    for status in (FLY, LAND, FAIL):
        reward, terms = one_drone(
            RewardConfig(),
            status=status,
            td=touchdown_record(),
            distance=5.0,
            action=(1.0, 1.0, 1.0, 1.0),
            flying_before=False,
            truncating=True,
        )
        assert reward == 0.0
        assert np.all(terms == 0.0)


def test_a_timeout_gets_the_failure_penalty_and_only_in_truncating_worlds() -> None:
    config = RewardConfig()
    w, n = 2, 3
    status = np.array([[FLY, LAND, FAIL], [FLY, LAND, FAIL]], dtype=np.int8)
    td = np.full((w, n, N_TOUCHDOWN), np.nan)
    td[:, 1] = touchdown_record()
    kwargs = {
        "flying_before": np.ones((w, n), dtype=bool),
        "status": status,
        "touchdown": td,
        "horizontal_slot_distance": np.zeros((w, n)),
        "action": np.zeros((w, n, 4), dtype=np.float32),
    }
    _, terms = landing_rewards(config, truncating=np.array([True, False]), **kwargs)
    np.testing.assert_array_equal(
        terms[..., FAILURE], np.array([[-10.0, 0.0, -10.0], [0.0, 0.0, -10.0]], dtype=np.float32)
    )
    # the landed drone of the truncating world keeps its touchdown terms and has no penalty
    np.testing.assert_array_equal(terms[:, 1, SUCCESS], np.array([5.0, 5.0], dtype=np.float32))
    # default: no world is truncating
    _, terms = landing_rewards(config, **kwargs)
    np.testing.assert_array_equal(
        terms[..., FAILURE], np.array([[0.0, 0.0, -10.0], [0.0, 0.0, -10.0]], dtype=np.float32)
    )


def test_a_still_flying_drone_of_a_running_episode_gets_no_failure() -> None:
    _, terms = one_drone(RewardConfig(), status=FLY, truncating=False, distance=1.0)
    assert terms[FAILURE] == 0.0
    assert terms[APPROACH] == f32(-0.002 / 20.0)


def test_batched_rewards_equal_one_by_one() -> None:
    rng = np.random.default_rng(3)
    config = RewardConfig()
    w, n = 3, 4
    status = rng.integers(0, 3, size=(w, n)).astype(np.int8)
    td = np.stack(
        [
            [touchdown_record(energy=e, error=r, normal=s, tilt=t) for e, r, s, t in row]
            for row in rng.uniform(0.0, [0.3, 2.0, 1.5, 30.0], size=(w, n, 4))
        ]
    )
    flying = rng.random((w, n)) < 0.8
    dist = rng.uniform(0.0, 30.0, (w, n))
    act = rng.uniform(-1.0, 1.0, (w, n, 4)).astype(np.float32)
    trunc = np.array([True, False, True])
    reward, terms = landing_rewards(
        config, flying_before=flying, status=status, touchdown=td, horizontal_slot_distance=dist, action=act,
        truncating=trunc,
    )  # fmt: skip
    for k in range(w):
        for i in range(n):
            r1, t1 = one_drone(
                config, status=int(status[k, i]), td=td[k, i], distance=float(dist[k, i]),
                action=tuple(act[k, i].tolist()), flying_before=bool(flying[k, i]), truncating=bool(trunc[k]),
            )  # fmt: skip
            assert reward[k, i] == np.float32(r1)
            np.testing.assert_array_equal(terms[k, i], t1.astype(np.float32))


# ------------------------------------------------------------------ non-finite values


def test_non_finite_terms_count_zero() -> None:
    # an unknown impact energy and an infinite landing error are dropped, the rest kept
    td = touchdown_record(energy=math.nan, error=math.inf)
    reward, terms = one_drone(RewardConfig(), status=LAND, td=td, distance=2.0, action=(math.nan, 0.0, 0.0, 0.0))
    assert np.all(np.isfinite(terms))
    assert terms[ENERGY] == 0.0
    assert terms[ERROR] == 0.0
    assert terms[EFFORT] == 0.0  # a NaN action component
    assert terms[SUCCESS] == f32(5.0)
    assert terms[APPROACH] == f32(-0.002 * 2.0 / 20.0)
    assert reward == pytest.approx(5.0 - 0.0002, rel=1e-6)


def test_an_infinite_action_counts_zero_effort() -> None:
    _, terms = one_drone(RewardConfig(), action=(math.inf, 0.0, 0.0, 0.0))
    assert terms[EFFORT] == 0.0


def test_a_nan_slot_distance_gives_no_approach_term() -> None:
    reward, terms = one_drone(RewardConfig(), distance=math.nan)
    assert terms[APPROACH] == 0.0
    assert reward == 0.0


# ------------------------------------------------------------------ weights


def test_weights_scale_their_terms_linearly() -> None:
    td = touchdown_record()
    args: dict[str, Any] = {"status": LAND, "td": td, "distance": 5.0, "action": (0.5, 0.5, 0.5, 0.5)}
    _, base = one_drone(RewardConfig(), **args)
    _, fail_base = one_drone(RewardConfig(), status=FAIL)
    for k, name in enumerate(REWARD_TERMS):
        for factor in (0.0, 3.0):
            changed: dict[str, Any] = {name: getattr(RewardConfig(), name) * factor}
            config = RewardConfig(**changed)
            _, terms = one_drone(config, **args)
            _, fail = one_drone(config, status=FAIL)
            expected = base.copy()
            expected[k] *= factor
            np.testing.assert_allclose(terms, expected, rtol=1e-6)
            if name == "failure":
                assert fail[FAILURE] == pytest.approx(fail_base[FAILURE] * factor, rel=1e-6)


def test_all_zero_weights_give_zero_reward() -> None:
    zeros: dict[str, Any] = dict.fromkeys(REWARD_TERMS, 0.0)
    config = RewardConfig(**zeros)
    for status in (FLY, LAND, FAIL):
        reward, terms = one_drone(
            config, status=status, td=touchdown_record(), distance=9.0, action=(1.0, 1.0, 1.0, 1.0), truncating=True
        )
        assert reward == 0.0
        assert np.all(terms == 0.0)


def test_energy_scale_divides_the_impact_energy() -> None:
    _, terms = one_drone(RewardConfig(energy_scale=0.05), status=LAND, td=touchdown_record(energy=0.05))
    assert terms[ENERGY] == f32(-1.0)


@pytest.mark.parametrize("energy", [0.0, 0.005, 0.05, 2.0, 8.0])
def test_the_log_energy_shape_is_log1p_of_the_scaled_energy(energy: float) -> None:
    config = RewardConfig(impact_energy=1.5, energy_scale=0.01, energy_shape="log")
    _, terms = one_drone(config, status=LAND, td=touchdown_record(energy=energy))
    assert terms[ENERGY] == pytest.approx(-1.5 * math.log1p(energy / 0.01), rel=1e-6)
    linear = one_drone(
        RewardConfig(impact_energy=1.5, energy_scale=0.01), status=LAND, td=touchdown_record(energy=energy)
    )
    # the same slope at zero, then below the linear form: -1.5 * E / 0.01 at small E
    assert terms[ENERGY] >= linear[1][ENERGY]


def test_an_unknown_energy_shape_is_named() -> None:
    with pytest.raises(ConfigError, match=r"energy_shape: expected one of .*'log'.*got 'square'"):
        RewardConfig(energy_shape="square")


# ------------------------------------------------------------------ configuration


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("approach", -0.1),
        ("impact_energy", -1.0),
        ("landing_error", math.nan),
        ("success", -5.0),
        ("failure", math.inf),
        ("control_effort", -1e-3),
        ("touchdown_tilt", -2.0),
        ("approach_range", 0.0),
        ("approach_range", -1.0),
        ("energy_scale", 0.0),
        ("energy_scale", math.inf),
    ],
)
def test_invalid_weights_raise_naming_the_field(field: str, value: float) -> None:
    with pytest.raises(ConfigError, match=rf"^{field}: expected .*got {value!r}"):
        RewardConfig(**{field: value})  # type: ignore[arg-type]


def test_safety_must_be_safety_thresholds() -> None:
    with pytest.raises(ConfigError, match=r"^safety: expected a SafetyThresholds"):
        RewardConfig(safety={"safe_normal_speed_mps": 1.0})  # type: ignore[arg-type]


@pytest.mark.parametrize("field", ["safe_normal_speed_mps", "safe_tilt_deg", "on_slot_error_m"])
def test_invalid_safety_thresholds_raise_naming_the_field(field: str) -> None:
    with pytest.raises(ConfigError, match=f"^{field}: "):
        SafetyThresholds(**{field: 0.0})


def test_to_dict_and_from_dict_round_trip() -> None:
    config = RewardConfig(
        approach=0.01, approach_range=15.0, impact_energy=2.0, energy_scale=0.2, landing_error=0.5, success=3.0,
        failure=7.0, control_effort=0.0, touchdown_tilt=4.0,
        safety=SafetyThresholds(safe_normal_speed_mps=0.8, safe_tilt_deg=15.0, on_slot_error_m=0.5),
    )  # fmt: skip
    data = config.to_dict()
    assert data == {
        "approach": 0.01,
        "approach_range": 15.0,
        "impact_energy": 2.0,
        "energy_scale": 0.2,
        "energy_shape": "linear",
        "landing_error": 0.5,
        "success": 3.0,
        "failure": 7.0,
        "control_effort": 0.0,
        "touchdown_tilt": 4.0,
        "safety": {"safe_normal_speed_mps": 0.8, "safe_tilt_deg": 15.0, "on_slot_error_m": 0.5},
    }
    back = RewardConfig.from_dict(data)
    assert back == config
    np.testing.assert_array_equal(back.weights, config.weights)
    assert RewardConfig.from_dict(RewardConfig().to_dict()) == RewardConfig()
    assert RewardConfig.from_dict({}) == RewardConfig()


def test_from_dict_reads_the_v0_1_flat_safety_keys() -> None:
    config = RewardConfig.from_dict({"success": 4.0, "safe_normal_speed": 0.7, "safe_tilt_deg": 12.0})
    assert config.success == 4.0
    assert config.safety == SafetyThresholds(safe_normal_speed_mps=0.7, safe_tilt_deg=12.0)
    # and the success term follows them
    _, terms = one_drone(config, status=LAND, td=touchdown_record(normal=0.75, tilt=5.0))
    assert terms[SUCCESS] == 0.0
    _, terms = one_drone(config, status=LAND, td=touchdown_record(normal=0.7, tilt=12.0))
    assert terms[SUCCESS] == f32(4.0)


def test_from_dict_prefers_the_safety_table_to_the_flat_keys() -> None:
    config = RewardConfig.from_dict({"safe_normal_speed": 0.7, "safety": {"safe_normal_speed_mps": 0.9}})
    assert config.safety.safe_normal_speed_mps == 0.9


def test_from_dict_takes_a_safety_thresholds_object() -> None:
    safety = SafetyThresholds(safe_tilt_deg=10.0)
    assert RewardConfig.from_dict({"safety": safety}).safety == safety


@pytest.mark.parametrize(
    ("data", "error", "match"),
    [
        ({"sucess": 5.0}, TypeError, "sucess"),
        ({"safety": {"safe_tilt": 5.0}}, TypeError, "safe_tilt"),
        ({"safety": 3.0}, ConfigError, r"^rewards\.safety: expected a table"),
        ({"failure": -1.0}, ConfigError, "^failure: "),
        ({"safe_normal_speed": 0.0}, ConfigError, "^safe_normal_speed_mps: "),
    ],
)
def test_from_dict_rejects_bad_tables(data: dict, error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        RewardConfig.from_dict(data)


def test_from_dict_rejects_a_non_table() -> None:
    with pytest.raises(ConfigError, match=r"^rewards: expected a table"):
        RewardConfig.from_dict([("success", 1.0)])  # type: ignore[arg-type]

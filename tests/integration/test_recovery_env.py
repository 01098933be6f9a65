"""The recovery procedure as the envs expose it: the phase in ``infos`` and the observations, the deck
forecast and quiescence index, the envelope verdict, and the wave-off request in the action — only
with the scenario's recovery on (``paper`` / ``rough_sea`` spaces unchanged)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test

import swarm_env
from swarm_env.rl.observations import (
    OBS_DIM,
    PHASE_LABELS,
    RECOVERY_FEATURES,
    RECOVERY_HORIZONS_S,
    RECOVERY_OBS_DIM,
    recovery_enabled,
)
from swarm_env.rl.vec_env import SwarmVecEnv
from swarm_env.swarm.scenario import make_scenario

SCENARIO = "sea_state_4"  # a real-sea preset: recovery on
N_PHASES = len(PHASE_LABELS)


@pytest.fixture(scope="module")
def scenario():
    config = make_scenario(SCENARIO)
    assert recovery_enabled(config), "the real-sea presets fly the recovery procedure"
    return config


def _zeros(env, n):
    return {a: np.zeros(n, dtype=np.float32) for a in env.agents}


def test_paper_and_rough_sea_keep_their_spaces_and_infos():
    for name in ("paper", "rough_sea"):
        env = swarm_env.parallel_env(scenario=name, max_cycles=5)
        assert not recovery_enabled(env.scenario)
        assert env.observation_space("drone_0").shape == (OBS_DIM,) == (37,)
        assert env.action_space("drone_0").shape == (4,)
        _, infos = env.reset(seed=1)
        obs, _, _, _, infos = env.step(_zeros(env, 4))
        assert all("phase" not in info for info in infos.values())
        assert all(o.shape == (37,) for o in obs.values())


def test_recovery_observations_hold_the_phase_forecast_and_envelope(scenario):
    env = swarm_env.parallel_env(scenario=scenario, max_cycles=400)
    assert env.observation_space("drone_0").shape == (OBS_DIM + RECOVERY_OBS_DIM,) == (58,)
    assert env.action_space("drone_0").shape == (5,)
    assert len(RECOVERY_FEATURES) == N_PHASES + 4 * len(RECOVERY_HORIZONS_S) + 2
    obs, infos = env.reset(seed=3)
    sim = env._task.sim
    observer = env._observer
    seen = set()
    for step in range(300):
        for i, agent in enumerate(env.possible_agents):
            if agent not in obs:
                continue
            one_hot = obs[agent][OBS_DIM : OBS_DIM + N_PHASES]
            # the one-hot phase is the infos' label, and the simulator's phase
            assert one_hot.sum() == 1.0 and PHASE_LABELS[int(np.argmax(one_hot))] == infos[agent]["phase"]
            assert infos[agent]["phase"] == PHASE_LABELS[int(sim.phase[0, i])]
            assert obs[agent][-1] == float(sim.envelope[0] == 0)
            assert np.all(np.isfinite(obs[agent])) and np.all(np.abs(obs[agent]) <= 10.0)
            seen.add(infos[agent]["phase"])
        if step % 50 == 0:
            # the forecast part is the predictor's forecast at the slots, divided by its scales
            fc = observer.predictor.forecast(sim.slots[:, :2], np.array(RECOVERY_HORIZONS_S))[0]  # (N, H, 4)
            scales = np.array([f[1] for f in RECOVERY_FEATURES[N_PHASES:-2]])
            expected = np.clip(fc.reshape(fc.shape[0], -1) / scales, -10, 10)
            got = np.stack([obs[a][OBS_DIM + N_PHASES : -2] for a in env.possible_agents])
            np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-5)
        obs, _, _, _, infos = env.step(_zeros(env, 5))
    assert "approach" in seen or "holding" in seen


def test_a_positive_fifth_component_requests_a_waveoff(scenario, monkeypatch):
    env = swarm_env.parallel_env(scenario=scenario, max_cycles=50)
    env.reset(seed=0)
    asked = []
    monkeypatch.setattr(env._task.sim, "request_waveoff", lambda mask: asked.append(np.array(mask)))
    actions = _zeros(env, 5)
    env.step(actions)
    assert asked == []  # <= 0 asks nothing
    actions["drone_3"][4] = 0.7
    actions["drone_5"][4] = -0.7
    env.step(actions)
    assert len(asked) == 1 and asked[0].shape == (1, 10)
    assert np.flatnonzero(asked[0][0]).tolist() == [3]
    # four components (code written before the recovery) request nothing; other shapes are named
    env.step({**actions, "drone_3": np.zeros(4, dtype=np.float32), "drone_0": [0.0, 0.0, 0.0, 0.0]})
    assert len(asked) == 1
    with pytest.raises(ValueError, match=r"action for drone_0: expected shape \(5,\), got \(3,\)"):
        env.step({**actions, "drone_0": np.zeros(3, dtype=np.float32)})
    aec = swarm_env.env(scenario=scenario, max_cycles=5)
    aec.reset(seed=0)
    aec.step(np.zeros(4, dtype=np.float32))  # accepted, as in the parallel env


def test_recovery_features_can_be_left_out(scenario):
    env = swarm_env.parallel_env(scenario=scenario, max_cycles=20, recovery_features=False)
    assert env.observation_space("drone_0").shape == (37,) and env.action_space("drone_0").shape == (4,)
    obs, infos = env.reset(seed=2)
    assert obs["drone_0"].shape == (37,) and infos["drone_0"]["phase"] == "approach"
    with pytest.raises(ValueError, match="recovery_features: expected a scenario with recovery enabled"):
        swarm_env.parallel_env(scenario="paper", recovery_features=True)
    # the vector env's default: the 37 features (evaluation feeds policies those), the phase in infos
    venv = SwarmVecEnv(scenario, 1, seed=2)
    assert venv.observation_space.shape == (37,) and venv.action_space.shape == (4,)
    first = venv.reset()
    np.testing.assert_array_equal(first, np.stack([obs[a] for a in env.possible_agents]))
    _, _, _, infos_v = venv.step(np.zeros((10, 4), dtype=np.float32))
    assert all(info["phase"] in PHASE_LABELS for info in infos_v)


def test_parallel_api_with_recovery_on(scenario):
    parallel_api_test(swarm_env.parallel_env(scenario=scenario, max_cycles=150), num_cycles=150)


def test_aec_api_with_recovery_on(scenario):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        api_test(swarm_env.env(scenario=scenario, max_cycles=60), num_cycles=60)


def test_vector_env_matches_the_parallel_env_with_recovery_on(scenario):
    venv = SwarmVecEnv(scenario, 1, seed=5, recovery_features=True)
    assert venv.observation_space.shape == (58,) and venv.action_space.shape == (5,)
    env = swarm_env.parallel_env(scenario=scenario, max_cycles=venv.max_steps)
    obs_p, _ = env.reset(seed=5)
    obs_v = venv.reset()
    np.testing.assert_array_equal(obs_v, np.stack([obs_p[a] for a in env.possible_agents]))
    for _ in range(30):
        obs_v, _, _, infos_v = venv.step(np.zeros((10, 5), dtype=np.float32))
        obs_p, _, _, _, infos_p = env.step(_zeros(env, 5))
    np.testing.assert_array_equal(obs_v, np.stack([obs_p[a] for a in env.possible_agents]))
    assert [info["phase"] for info in infos_v] == [infos_p[a]["phase"] for a in env.possible_agents]
    with pytest.raises(ValueError, match=r"actions: expected shape \(10, 5\), got \(10, 4\)"):
        venv.step_async(np.zeros((10, 4), dtype=np.float32))


def test_eval_reports_the_recovery_from_its_own_rows(scenario, tmp_path):
    """summary.json's "recovery" is the report of the episodes.csv rows' recovery columns (a short budget)."""
    import csv
    import dataclasses

    from baselines.evaluate import RECORD_FIELDS, RECOVERY_RECORD_FIELDS, evaluate
    from baselines.recovery_report import RecoveryRecords, recovery_summary
    from baselines.report import write_episodes_csv

    short = scenario.replace(recovery=dataclasses.replace(scenario.recovery, budget_s=40.0))
    result = evaluate("lqri-paper", short, episodes=2, seed=11, workers=1)
    report = result.summary["recovery"]
    rows = result.records
    assert report["episodes"] == 2 and sum(report["envelope"].values()) == 2
    e, n = 2, 10

    def grid(name, default=np.nan):
        return np.array([default if getattr(r, name) is None else getattr(r, name) for r in rows]).reshape(e, n)

    rec = RecoveryRecords(
        outcome=grid("outcome").astype(object), touchdown_time_s=grid("touchdown_time_s").astype(float),
        t_cleared=grid("t_cleared_s").astype(float), waveoffs=grid("waveoffs").astype(int),
        recovered=grid("recovered").astype(bool), in_envelope=grid("in_envelope")[:, 0].astype(bool),
        envelope=grid("envelope")[:, 0].astype(object), makespan_s=grid("makespan_s")[:, 0].astype(float),
    )  # fmt: skip
    expected = recovery_summary(rec, intervals=result.summary["distinct_episodes"] > 1,
                                clearance=report["clearance"], information=report["information"])  # fmt: skip
    # the touchdown time of a drone lost on the deck is in the simulator's record, not in its csv row
    for part in ("in_envelope", "out_of_envelope"):
        assert report[part].get("losses") == expected[part].get("losses")
    assert report["in_envelope"]["recoveries"] == expected["in_envelope"]["recoveries"]
    assert report["in_envelope"]["all_recovered_share"] == expected["in_envelope"]["all_recovered_share"]
    assert report["in_envelope"]["waveoffs"] == expected["in_envelope"]["waveoffs"]
    assert report["in_envelope"]["makespan_s"] == expected["in_envelope"]["makespan_s"]
    path = write_episodes_csv(tmp_path / "episodes.csv", [result])
    with path.open() as handle:
        assert tuple(next(csv.reader(handle))) == (*RECORD_FIELDS, *RECOVERY_RECORD_FIELDS)

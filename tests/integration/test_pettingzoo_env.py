"""The PettingZoo parallel env against PettingZoo's own suites and our contract."""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from pettingzoo.test import (
    api_test,
    max_cycles_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    state_test,
)

import swarm_env
from swarm_env import ship_landing_v0
from swarm_env.swarm.scenario import RandomisationConfig, make_scenario
from swarm_env.swarm.simulator import SwarmSimulator

ZERO = np.zeros(4, dtype=np.float32)


def _zero_actions(env):
    return {a: ZERO for a in env.agents}


def test_public_surface():
    assert swarm_env.raw_env is swarm_env.SwarmLandingEnv
    assert ship_landing_v0.parallel_env is swarm_env.parallel_env
    env = swarm_env.parallel_env()
    assert env.possible_agents == [f"drone_{i}" for i in range(10)]
    assert env.observation_space("drone_0") is env.observation_space("drone_9")
    assert env.action_space("drone_0") is env.action_space("drone_9")
    assert env.observation_space("drone_3").dtype == np.float32
    assert env.action_space("drone_3").shape == (4,)


@pytest.mark.parametrize("mode", ["residual", "setpoint", "direct"])
def test_parallel_api(mode):
    parallel_api_test(swarm_env.parallel_env(action_mode=mode, max_cycles=200), num_cycles=200)


def test_aec_api():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        api_test(swarm_env.env(max_cycles=100), num_cycles=100)


def test_parallel_seed():
    parallel_seed_test(lambda: swarm_env.parallel_env(scenario="rough_sea", max_cycles=150), num_cycles=150)


def test_max_cycles():
    max_cycles_test(ship_landing_v0)


def test_render_headless():
    render_test(lambda render_mode=None: swarm_env.env(render_mode=render_mode))


def test_rgb_array_frame():
    env = swarm_env.parallel_env(render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0  # something is drawn


def test_human_without_display_says_so(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = swarm_env.parallel_env(render_mode="human")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="needs a display"):
        assert env.render() is None


def test_state():
    state_test(swarm_env.env(max_cycles=20), swarm_env.parallel_env(max_cycles=20), num_cycles=10)


def _run(env, seed, actions_fn, steps):
    out = []
    obs, infos = env.reset(seed=seed)
    out.append((obs, infos))
    for k in range(steps):
        if not env.agents:
            break
        out.append(env.step(actions_fn(env, k)))
    return out


def _random_actions(env, k):
    rng = np.random.default_rng(k)
    return {a: rng.uniform(-1, 1, 4).astype(np.float32) for a in env.agents}


def test_full_episode_determinism():
    """Two instances, same seed, same actions: identical to the last step."""
    a = _run(swarm_env.parallel_env(scenario="rough_sea", action_mode="setpoint"), 7, _random_actions, 10_000)
    b = _run(swarm_env.parallel_env(scenario="rough_sea", action_mode="setpoint"), 7, _random_actions, 10_000)
    assert len(a) == len(b) > 1
    for x, y in zip(a, b, strict=True):
        assert data_equivalence(x, y)


def test_pickle_round_trip():
    env = swarm_env.parallel_env(scenario="rough_sea")
    env.reset(seed=3)
    for _ in range(50):
        env.step(_zero_actions(env))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(100):
        x = env.step(_zero_actions(env))
        y = clone.step(_zero_actions(clone))
        assert data_equivalence(x, y)


@pytest.mark.parametrize("mode", ["residual", "setpoint"])
@pytest.mark.parametrize("baseline", ["paper", "tracking"])
def test_zero_action_reproduces_baseline(mode, baseline):
    env = swarm_env.parallel_env(scenario="rough_sea", action_mode=mode, baseline=baseline)
    env.reset(seed=11)
    sim = SwarmSimulator("rough_sea", 1, law=baseline, seed=11)
    for _ in range(1500):
        env.step(_zero_actions(env))
        sim.step()
    assert np.array_equal(env._task.sim.state, sim.state)
    assert np.array_equal(env._task.sim.status, sim.status)


def test_paper_episode_ends_with_metrics():
    env = swarm_env.parallel_env()
    env.reset(seed=0)
    ended = {}
    while env.agents:
        obs, rew, term, _trunc, infos = env.step(_zero_actions(env))
        for a in term:
            assert np.all(np.isfinite(obs[a])) and np.isfinite(rew[a])
            assert set(infos[a]["reward_terms"]) == {
                "approach", "impact_energy", "landing_error", "success", "failure", "control_effort", "touchdown_tilt"
            }  # fmt: skip
            assert rew[a] == pytest.approx(sum(infos[a]["reward_terms"].values()), rel=1e-5, abs=1e-6)
            if term[a]:
                ended[a] = infos[a]
    assert set(ended) == set(env.possible_agents)
    for info in ended.values():
        assert info["landed"] and info["failure"] is None
        assert info["normal_speed_mps"] < 1.0
        assert info["landing_error_m"] > 0 and info["impact_energy_j"] > 0
        # the touchdown rewards are the documented weights times the metrics
        assert info["reward_terms"]["landing_error"] == pytest.approx(-info["landing_error_m"], rel=1e-5)
        assert info["reward_terms"]["impact_energy"] == pytest.approx(-info["impact_energy_j"] / 0.1, rel=1e-5)
        assert info["reward_terms"]["success"] == 5.0


def test_truncation_at_exactly_max_cycles():
    env = swarm_env.parallel_env(max_cycles=37)
    env.reset(seed=0)
    for _k in range(37):
        _obs, _rew, term, trunc, infos = env.step(_zero_actions(env))
    assert all(trunc.values()) and not any(term.values())
    assert all(infos[a]["TimeLimit.truncated"] for a in trunc)
    assert all(infos[a]["failure"] == "timeout" for a in trunc)
    # not landing is penalised like a failure, so it is no way out of the landing-error penalty
    assert all(infos[a]["reward_terms"]["failure"] == -10.0 for a in trunc)
    assert env.agents == []
    with pytest.raises(RuntimeError, match="episode ended"):
        env.step({})


def test_bad_actions_are_named():
    env = swarm_env.parallel_env()
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(_zero_actions(env))
    env.reset(seed=0)
    good = _zero_actions(env)
    with pytest.raises(TypeError, match="expected a dict"):
        env.step([ZERO] * 10)
    with pytest.raises(ValueError, match=r"missing action for live agent\(s\) \['drone_3'\]"):
        env.step({a: ZERO for a in env.agents if a != "drone_3"})
    with pytest.raises(ValueError, match="unknown agent id"):
        env.step({**good, "drone_12": ZERO})
    with pytest.raises(ValueError, match=r"action for drone_3: expected shape \(4,\), got \(1, 4\)"):
        env.step({**good, "drone_3": np.zeros((1, 4))})
    with pytest.raises(ValueError, match="action for drone_5: expected finite values"):
        env.step({**good, "drone_5": np.array([0, np.nan, 0, 0])})
    with pytest.raises(ValueError, match="action for drone_5: expected finite values"):
        env.step({**good, "drone_5": np.array([np.inf, 0, 0, 0])})
    with pytest.raises(TypeError, match="unexpected keyword"):
        swarm_env.parallel_env(colour="red")
    with pytest.raises(swarm_env.ConfigError, match="action_mode"):
        swarm_env.parallel_env(action_mode="teleport")


def test_out_of_range_action_is_clipped_to_the_boundary():
    a, b = swarm_env.parallel_env(), swarm_env.parallel_env()
    a.reset(seed=0)
    b.reset(seed=0)
    big = np.array([5.0, -3.0, 1.5, -100.0], dtype=np.float32)
    edge = np.clip(big, -1, 1)
    for _ in range(20):
        x = a.step({ag: big for ag in a.agents})
        y = b.step({ag: edge for ag in b.agents})
        assert data_equivalence(x, y)


def test_non_finite_state_fails_the_drone_not_the_env():
    env = swarm_env.parallel_env(action_mode="direct")
    env.reset(seed=0)
    env._task.sim.state[0, 4, 3:6] = 1e308  # rates whose products overflow to inf within the step
    obs, rew, term, _trunc, infos = env.step(_zero_actions(env))
    assert all(np.all(np.isfinite(o)) for o in obs.values())
    assert all(np.isfinite(r) for r in rew.values())
    assert term["drone_4"] and infos["drone_4"]["failure"] == "non_finite_state"
    assert infos["drone_4"]["reward_terms"]["failure"] == -10.0
    assert np.all(np.isfinite(env._task.sim.state))
    assert not any(term[a] for a in term if a != "drone_4")


def test_reset_draws_the_documented_randomisation_from_the_seed():
    def first_obs(env, seed):
        obs, _ = env.reset(seed=seed)
        return np.stack([obs[a] for a in env.possible_agents])

    paper = swarm_env.parallel_env()
    assert np.array_equal(first_obs(paper, 0), first_obs(paper, 1))  # the paper scenario is exact
    rough = swarm_env.parallel_env(scenario="rough_sea")
    assert np.array_equal(first_obs(rough, 4), first_obs(rough, 4))
    assert not np.array_equal(first_obs(rough, 4), first_obs(rough, 5))
    # asked otherwise: the paper scenario with initial-state perturbations
    shaken = make_scenario("paper", randomisation=RandomisationConfig(position_std=0.5))
    env = swarm_env.parallel_env(scenario=shaken)
    assert not np.array_equal(first_obs(env, 0), first_obs(env, 1))
    assert np.array_equal(first_obs(env, 0), first_obs(env, 0))

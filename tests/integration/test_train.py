"""A tiny training run end to end: train, save, resume, load, evaluate."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from baselines.evaluate import evaluate
from baselines.policies import SB3Policy
from swarm_env.errors import ConfigError
from swarm_env.physics.airframe import AIRFRAMES, HEAVY_MARITIME
from swarm_env.rl.actions import ActionConfig
from swarm_env.rl.rewards import RewardConfig
from swarm_env.rl.task import TaskConfig
from swarm_env.swarm.airframes import apply_airframe
from swarm_env.swarm.scenario import make_scenario
from swarm_land.cli import main
from training import train_residual
from training.config import TrainConfig, load_config
from training.train import selection_score
from training.train_residual import train

TINY = [
    "--set", "timesteps=1280", "--set", "n_worlds=1", "--set", "n_steps=64", "--set", "batch_size=64",
    "--set", "n_epochs=1", "--set", "eval_every=640", "--set", "checkpoint_every=640", "--set", "eval_episodes=1",
    "--set", "action_repeat=20",
]  # fmt: skip


@pytest.fixture(autouse=True)
def _one_thread(one_torch_thread):
    """Every test here trains a tiny network (see conftest.one_torch_thread)."""


def test_train_save_resume_load_evaluate(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["train", "--algo", "ppo", "--scenario", "paper", "--out", str(out), "--no-progress", *TINY]) == 0
    for name in ("model.zip", "vecnormalize.pkl", "config.json", "learning_curve.csv", "checkpoints/latest.json"):
        assert (out / name).is_file(), name
    config = json.loads((out / "config.json").read_text())
    assert config["algo"] == "ppo" and config["action_mode"] == "setpoint" and config["timesteps_done"] >= 1280
    rows = (out / "learning_curve.csv").read_text().splitlines()
    assert rows[0].startswith("timesteps,") and len(rows) >= 3
    assert not list(out.rglob(".tmp-*")) and not list(out.rglob(".save-*"))
    best = json.loads((out / "best" / "config.json").read_text())
    scores = [float(r.split(",")[-1]) for r in rows[1:]]
    assert best["selection_score"] == pytest.approx(max(scores))

    # resume continues from the latest checkpoint, to the new total
    assert main(["train", "--out", str(out), "--resume", "--no-progress", *TINY[:-2], "--set", "timesteps=2560",
                 "--set", "action_repeat=20"]) == 0  # fmt: skip
    assert json.loads((out / "config.json").read_text())["timesteps_done"] >= 2560

    # the directory alone is a policy: swarm-land eval --policy DIR
    policy = SB3Policy(out)
    result = evaluate(policy, "paper", 1, 5, progress=False)
    assert result.summary["episodes"] == 1 and len(result.records) == 10
    obs = np.zeros((1, 10, 37), dtype=np.float32)
    assert policy.act(obs).shape == (1, 10, 4)
    eval_dir = str(tmp_path / "eval")
    assert main(["eval", "--policy", str(out), "--episodes", "1", "--out", eval_dir, "--no-progress"]) == 0
    assert (tmp_path / "eval" / "summary.json").is_file()


def test_sac_trains_too(tmp_path):
    cfg = load_config(
        None, ["timesteps=640", "n_worlds=1", "batch_size=64", "eval_every=100000", "eval_episodes=1",
               "action_repeat=20", "checkpoint_every=100000"], algo="sac",
    )  # fmt: skip
    train(cfg, tmp_path / "sac", progress=False)
    assert SB3Policy(tmp_path / "sac").algo == "sac"


def test_config_file_and_overrides(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('scenario = "rough_sea"\nn_worlds = 4\n[rewards]\nenergy_scale = 0.05\n')
    cfg = load_config(path, ["n_worlds=8", "rewards.success=7"], algo="sac")
    assert (cfg.scenario, cfg.n_worlds, cfg.algo) == ("rough_sea", 8, "sac")
    assert cfg.rewards.energy_scale == 0.05 and cfg.rewards.success == 7
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg


def test_the_lqri_design_is_a_field_of_the_config_and_reaches_the_task():
    q = [100.0, 100.0, 6000.0, 1080.0, 1080.0, 1080.0, 180.0, 180.0, 180.0, 100.0, 100.0, 1000.0, 10.0, 10.0, 3e4]
    cfg = load_config(None, [f"lqri_q_diagonal={q}"])
    assert cfg.task.lqri_q_diagonal == tuple(q) and cfg.task.simulated_scenario.controller.q_diagonal == tuple(q)
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg
    assert TaskConfig.from_dict(cfg.to_dict()).lqri_q_diagonal == tuple(q)  # what a trained policy rebuilds
    assert load_config(None, []).task.lqri_q_diagonal is None


def test_the_airframe_is_a_field_of_the_config_recorded_by_the_run_and_flown_by_eval(tmp_path, capsys):
    heavy = load_config(None, [], airframe="heavy_maritime")
    assert heavy.task.simulated_scenario.quad == HEAVY_MARITIME.quad and TrainConfig.from_dict(heavy.to_dict()) == heavy
    assert load_config(None, ["airframe=paper_quad"]) == load_config(None, [])  # the scenario's own: one way to say it
    assert load_config(None, []).to_dict()["airframe"] == "paper_quad"  # recorded by name either way
    with pytest.raises(ConfigError, match=r"airframe: expected one of \['heavy_maritime', 'paper_quad'\], got 'blimp'"):
        load_config(None, ["airframe=blimp"])
    assert tuple(sorted(AIRFRAMES)) == train_residual.AIRFRAME_NAMES  # the parsers' light copy (baselines.runs)
    assert main(["train", "--airframe", "blimp", "--out", str(tmp_path / "x")]) == 2  # argparse's choices
    assert "invalid choice: 'blimp'" in capsys.readouterr().err

    out = tmp_path / "heavy"
    args = ["train", "--scenario", "paper", "--airframe", "heavy_maritime", "--out", str(out), "--no-progress", *TINY]
    assert main(args) == 0
    assert json.loads((out / "config.json").read_text())["airframe"] == "heavy_maritime"
    assert json.loads((out / "best" / "config.json").read_text())["airframe"] == "heavy_maritime"
    policy = SB3Policy(out)
    assert policy.airframe == "heavy_maritime" and policy.describe()["airframe"] == "heavy_maritime"
    # eval flies it: the episode is the paper scenario flown by the heavy airframe, not by paper_quad
    flown = evaluate(policy, "paper", 1, 5, progress=False)
    policy.airframe = None  # as if it recorded none: the scenario's airframe
    as_heavy = evaluate(policy, apply_airframe(make_scenario("paper"), "heavy_maritime"), 1, 5, progress=False)
    as_paper = evaluate(policy, "paper", 1, 5, progress=False)
    energy = "impact_energy_j"
    assert flown.summary[energy] == as_heavy.summary[energy] != as_paper.summary[energy]
    eval_dir = tmp_path / "eval"
    assert main(["eval", "--policy", str(out), "--episodes", "1", "--seed", "5", "--out", str(eval_dir),
                 "--no-progress", "--no-figures"]) == 0  # fmt: skip
    entry = json.loads((eval_dir / "summary.json").read_text())["entries"][0]
    assert entry["policy_info"]["airframe"] == "heavy_maritime" and entry[energy] == flown.summary[energy]


def test_action_scales_are_a_table_of_the_config_and_reach_the_task():
    cfg = load_config(None, ["actions.setpoint_scale=[10.0, 30.0, 3.0, 0.5]", "action_mode=setpoint"])
    assert cfg.task.actions.setpoint_scale == (10.0, 30.0, 3.0, 0.5)
    assert cfg.task.actions.residual_torque == ActionConfig().residual_torque  # the rest stay the defaults
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg
    # a trained policy's config.json carries them: the task it rebuilds acts with the trained scales
    assert TaskConfig.from_dict(cfg.to_dict()).actions == cfg.actions
    with pytest.raises(ConfigError, match=r"actions\.setpoint_scale: expected shape \(4,\), got \(2,\)"):
        load_config(None, ["actions.setpoint_scale=[1.0, 2.0]"])
    with pytest.raises(TypeError, match="foo"):
        load_config(None, ["actions.foo=1"])


def test_selection_score_is_the_rewards_touchdown_part_in_either_energy_shape():
    summary = {"landed_rate": 0.8, "safe_touchdown_rate": 0.6, "landing_error_m": {"mean": 2.0},
               "impact_energy_j": {"mean": 0.5}}  # fmt: skip
    linear = TrainConfig(rewards=RewardConfig(energy_scale=0.1))
    assert selection_score(summary, linear) == pytest.approx(5.0 * 0.6 - (2.0 + 0.5 / 0.1) * 0.8 - 10.0 * 0.2)
    log = TrainConfig(rewards=RewardConfig(energy_scale=0.01, energy_shape="log", impact_energy=1.5, failure=20.0))
    assert selection_score(summary, log) == pytest.approx(
        5.0 * 0.6 - (2.0 + 1.5 * math.log1p(0.5 / 0.01)) * 0.8 - 20.0 * 0.2
    )


def test_bad_training_input_is_named(tmp_path, capsys):
    with pytest.raises(ConfigError, match="algo"):
        load_config(None, [], algo="dqn")
    with pytest.raises(TypeError, match="learning_rat"):
        load_config(None, ["learning_rat=0.1"])
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="eval_seed"):
        TrainConfig(eval_seed=5)
    assert main(["train", "--out", str(tmp_path / "x"), "--set", "n_worlds=0"]) == 2
    assert "n_worlds" in capsys.readouterr().err
    with pytest.raises(ConfigError, match=r"lqri_q_diagonal: expected shape \(15,\), got \(2,\)"):
        load_config(None, ["lqri_q_diagonal=[1.0, 2.0]"])
    with pytest.raises(ConfigError, match="lqri_q_diagonal: expected a list of the 15 diagonal weights"):
        load_config(None, ["lqri_q_diagonal=5"])


def test_a_curriculum_widens_the_training_ranges_rollout_by_rollout(tmp_path, monkeypatch):
    from swarm_env.swarm.simulator import SwarmSimulator

    scenario = tmp_path / "randomised.toml"
    scenario.write_text('base = "sea_state_4"\n[randomisation]\nsea_state = [3.0, 6.0]\nmass_factor = [0.9, 1.1]\n')
    stages: list[tuple[float, float]] = []
    original = SwarmSimulator.set_randomisation

    def recording(self, randomisation):
        stages.append(randomisation.sea_state)
        original(self, randomisation)

    monkeypatch.setattr(SwarmSimulator, "set_randomisation", recording)
    cfg = load_config(
        None, [*(item for item in TINY if item != "--set"), f"scenario={scenario}", "curriculum_start=0.0",
               "curriculum_timesteps=1280", "eval_every=100000", "checkpoint_every=100000"],
    )  # fmt: skip
    train(cfg, tmp_path / "run", progress=False)
    # two rollouts of 64 steps x 10 slots: the mildest point, then half the sea-state range
    assert stages == [(3.0, 3.0), (3.0, 4.5)]
    with pytest.raises(ConfigError, match="curriculum_timesteps: expected the timesteps"):
        load_config(None, [f"scenario={scenario}", "curriculum_start=0.5"])
    with pytest.raises(ConfigError, match="curriculum_start: expected a scenario with domain randomisation"):
        load_config(None, ["curriculum_start=0.5", "curriculum_timesteps=100"])
    with pytest.raises(ConfigError, match=r"curriculum_start: expected a value in \[0.0, 1.0\], got 2.0"):
        load_config(None, ["curriculum_start=2.0"])
    staged = TrainConfig(curriculum_start=0.2, curriculum_timesteps=10, scenario=str(scenario))
    assert staged.curriculum_fraction(5) == pytest.approx(0.6) and staged.curriculum_fraction(50) == 1.0


_CONFIGS = Path(__file__).resolve().parents[2] / "training" / "configs"


@pytest.mark.parametrize(
    "path",
    sorted(
        p
        for p in _CONFIGS.glob("**/*.toml")
        if "scenario" not in p.name and p.name not in {"paper_perturbed.toml", "rough_sea_rllib.toml"}
    ),
    ids=lambda p: str(p.relative_to(_CONFIGS)),
)
def test_every_shipped_training_config_loads(path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(_CONFIGS.parents[1])  # their scenario paths are relative to the repository
    config = load_config(path)
    assert config.timesteps > 0 and config.task.scenario.name != ""


def test_the_tilt_slope_run_is_the_shipped_config_with_one_override(monkeypatch: pytest.MonkeyPatch) -> None:
    # README, "every combination tried": --config training/configs/all_weather.toml --set rewards.touchdown_tilt=10
    monkeypatch.chdir(_CONFIGS.parents[1])
    shipped = load_config(_CONFIGS / "all_weather.toml")
    tilt = load_config(_CONFIGS / "all_weather.toml", ["rewards.touchdown_tilt=10"])
    assert tilt.rewards.touchdown_tilt == 10.0 and shipped.rewards.touchdown_tilt == 0.0
    assert dataclasses.replace(tilt, rewards=shipped.rewards) == shipped

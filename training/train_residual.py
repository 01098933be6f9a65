"""Train a residual agent with Stable-Baselines3 on the batched vector env.

One policy is shared by the ten drones (one vector-env slot per drone). Observations (and,
by default, rewards) are normalised with ``VecNormalize``; the policy acts every
``action_repeat`` control steps. Every ``eval_every`` timesteps the current policy is
evaluated on held-out seeds next to the LQR-I baselines (TensorBoard and
``learning_curve.csv``); checkpoints are written atomically and ``--resume`` continues the
latest one. The output directory holds everything ``swarm-land eval --policy DIR`` needs:
``model.zip``, ``vecnormalize.pkl`` and ``config.json`` of the final policy, and the same
for the best held-out evaluation so far in ``DIR/best`` (see :func:`selection_score`).

Usage::

    swarm-land train --algo ppo --scenario paper --timesteps 2000000 --out runs/ppo-paper
    python -m training.train_residual --config training/configs/paper.toml --out runs/ppo-paper
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from baselines.io import write_json_atomic, write_text_atomic
from swarm_env.errors import ConfigError
from training.config import ALGOS, TrainConfig, load_config

__all__ = ["add_arguments", "main", "run_from_args", "save_policy_dir", "train"]

CURVE_FIELDS = (
    "timesteps", "wall_time_s", "episodes", "safe_touchdown_rate", "on_slot_rate", "landed_rate",
    "landing_error_mean_m", "impact_energy_mean_j", "normal_speed_mean_mps", "selection_score",
)  # fmt: skip


def _make_venv(cfg: TrainConfig, seed: int) -> Any:
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from swarm_env.rl.vec_env import SwarmVecEnv

    base = SwarmVecEnv(
        cfg.scenario, cfg.n_worlds, action_mode=cfg.action_mode, baseline=cfg.baseline,
        rewards=cfg.rewards, seed=seed, action_repeat=cfg.action_repeat,
    )  # fmt: skip
    base.render_mode = None
    monitored = VecMonitor(base)
    return VecNormalize(monitored, norm_obs=True, norm_reward=cfg.normalize_reward, gamma=cfg.gamma, clip_obs=10.0)


def _make_model(cfg: TrainConfig, venv: Any, tb_dir: Path) -> Any:
    from stable_baselines3 import PPO, SAC

    policy_kwargs = {"net_arch": list(cfg.net_arch), "log_std_init": cfg.log_std_init}
    common: dict[str, Any] = {
        "learning_rate": cfg.learning_rate, "gamma": cfg.gamma, "seed": cfg.seed, "device": "cpu", "verbose": 0,
    }  # fmt: skip
    if cfg.algo == "ppo":
        return PPO(
            "MlpPolicy", venv, n_steps=cfg.n_steps, batch_size=cfg.batch_size, n_epochs=cfg.n_epochs,
            ent_coef=cfg.ent_coef, policy_kwargs=policy_kwargs, tensorboard_log=str(tb_dir), **common,
        )  # fmt: skip
    return SAC(
        "MlpPolicy", venv, batch_size=cfg.batch_size, buffer_size=300_000, learning_starts=cfg.batch_size * 4,
        train_freq=1, gradient_steps=max(1, venv.num_envs // 64), policy_kwargs=policy_kwargs,
        tensorboard_log=str(tb_dir), **common,
    )  # fmt: skip


def _replace_file(tmp_dir: Path, name: str, target_dir: Path) -> None:
    os.replace(tmp_dir / name, target_dir / name)


def save_policy_dir(
    directory: Path, model: Any, venv: Any, cfg: TrainConfig, extra: dict[str, Any] | None = None
) -> None:
    """Write ``model.zip``, ``vecnormalize.pkl`` and ``config.json`` into ``directory``, each atomically.

    Args:
        directory: the output directory (created if missing).
        model: the SB3 model.
        venv: its ``VecNormalize`` (whose statistics the policy needs).
        cfg: the training configuration.
        extra: more fields for ``config.json`` (e.g. timesteps done).
    """
    directory.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=directory, prefix=".save-") as tmp:
        t = Path(tmp)
        model.save(t / "model.zip")
        venv.save(t / "vecnormalize.pkl")
        _replace_file(t, "model.zip", directory)
        _replace_file(t, "vecnormalize.pkl", directory)
    write_json_atomic(directory / "config.json", {**cfg.to_dict(), **(extra or {})})


def _live_policy(model: Any, venv: Any, cfg: TrainConfig) -> Any:
    """The model being trained, seen through the evaluator's :class:`~baselines.policies.Policy` interface."""
    from baselines.policies import Policy
    from swarm_env.rl.actions import ActionConfig

    class LivePolicy(Policy):
        def __init__(self) -> None:
            self.name = f"{cfg.algo}-{cfg.scenario} (training)"
            self.action_mode, self.baseline, self.action_repeat = cfg.action_mode, cfg.baseline, cfg.action_repeat
            self.needs_observations = True
            self.actions = ActionConfig()

        def act(self, obs: np.ndarray) -> np.ndarray:
            flat = obs.reshape(-1, obs.shape[-1])
            action, _ = model.predict(venv.normalize_obs(flat), deterministic=True)
            return np.asarray(action, dtype=np.float32).reshape(*obs.shape[:-1], 4)

    return LivePolicy()


def _evaluate(policy: Any, cfg: TrainConfig) -> dict[str, Any]:
    from baselines.evaluate import evaluate

    result = evaluate(policy, cfg.scenario, cfg.eval_episodes, cfg.eval_seed, progress=False)
    return result.summary


def selection_score(summary: dict[str, Any], cfg: TrainConfig) -> float:
    """The touchdown part of the training reward, per drone-episode, on the held-out seeds.

    ``success * safe rate - (landing_error * mean error + impact_energy * mean energy /
    energy_scale) * landed rate - failure * (1 - landed rate)``: what the reward asks for,
    without the per-step shaping; the checkpoint that maximises it is kept as ``best/``.
    """
    w = cfg.rewards
    landed = float(summary.get("landed_rate") or 0.0)
    error = (summary.get("landing_error_m") or {}).get("mean") or 0.0
    energy = (summary.get("impact_energy_j") or {}).get("mean") or 0.0
    safe = float(summary.get("safe_touchdown_rate") or 0.0)
    touchdown_cost = w.landing_error * error + w.impact_energy * energy / w.energy_scale
    return w.success * safe - touchdown_cost * landed - w.failure * (1.0 - landed)


def _curve_row(timesteps: int, wall: float, summary: dict[str, Any], cfg: TrainConfig) -> dict[str, Any]:
    def mean(key: str) -> float | None:
        stats = summary.get(key) or {}
        return stats.get("mean")

    return {
        "timesteps": timesteps,
        "wall_time_s": round(wall, 1),
        "episodes": summary.get("episodes"),
        "safe_touchdown_rate": summary.get("safe_touchdown_rate"),
        "on_slot_rate": summary.get("on_slot_rate"),
        "landed_rate": summary.get("landed_rate"),
        "landing_error_mean_m": mean("landing_error_m"),
        "impact_energy_mean_j": mean("impact_energy_j"),
        "normal_speed_mean_mps": mean("normal_speed_mps"),
        "selection_score": round(selection_score(summary, cfg), 6),
    }


def _write_curve(path: Path, rows: list[dict[str, Any]]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=CURVE_FIELDS)
    writer.writeheader()
    writer.writerows(rows)
    write_text_atomic(path, buf.getvalue())


def _read_curve(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    with path.open() as f:
        return list(csv.DictReader(f))


def _callbacks(
    cfg: TrainConfig, out: Path, venv: Any, start_wall: float, curve: list[dict[str, Any]], progress: bool
) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    class Progress(BaseCallback):
        def _on_training_start(self) -> None:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=cfg.timesteps, initial=self.model.num_timesteps, unit="step", disable=not progress)

        def _on_step(self) -> bool:
            if self.n_calls % 20 == 0:
                self.bar.n = self.model.num_timesteps
                self.bar.refresh()
            return True

        def _on_training_end(self) -> None:
            self.bar.n = self.model.num_timesteps
            self.bar.close()

    class Periodic(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.next_eval = 0
            self.next_ckpt = 0

        def _on_training_start(self) -> None:
            n = self.model.num_timesteps
            self.next_eval = n if not curve else n + cfg.eval_every
            self.next_ckpt = n + cfg.checkpoint_every

        def _on_step(self) -> bool:
            n = self.model.num_timesteps
            if n >= self.next_eval:
                self.next_eval = n + cfg.eval_every
                summary = _evaluate(_live_policy(self.model, venv, cfg), cfg)
                row = _curve_row(n, time.time() - start_wall, summary, cfg)
                curve.append(row)
                _write_curve(out / "learning_curve.csv", curve)
                _keep_if_best(out, self.model, venv, cfg, row)
                for key, value in row.items():
                    if key not in ("timesteps", "wall_time_s") and value is not None:
                        self.logger.record(f"eval/{key}", float(value))
            if n >= self.next_ckpt:
                self.next_ckpt = n + cfg.checkpoint_every
                _checkpoint(out, self.model, venv, cfg)
            return True

    return CallbackList([Progress(), Periodic()])


def _keep_if_best(out: Path, model: Any, venv: Any, cfg: TrainConfig, row: dict[str, Any]) -> None:
    """Save the policy as ``out/best`` when its held-out selection score beats the best so far."""
    best = out / "best"
    previous = (
        json.loads((best / "config.json").read_text()).get("selection_score")
        if (best / "config.json").is_file()
        else None
    )
    if previous is not None and float(row["selection_score"]) <= float(previous):
        return
    extra = {
        "timesteps_done": int(row["timesteps"]),
        "train_wall_time_s": row["wall_time_s"],
        "selection_score": row["selection_score"],
    }
    save_policy_dir(best, model, venv, cfg, extra)
    shutil.copy2(out / "learning_curve.csv", best / "learning_curve.csv")


def _checkpoint(out: Path, model: Any, venv: Any, cfg: TrainConfig) -> None:
    """Write a checkpoint directory atomically (a new name, then the ``latest.json`` pointer)."""
    ckpt_root = out / "checkpoints"
    ckpt_root.mkdir(parents=True, exist_ok=True)
    name = f"step-{model.num_timesteps:012d}"
    tmp = Path(tempfile.mkdtemp(dir=ckpt_root, prefix=".tmp-"))
    base_venv = venv.venv.venv  # VecNormalize -> VecMonitor -> SwarmVecEnv
    save_policy_dir(
        tmp, model, venv, cfg, {"timesteps_done": int(model.num_timesteps), "next_seed": base_venv._next_seed}
    )
    final = ckpt_root / name
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    write_json_atomic(ckpt_root / "latest.json", {"checkpoint": name, "timesteps": int(model.num_timesteps)})
    for old in sorted(p for p in ckpt_root.glob("step-*") if p.name != name)[:-1]:
        shutil.rmtree(old, ignore_errors=True)  # keep the latest two


def train(cfg: TrainConfig, out: Path, *, resume: bool = False, progress: bool = True) -> Path:
    """Train, evaluate periodically, checkpoint, and write the policy directory ``out``.

    Args:
        cfg: the configuration.
        out: output directory.
        resume: continue from ``out/checkpoints/latest.json`` if present.
        progress: show a progress bar.

    Returns:
        ``out``.
    """
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(cfg.torch_threads)
    out.mkdir(parents=True, exist_ok=True)
    latest = out / "checkpoints" / "latest.json"
    start_wall = time.time()
    curve: list[dict[str, Any]] = []
    if resume and latest.is_file():
        pointer = json.loads(latest.read_text())
        ckpt = out / "checkpoints" / pointer["checkpoint"]
        saved = json.loads((ckpt / "config.json").read_text())
        venv = _make_venv(cfg, int(saved["next_seed"]))
        venv = VecNormalize.load(str(ckpt / "vecnormalize.pkl"), venv.venv)
        venv.training = True
        algo: Any = {"ppo": PPO, "sac": SAC}[cfg.algo]
        model = algo.load(ckpt / "model.zip", env=venv, device="cpu", tensorboard_log=str(out / "tb"))
        curve = [row for row in _read_curve(out / "learning_curve.csv") if int(row["timesteps"]) <= model.num_timesteps]
        start_wall -= float(curve[-1]["wall_time_s"]) if curve else 0.0
        reset = False
    else:
        venv = _make_venv(cfg, cfg.seed)
        model = _make_model(cfg, venv, out / "tb")
        reset = True
    write_json_atomic(out / "train_config.json", cfg.to_dict())
    remaining = cfg.timesteps - model.num_timesteps
    if remaining > 0:
        model.learn(
            total_timesteps=remaining, callback=_callbacks(cfg, out, venv, start_wall, curve, progress),
            reset_num_timesteps=reset, tb_log_name=f"{cfg.algo}",
        )  # fmt: skip
    wall = time.time() - start_wall
    final_summary = _evaluate(_live_policy(model, venv, cfg), cfg)
    curve.append(_curve_row(int(model.num_timesteps), wall, final_summary, cfg))
    _write_curve(out / "learning_curve.csv", curve)
    _keep_if_best(out, model, venv, cfg, curve[-1])
    save_policy_dir(
        out, model, venv, cfg, {"timesteps_done": int(model.num_timesteps), "train_wall_time_s": round(wall, 1)}
    )
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``train`` options (shared by ``swarm-land train`` and ``python -m training.train_residual``)."""
    parser.add_argument("--config", metavar="FILE", help="TOML file of TrainConfig fields")
    parser.add_argument("--algo", choices=ALGOS, help="ppo or sac (default: ppo)")
    parser.add_argument("--scenario", metavar="NAME", help="scenario preset (default: paper)")
    parser.add_argument("--timesteps", type=int, metavar="N", help="total timesteps over all drone slots")
    parser.add_argument("--seed", type=int, metavar="K", help="training seed (default: 0)")
    parser.add_argument("--action-mode", dest="action_mode", help="residual or setpoint (default: setpoint)")
    parser.add_argument("--baseline", help="LQR-I law underneath: paper or tracking (default: paper)")
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help="override a config field"
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory")
    parser.add_argument("--resume", action="store_true", help="continue from DIR/checkpoints/latest.json")
    parser.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")


def run_from_args(args: argparse.Namespace) -> int:
    """Run ``train`` from parsed arguments; returns the exit status."""
    try:
        cfg = load_config(
            args.config, args.overrides, algo=args.algo, scenario=args.scenario, timesteps=args.timesteps,
            seed=args.seed, action_mode=args.action_mode, baseline=args.baseline,
        )  # fmt: skip
    except (ConfigError, TypeError) as exc:
        print(f"swarm-land train: error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        print(f"swarm-land train: error: --out: expected a directory, got a file {str(out)!r}", file=sys.stderr)
        return 2
    train(cfg, out, resume=args.resume, progress=args.progress and sys.stderr.isatty())
    print(f"wrote {out}/model.zip, {out}/vecnormalize.pkl, {out}/config.json, {out}/learning_curve.csv")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m training.train_residual``."""
    parser = argparse.ArgumentParser(prog="python -m training.train_residual", description=__doc__.splitlines()[0])
    add_arguments(parser)
    return run_from_args(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())

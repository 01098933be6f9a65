"""``swarm-land sweep``: a 2-trial, tiny-timestep Tune sweep end to end on the local Ray, interrupted and resumed.

The sweep is interrupted the way Ctrl-C interrupts it (SIGINT to the driver, which Tune turns
into a graceful stop) right after its first trial completes, then resumed with
``swarm-land sweep --resume``: the first trial is kept as it was, the second runs.
ASHA's ``max_t`` is below the trials' timesteps, so ASHA stops both at their second evaluation.
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import signal
import sys

import pytest

from swarm_env.errors import ConfigError
from swarm_land.cli import main
from training.sweep import prepare_sweep_dir, run_sweep
from training.sweep_config import SweepConfig, load_sweep_config
from training.train import train

SWEEP = """
[base]
timesteps = 1280
n_worlds = 1
n_steps = 64
batch_size = 64
n_epochs = 1
eval_every = 640
eval_episodes = 1
action_repeat = 20

[search]
seed = {grid = [0, 1]}
learning_rate = {loguniform = [1e-4, 1e-3]}

[scheduler]
asha = {max_t = 640, grace_period = 640}

[run]
max_concurrent = 1
"""
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _interrupt_after_first_trial(marker):
    """A Tune callback that sends SIGINT to the driver once, when the first trial completes (a Ctrl-C)."""
    from ray import tune

    class InterruptOnce(tune.Callback):
        def on_trial_complete(self, iteration, trials, trial, **info):
            with contextlib.suppress(FileExistsError):
                os.close(os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY))  # once, also after the restore
                os.kill(os.getpid(), signal.SIGINT)

    return InterruptOnce()


def _cli(argv: list[str]) -> int:
    with contextlib.redirect_stdout(io.StringIO()):
        return main(argv)


def test_sweep_end_to_end_interrupted_and_resumed(ray_local, tmp_path, one_torch_thread, capfd) -> None:
    config_file = tmp_path / "sweep.toml"
    config_file.write_text(SWEEP)
    out = tmp_path / "sweep"
    config = prepare_sweep_dir(out, config_file, resume=False)
    first = run_sweep(config, out, verbose=0, callbacks=[_interrupt_after_first_trial(str(tmp_path / "sent"))])
    assert [(r.trial, r.status) for r in first.rows] == [("trial_00000", "stopped")]  # ASHA stopped it at max_t
    assert first.remaining == 1 and first.planned == 2  # the second was not started: interrupted
    kept = (out / "trials" / "trial_00000" / "learning_curve.csv").read_bytes()

    capfd.readouterr()
    assert _cli(["sweep", "--resume", "--out", str(out), "--quiet"]) == 0
    shown = capfd.readouterr()
    for mark in ("╭", "Trial status", "View detailed results", "Training started", "Training finished"):
        assert mark not in shown.out + shown.err, mark  # --quiet: none of Tune's box or its progress lines
    with (out / "sweep.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["trial"] for r in rows] == ["trial_00000", "trial_00001"]
    assert [r["seed"] for r in rows] == ["0", "1"]
    for r in rows:
        assert r["status"] == "stopped" and int(r["timesteps"]) >= 640  # ASHA's max_t
        assert float(r["best_score"]) == float(r["best_score"])  # a number
        assert 1e-4 <= float(r["learning_rate"]) <= 1e-3 and float(r["wall_time_s"]) > 0
    assert (out / "trials" / "trial_00000" / "learning_curve.csv").read_bytes() == kept  # not run again
    assert (out / "sweep.png").read_bytes()[:8] == PNG_SIGNATURE

    # each trial's directory is a policy: swarm-land eval --policy takes it
    run = out / "trials" / "trial_00001"
    assert _cli(["eval", "--policy", str(run), "--episodes", "1", "--no-figures", "--no-progress",
                 "--out", str(tmp_path / "eval")]) == 0  # fmt: skip
    # a new sweep refuses the directory of this one
    with pytest.raises(ConfigError, match="holds a sweep; continue it with --resume"):
        prepare_sweep_dir(out, config_file, resume=False)


def test_train_reports_every_evaluation(tmp_path, one_torch_thread) -> None:
    cfg = load_sweep_config_text(SWEEP).trial_config({"seed": 0})
    rows: list[dict] = []
    train(cfg, tmp_path / "run", progress=False, on_evaluation=rows.append)
    with (tmp_path / "run" / "learning_curve.csv").open() as f:
        curve = list(csv.DictReader(f))
    assert [int(r["timesteps"]) for r in rows] == [int(r["timesteps"]) for r in curve]
    assert rows[-1]["timesteps"] >= 1280 and [float(r["selection_score"]) for r in curve] == [
        r["selection_score"] for r in rows
    ]


def load_sweep_config_text(text: str) -> SweepConfig:
    import tomllib

    return SweepConfig.from_dict(tomllib.loads(text))


@pytest.mark.parametrize(
    ("search", "match"),
    [
        ("learning_rat = {grid = [1e-4]}", "learning_rat"),
        ("learning_rate = {normal = [0, 1]}", "expected one of"),
        ("learning_rate = {loguniform = [0.0, 1e-3]}", "0 < low"),
        ("n_steps = {uniform = [32, 64]}", "use grid or choice"),
        ("gamma = {grid = [0.9, 1.5]}", "gamma"),
        ('"rewards.success" = {choice = ["big"]}', "rewards"),
    ],
)
def test_bad_sweep_configs_are_named(tmp_path, search, match) -> None:
    path = tmp_path / "s.toml"
    path.write_text(SWEEP.replace("learning_rate = {loguniform = [1e-4, 1e-3]}", search))
    with pytest.raises(ConfigError, match=match):
        load_sweep_config(path)


def test_sweep_config_reads_every_kind() -> None:
    config = load_sweep_config_text(
        SWEEP.replace("[scheduler]", "[search.rewards]\nsuccess = {uniform = [2.0, 8.0]}\n[scheduler]").replace(
            "seed = {grid = [0, 1]}", "seed = {grid = [0, 1]}\nnet_arch = {choice = [[8], [16, 16]]}"
        )
    )
    assert [(s.key, s.kind) for s in config.search] == [
        ("seed", "grid"), ("net_arch", "choice"), ("learning_rate", "loguniform"), ("rewards.success", "uniform"),
    ]  # fmt: skip
    cfg = config.trial_config({"net_arch": [16, 16], "rewards.success": 3.0, "seed": 1})
    assert cfg.net_arch == (16, 16) and cfg.rewards.success == 3.0 and cfg.seed == 1
    assert cfg.checkpoint_every == cfg.eval_every == 640  # a sweep checkpoints at every evaluation
    assert config.asha is not None and (config.asha.max_t, config.asha.grace_period) == (640, 640)


def test_sweep_command_input_errors_are_one_line(tmp_path, capsys, monkeypatch) -> None:
    out = str(tmp_path / "s")
    assert main(["sweep", "--out", out]) == 2
    assert "--config: expected a SWEEP.toml" in capsys.readouterr().err
    assert main(["sweep", "--resume", "--out", out]) == 2
    assert "holds no sweep" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "ray", None)  # Ray not installed
    assert main(["sweep", "--config", "x.toml", "--out", out]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "pip install -e '.[ray]'" in err

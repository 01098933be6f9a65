"""The command line never touches a file it did not write, and never leaves half a run (issue 23, items 1-4, 6-8,
12 and 13): one test (or more) per item, through ``main([...])``, checking the exit status, the one line on
stderr and every file's bytes before and after.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
from pathlib import Path

import pytest

from baselines.outputs import MANIFEST, write_manifest
from swarm_land.cli import main

PNG = b"\x89PNG\r\n\x1a\n"
TINY = [
    "--set", "timesteps=640", "--set", "n_worlds=1", "--set", "n_steps=64", "--set", "batch_size=64",
    "--set", "n_epochs=1", "--set", "eval_every=640", "--set", "checkpoint_every=640", "--set", "eval_episodes=1",
    "--set", "action_repeat=20",
]  # fmt: skip
SCENARIO = 'base = "paper"\nname = "calm"\n\n[formation]\n'


@pytest.fixture(autouse=True)
def _one_thread(one_torch_thread):
    """The networks here are tiny (see conftest.one_torch_thread)."""


def _tree(root: Path) -> dict[str, str]:
    """Every file under ``root``: relative path -> md5 of its bytes."""
    out = {}
    for dirpath, _dirs, names in os.walk(root):
        for name in names:
            path = Path(dirpath) / name
            out[str(path.relative_to(root))] = hashlib.md5(path.read_bytes()).hexdigest()
    return out


def _line(capsys: pytest.CaptureFixture[str]) -> str:
    """The one line on stderr (and no traceback)."""
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def _stub_eval_figures(monkeypatch: pytest.MonkeyPatch, *, interrupt: bool = False) -> None:
    import baselines.eval_figures

    def stub(results: object, directory: Path) -> list[Path]:
        first = directory / "eval_metrics.png"
        first.write_bytes(PNG + b"new")
        if interrupt:
            raise KeyboardInterrupt  # Ctrl-C while drawing the second figure
        second = directory / "eval_distributions.png"
        second.write_bytes(PNG + b"new")
        return [first, second]

    monkeypatch.setattr(baselines.eval_figures, "save_eval_figures", stub)


# ------------------------------------------------- 1. a manifest deletes nothing
@pytest.mark.parametrize("entry", ["../victim.txt", "ABSOLUTE", "sub/../../victim.txt"])
def test_1_a_hostile_manifest_refuses_the_directory_and_deletes_nothing(
    entry: str, tmp_path: Path, capsys, monkeypatch
) -> None:
    _stub_eval_figures(monkeypatch)
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    entry = str(victim) if entry == "ABSOLUTE" else entry
    out = tmp_path / "eval"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    (out / MANIFEST).write_text(json.dumps({"kind": "eval", "format": 1, "files": ["summary.json", entry]}))
    before = _tree(tmp_path)
    assert main(["eval", "--episodes", "1", "--out", str(out), "--no-progress"]) == 2
    line = _line(capsys)
    assert repr(entry) in line and "not a file name inside it" in line and "--overwrite" in line
    assert _tree(tmp_path) == before


# --------------------------------------------- 2. no manifest: the user's files
def test_2_reproduce_never_takes_over_files_named_like_its_outputs(tmp_path: Path, capsys) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "metrics.json").write_text('{"hand": "made"}')
    (out / "fig7_errors.png").write_bytes(PNG + b"my own figure")
    before = _tree(tmp_path)
    assert main(["reproduce", "--no-figures", "--out", str(out)]) == 2
    line = _line(capsys)
    assert str(out) in line and f"has no {MANIFEST}" in line and "--overwrite" in line
    assert _tree(tmp_path) == before


# ------------------------------------------ 3. refuse, and read inputs first
def test_3_bench_json_refuses_an_existing_file_unless_overwrite(tmp_path: Path, capsys, monkeypatch) -> None:
    import benchmarks.suite

    ran = []
    monkeypatch.setattr(benchmarks.suite, "run_benchmarks", lambda *a, **k: ran.append(1) or {"figures": 1})
    monkeypatch.setattr(benchmarks.suite, "format_table", lambda report: "table")
    path = tmp_path / "bench.json"
    path.write_text('{"mine": true}')
    assert main(["bench", "--quick", "--json", str(path)]) == 2
    line = _line(capsys)
    assert f"argument --json: {path} exists" in line and "--overwrite" in line
    assert ran == [] and path.read_text() == '{"mine": true}'
    assert main(["bench", "--quick", "--json", str(path), "--overwrite"]) == 0
    (aside,) = tmp_path.glob("bench.json.replaced-*")
    assert aside.read_text() == '{"mine": true}' and json.loads(path.read_text()) == {"figures": 1}


@pytest.mark.parametrize("argv", [["eval", "--episodes", "1", "--video", ""], ["reproduce", "--video", ""]])
def test_3_an_empty_video_path_is_an_error(argv: list[str], tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main([*argv, "--out", str(tmp_path / "out")]) == 2
    line = _line(capsys)
    assert "argument --video: expected a" in line and "got ''" in line
    assert list(tmp_path.iterdir()) == []


def test_3_overwrite_reads_a_scenario_file_inside_out_before_moving_it(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    out.mkdir()
    scenario = out / "scn.toml"
    scenario.write_text(SCENARIO)
    (out / "notes.txt").write_text("mine")
    before = _tree(out)
    argv = ["train", "--scenario", str(scenario), "--overwrite", "--out", str(out), "--no-progress", *TINY]
    assert main(argv) == 0, capsys.readouterr().err
    (aside,) = tmp_path.glob("run.replaced-*")
    assert _tree(aside) == before
    config = json.loads((out / "config.json").read_text())
    assert config["scenario_file"]["path"] == str((aside / "scn.toml").resolve())
    assert config["scenario_file"]["sha256"] == hashlib.sha256(SCENARIO.encode()).hexdigest()


@pytest.mark.parametrize("command", ["eval", "reproduce"])
def test_3_overwrite_with_a_video_reads_a_scenario_file_inside_out_before_moving_it(
    tmp_path: Path, capsys, command: str
) -> None:
    out = tmp_path / "run"
    out.mkdir()
    scenario = out / "scn.toml"
    scenario.write_text(SCENARIO.replace("[formation]", "max_time = 1.0"))  # a one-second episode
    (out / "notes.txt").write_text("mine")
    before = _tree(out)
    video = tmp_path / ("videos" if command == "eval" else "calm.gif")
    argv = [command, "--scenario", str(scenario), "--overwrite", "--out", str(out), "--no-figures",
            "--video", str(video), "--video-fps", "2", "--video-speed", "10"]  # fmt: skip
    if command == "eval":
        argv += ["--episodes", "1", "--no-progress", "--video-format", "gif"]
    assert main(argv) == 0, capsys.readouterr().err  # the video's episode re-read the file from where it went
    (aside,) = tmp_path.glob("run.replaced-*")
    assert _tree(aside) == before  # moved aside whole, at the commit
    gif = video / "lqri-paper-calm.gif" if command == "eval" else video
    assert gif.read_bytes()[:6] == b"GIF89a"


# ----------------------------------------------- 4. a run appears whole or not
def test_4_an_eval_interrupted_while_drawing_leaves_the_earlier_run(tmp_path: Path, capsys, monkeypatch) -> None:
    _stub_eval_figures(monkeypatch)
    out = tmp_path / "eval"
    assert main(["eval", "--episodes", "1", "--out", str(out), "--no-progress"]) == 0
    before = _tree(tmp_path)
    _stub_eval_figures(monkeypatch, interrupt=True)
    assert main(["eval", "--episodes", "2", "--out", str(out), "--no-progress"]) == 130
    assert _tree(tmp_path) == before  # the old summary, figures and manifest; no staging directory left
    assert sorted(p.name for p in tmp_path.iterdir()) == ["eval"]


def test_4_a_reproduce_interrupted_after_its_metrics_leaves_nothing(tmp_path: Path, capsys, monkeypatch) -> None:
    import baselines.figures

    def interrupted(*args: object, **kwargs: object) -> list[Path]:
        raise KeyboardInterrupt

    monkeypatch.setattr(baselines.figures, "fig6", interrupted)
    out = tmp_path / "rep"
    assert main(["reproduce", "--out", str(out)]) == 130
    assert list(tmp_path.iterdir()) == []  # no metrics.json without its figures and its manifest


# ------------------------------------------ 6. a run records what it ran
def test_6_resume_checks_the_scenario_file_and_works_from_another_directory(
    tmp_path: Path, capsys, monkeypatch
) -> None:
    work = tmp_path / "work"
    (work / "scenarios").mkdir(parents=True)
    (work / "scenarios" / "calm.toml").write_text(SCENARIO)
    monkeypatch.chdir(work)
    assert main(["train", "--scenario", "scenarios/calm.toml", "--out", "run", "--no-progress", *TINY]) == 0
    config = json.loads((work / "run" / "config.json").read_text())
    record = config["scenario_file"]
    assert record["path"] == str(work / "scenarios" / "calm.toml")
    assert record["sha256"] == hashlib.sha256(SCENARIO.encode()).hexdigest()
    assert record["config"]["name"] == "calm" and record["config"]["formation"]["n_drones"] == 10
    capsys.readouterr()

    (work / "scenarios" / "calm.toml").write_text(SCENARIO + "landing_command_time = 16.0\n")  # edited since
    assert main(["train", "--resume", "--out", "run", "--timesteps", "1280", "--no-progress"]) == 2
    line = _line(capsys)
    assert "calm.toml changed since the run trained on it" in line and "formation.landing_command_time" in line
    assert "restore it" in line

    (work / "scenarios" / "calm.toml").write_text(SCENARIO)  # restored: resumes, from another directory
    monkeypatch.chdir(tmp_path)
    assert main(["train", "--resume", "--out", "work/run", "--timesteps", "1280", "--no-progress"]) == 0, (
        capsys.readouterr().err
    )
    assert json.loads((work / "run" / "config.json").read_text())["timesteps_done"] == 1280


# ----------------------------------------------------- 7. labels are unique
def test_7_two_scenario_files_with_one_name_get_two_labels(tmp_path: Path, capsys, monkeypatch) -> None:
    _stub_eval_figures(monkeypatch)
    a, b = tmp_path / "a.toml", tmp_path / "b.toml"
    a.write_text(SCENARIO)
    b.write_text(SCENARIO + "landing_command_time = 16.0\n")
    out = tmp_path / "eval"
    argv = ["eval", "--episodes", "1", "--scenario", str(a), "--scenario", str(b), "--scenario", "paper"]
    assert main([*argv, "--out", str(out), "--no-progress"]) == 0, capsys.readouterr().err
    entries = json.loads((out / "summary.json").read_text())["entries"]
    labels = [e["scenario"] for e in entries]
    assert labels == [f"calm ({a})", f"calm ({b})", "paper"]
    assert [e["scenario_source"] for e in entries] == [str(a), str(b), "paper"]
    assert [e["scenario_name"] for e in entries] == ["calm", "calm", "paper"]
    with (out / "episodes.csv").open() as handle:
        assert sorted({row["scenario"] for row in csv.DictReader(handle)}) == sorted(labels)


# -------------------------------------------------- 8. the sidecar's checksum
def test_8_an_edited_onnx_sidecar_is_refused(tmp_path: Path, capsys) -> None:
    pytest.importorskip("onnx")
    pytest.importorskip("onnxruntime")
    from baselines.onnx_policy import ONNXPolicy, sidecar_path
    from swarm_env.errors import ConfigError

    model = tmp_path / "policy.onnx"
    assert main(["export", "--policy", "pretrained:paper", "--out", str(model), "--check", "0"]) == 0
    ONNXPolicy(model)  # as exported: accepted
    side = sidecar_path(model)
    data = json.loads(side.read_text())
    data["action_repeat"] = data["action_repeat"] + 1
    side.write_text(json.dumps(data, indent=2))
    with pytest.raises(ConfigError, match="its fields were edited after export"):
        ONNXPolicy(model)
    capsys.readouterr()
    assert main(["eval", "--policy", str(model), "--episodes", "1", "--out", str(tmp_path / "e")]) == 2
    assert "edited after export" in _line(capsys)


# ------------------------------------- 12. export checks its output path first
def _forbid_loading(monkeypatch: pytest.MonkeyPatch) -> None:
    import training.pretrained

    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("the policy was loaded before the output path was checked")

    monkeypatch.setattr(training.pretrained, "resolve_policy", never)


@pytest.mark.parametrize("out", ["", "   ", "policy.onx", "DIR"])
def test_12_a_bad_export_path_is_one_line_before_any_work(out: str, tmp_path: Path, capsys, monkeypatch) -> None:
    _forbid_loading(monkeypatch)
    if out == "DIR":
        out = str(tmp_path / "a.onnx")
        Path(out).mkdir()
    assert main(["export", "--policy", "pretrained:paper", "--out", out]) == 2
    line = _line(capsys)
    assert "argument --out: expected a" in line and repr(out) in line


def test_12_an_existing_or_unwritable_export_path_is_found_first(tmp_path: Path, capsys, monkeypatch) -> None:
    import baselines.outputs

    _forbid_loading(monkeypatch)
    existing = tmp_path / "old.onnx"
    existing.write_bytes(b"old")
    assert main(["export", "--policy", "pretrained:paper", "--out", str(existing)]) == 2
    assert f"argument --out: {existing} exists" in _line(capsys)

    def refuse(*args: object, **kwargs: object) -> None:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(baselines.outputs.tempfile, "mkstemp", refuse)
    assert main(["export", "--policy", "pretrained:paper", "--out", str(tmp_path / "locked" / "p.onnx")]) == 2
    line = _line(capsys)
    assert "argument --out: cannot" in line and "(Permission denied)" in line and ".tmp" not in line
    assert existing.read_bytes() == b"old"


# --------------------------------------------- 13. RLlib run directories
def _rllib_run(out: Path) -> None:
    out.mkdir()
    for name in ("config.json", "policy.npz", "learning_curve.csv"):
        (out / name).write_bytes(b"x")
    (out / "train_config.json").write_text(json.dumps({"backend": "rllib"}))
    write_manifest(out, "train", ["config.json", "policy.npz", "learning_curve.csv", "train_config.json"])


@pytest.mark.parametrize(
    "argv",
    [["train"], ["train", "--resume"], ["train", "--backend", "rllib"], ["train", "--backend", "rllib", "--resume"]],
    ids=" ".join,
)
def test_13_each_rllib_run_message_says_what_to_do(argv: list[str], tmp_path: Path, capsys) -> None:
    pytest.importorskip("ray.rllib")
    out = tmp_path / "rl"
    _rllib_run(out)
    before = _tree(tmp_path)
    assert main([*argv, "--out", str(out), "--no-progress"]) == 2
    line = _line(capsys)
    assert "RLlib" in line and "--overwrite" in line and "choose another --out" in line, line
    assert "continue it with --resume" not in line and "without --resume" not in line, line
    assert _tree(tmp_path) == before

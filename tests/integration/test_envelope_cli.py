"""``swarm-land envelope``: the files it writes, its output transaction, fast help, bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from baselines.outputs import MANIFEST
from swarm_env.physics.envelope import VERDICT_LABELS
from swarm_land import vocabulary
from swarm_land.cli import main

ROOT = Path(__file__).resolve().parents[2]
_ARGS = ["--max-speed", "30", "--speed-step", "1", "--azimuth-step", "45"]


def test_envelope_writes_json_and_the_polar_chart(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "env"
    assert main(["envelope", "--airframe", "heavy_maritime", "--out", str(out), *_ARGS]) == 0
    printed = capsys.readouterr().out
    assert "heavy_maritime over sea_state_4's deck: GO to 19 m/s" in printed and "wrote" in printed
    data = json.loads((out / "envelope.json").read_text())
    assert data["airframe"] == "heavy_maritime" and data["scenario"] == "sea_state_4"
    assert data["speeds_mps"][:3] == [0.0, 1.0, 2.0] and data["azimuths_deg"] == [0, 45, 90, 135, 180, 225, 270, 315]
    assert data["go_limit_mps"] == [19.0] * 8 and data["fly_limit_mps"] == [24.0] * 8
    assert len(data["verdict"]) == 31 and data["command"].startswith("swarm-land envelope --airframe heavy_maritime")
    assert (out / "envelope.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.loads((out / MANIFEST).read_text())["kind"] == "envelope"
    # its own earlier run is replaced; a foreign directory is refused, then moved aside with --overwrite
    assert main(["envelope", "--airframe", "paper_quad", "--out", str(out), *_ARGS]) == 0
    assert json.loads((out / "envelope.json").read_text())["airframe"] == "paper_quad"
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    assert main(["envelope", "--airframe", "paper_quad", "--out", str(mine), *_ARGS]) == 2
    assert "--overwrite" in capsys.readouterr().err and not (mine / "envelope.json").exists()
    assert main(["envelope", "--airframe", "paper_quad", "--out", str(mine), "--overwrite", *_ARGS]) == 0
    assert (mine / "envelope.json").exists() and not (mine / "notes.txt").exists()
    moved = [p for p in tmp_path.iterdir() if p.name.startswith("mine.replaced-")]
    assert len(moved) == 1 and (moved[0] / "notes.txt").read_text() == "keep"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--airframe", "zeppelin"], "invalid choice: 'zeppelin'"),
        (["--airframe", "paper_quad", "--max-speed", "-3"], "--max-speed: expected a number in [1, 60], got '-3'"),
        (["--airframe", "paper_quad", "--azimuth-step", "0"], "--azimuth-step: expected a number in [0.5, 90]"),
        (["--airframe", "paper_quad", "--scenario", "atlantis"], "--scenario"),
        (["--out", "x"], "--airframe"),
    ],
)
def test_bad_input_is_one_line_and_status_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    full = ["envelope", *args] if "--out" in args else ["envelope", "--out", str(tmp_path / "e"), *args]
    assert main(full) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert not (tmp_path / "e").exists()


def test_envelope_help_loads_no_numba_nor_scipy(tmp_path: Path) -> None:
    """``swarm-land envelope --help`` answers with numba and scipy unimportable (it never imports them)."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(
        "import sys\n"
        "class _Block:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        "        if name.split('.')[0] in ('numba', 'scipy'):\n"
        "            raise ImportError(name + ' blocked')\n"
        "        return None\n"
        "sys.meta_path.insert(0, _Block())\n"
    )
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), str(ROOT), env.get("PYTHONPATH", "")])
    code = "import sys\nfrom swarm_land.cli import main\nsys.exit(main(sys.argv[1:]))\n"
    shown = subprocess.run([sys.executable, "-c", code, "envelope", "--help"], env=env, cwd=tmp_path,
                           capture_output=True, text=True, timeout=120)  # fmt: skip
    assert shown.returncode == 0 and "usage: swarm-land envelope" in shown.stdout, shown.stderr
    listed = subprocess.run([sys.executable, "-c", code, "--help"], env=env, cwd=tmp_path,
                            capture_output=True, text=True, timeout=120)  # fmt: skip
    assert listed.returncode == 0 and "envelope" in listed.stdout


def test_vocabulary_names_the_verdicts() -> None:
    assert vocabulary.ENVELOPE_VERDICTS == VERDICT_LABELS


def test_classify_reports_the_shares_of_episodes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "env"
    args = ["envelope", "--airframe", "paper_quad", "--out", str(out), *_ARGS, "--classify", "sea_state_6",
            "--episodes", "4", "--seed", "7"]  # fmt: skip
    assert main(args) == 0
    assert "sea_state_6, 4 episodes from seed 7: GO 0.0 %, HOLD 0.0 %, NO_FLY 100.0 %" in capsys.readouterr().out
    data = json.loads((out / "envelope.json").read_text())
    (row,) = data["episodes"]
    assert row["share"] == {"go": 0.0, "hold": 0.0, "no_fly": 1.0} and row["failed"]["hold tilt"] == 4
    assert row["seed"] == 7 and data["command"].endswith("--episodes 4 --seed 7 --classify sea_state_6")

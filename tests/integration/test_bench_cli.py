"""Smoke test of ``swarm-land bench --quick``: the table and the JSON's structure, never the timings."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
from pathlib import Path

import pytest

from benchmarks.suite import TARGETS, summary_rows
from swarm_land.cli import main

REQUIRED = {"simulator", "parallel_env_steps_per_s", "vec_env_drone_steps_per_s", "eval_episodes_per_s", "peak_rss_mb"}
VERDICTS = {"ok", "below target", "n/a (size)", "", "-"}
WORLDS = (1, 2)


@dataclasses.dataclass(frozen=True)
class BenchRun:
    status: int
    stdout: str
    stderr: str
    report: dict


def _cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def bench_run(tmp_path_factory: pytest.TempPathFactory) -> BenchRun:
    """One in-process ``swarm-land bench --quick --worlds 1,2 --json PATH`` (a few seconds)."""
    path = tmp_path_factory.mktemp("bench") / "new" / "bench.json"  # a missing directory is created
    status, stdout, stderr = _cli(["bench", "--quick", "--worlds", ",".join(map(str, WORLDS)), "--json", str(path)])
    report = json.loads(path.read_text()) if path.exists() else {}
    return BenchRun(status, stdout, stderr, report)


def _is_rate(value: object) -> bool:
    return isinstance(value, float) and math.isfinite(value) and value > 0


def test_bench_succeeds_and_writes_the_json(bench_run: BenchRun) -> None:
    assert bench_run.status == 0, bench_run.stderr
    assert set(bench_run.report) >= REQUIRED
    assert "wrote " in bench_run.stdout.splitlines()[-1]


def test_json_has_one_simulator_entry_per_world_count(bench_run: BenchRun) -> None:
    entries = bench_run.report["simulator"]
    assert [e["n_worlds"] for e in entries] == list(WORLDS)
    for entry in entries:
        assert {"n_worlds", "drone_steps_per_s", "steps_per_s", "steps_timed", "repeats"} <= set(entry)
        assert _is_rate(entry["drone_steps_per_s"])
        assert entry["flying_at_end"] == 1.0  # the quick run times flight only


def test_json_figures_are_positive_numbers(bench_run: BenchRun) -> None:
    r = bench_run.report
    for key in ("parallel_env_steps_per_s", "eval_episodes_per_s", "peak_rss_mb", "compiled_rk4_drone_steps_per_s"):
        assert _is_rate(r[key]), key
    assert _is_rate(r["simulator_1_world_steps_per_s"])
    if "skipped" not in r["vec_env"]:
        assert _is_rate(r["vec_env_drone_steps_per_s"])
    assert r["quick"] is True


def test_json_records_the_machine_and_the_memory_runs(bench_run: BenchRun) -> None:
    machine = bench_run.report["machine"]
    assert {"cpu", "logical_cores", "python", "numpy", "numba", "load_average_start", "load_average_end"} <= set(
        machine
    )
    for run in bench_run.report["memory"].values():
        assert {"rss_start_mb", "rss_end_mb", "rss_max_mb", "growth_mb", "slope_mb_per_10k_steps"} <= set(run)
        assert run["samples"][0][0] == 0
        assert run["samples"][-1][0] == run["steps"]


def test_table_names_every_benchmark_with_target_and_verdict(bench_run: BenchRun) -> None:
    lines = bench_run.stdout.splitlines()
    header = next(line for line in lines if line.startswith("benchmark"))
    assert header.split() == ["benchmark", "best", "median", "target", "verdict", "note"]
    checks = bench_run.report["checks"]
    assert {row["verdict"] for row in checks} <= VERDICTS
    for row in checks:
        assert any(line.startswith(row["benchmark"]) for line in lines), row["benchmark"]
    # quick sizes are not the targets' sizes: no target is judged on them, except the one-world rate
    judged = {row["benchmark"] for row in checks if row["verdict"] in ("ok", "below target")}
    assert judged <= {"simulator, 1 world of 10 drones"}


def test_summary_rows_judge_a_full_size_report() -> None:
    report = {
        "simulator": [
            {"n_worlds": 1024, "drone_steps_per_s": 6e6, "drone_steps_per_s_median": 5e6, "steps_per_s": 586.0,
             "steps_timed": 390, "repeats": 5},
        ],
        "rk4": {"n_worlds": 1024, "n_drones": 10, "drone_steps_per_s": 8e6, "drone_steps_per_s_median": 7e6},
        "parallel_env": {"steps_per_s": 9e3, "steps_per_s_median": 8e3, "episode_steps": 5963},
        "vec_env": {"n_worlds": 1024, "drone_steps_per_s": 3.5e6, "drone_steps_per_s_median": 3e6, "steps_timed": 200,
                    "repeats": 5},
        "eval": {"episodes": 1000, "episodes_per_s": 40.0, "episodes_per_s_median": 40.0, "seconds": 25.0,
                 "method": "m"},
        "memory": {
            "parallel_env": {"steps": 100_000, "growth_mb": 0.1, "rss_after_warmup_mb": 1.0, "rss_end_mb": 1.1,
                             "rss_max_mb": 1.1, "slope_mb_per_10k_steps": 0.0},
            "simulator": {"steps": 10_000, "n_worlds": 4096, "growth_mb": 5.0, "rss_after_warmup_mb": 1.0,
                          "rss_end_mb": 6.0, "rss_max_mb": 6.0, "slope_mb_per_10k_steps": 5.0},
        },
        "realism": {"n_worlds": 1024, "drone_steps_per_s": 2.9e6, "drone_steps_per_s_median": 2.8e6,
                    "paper_drone_steps_per_s": 5e6, "sea_state_6_over_paper": 0.58, "airframe": "heavy_maritime",
                    "flying_share": 1.0, "parts_us_per_world_step": {"sea": 0.1}, "parts_flying_share": {"sea": 1.0},
                    "touchdown_episodes": {"n_worlds": 256, "contact_share": 0.12, "physical_us_per_world_step": 4.0,
                                           "instant_us_per_world_step": 3.5},
                    "parallel_env": {"steps_per_s": 1.3e4, "steps_per_s_median": 1.2e4, "episode_steps": 6000}},
        "peak_rss_mb": 300.0,
        "sizes": {"pz_max_cycles": None},
    }  # fmt: skip
    verdicts = {row["benchmark"]: row["verdict"] for row in summary_rows(report)}
    assert verdicts["simulator, 1024 worlds"] == "ok"
    assert verdicts["PettingZoo env, paper episode"] == "below target"
    assert verdicts["vector env, 1024 worlds"] == "ok"
    assert verdicts["evaluation, LQR-I, 1000 episodes"] == "below target"
    assert verdicts["memory, 100000 PettingZoo steps"] == "ok"
    assert verdicts["memory, 10000 steps x 4096 worlds"] == "below target"
    assert verdicts["simulator, 1024 worlds of sea_state_6"] == "below target"
    assert verdicts["PettingZoo env, sea_state_6 episode"] == "ok"
    assert verdicts["  sea_state_6 over paper"] == "ok"  # 0.58 >= 0.45
    assert verdicts["  touchdown over whole episodes, 256 worlds"] == "below target"  # 12 % > 10 %
    assert set(TARGETS) == {
        "simulator_1024", "simulator_1_world", "parallel_env", "vec_env", "eval", "memory_parallel_env",
        "memory_simulator", "simulator_sea_state_6", "parallel_env_sea_state_6", "touchdown_share",
        "sea_state_6_over_paper",
    }  # fmt: skip


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["bench", "--worlds", "1,x"], "argument --worlds: expected comma-separated integers >= 1"),
        (["bench", "--worlds", "0"], "argument --worlds: expected comma-separated integers >= 1"),
        (["bench", "--quick", "--frobnicate"], "unrecognized arguments: --frobnicate"),
    ],
)
def test_bad_usage_is_one_line_and_status_2(argv: list[str], message: str) -> None:
    status, stdout, stderr = _cli(argv)
    assert status == 2
    assert stdout == ""
    assert message in stderr
    assert len(stderr.strip().splitlines()) == 1


def test_json_path_that_is_a_directory_is_bad_usage(tmp_path: Path) -> None:
    status, _, stderr = _cli(["bench", "--quick", "--json", str(tmp_path)])
    assert status == 2
    assert "argument --json: expected a file path, got the directory" in stderr

"""The ``swarm-land bench`` suite: every benchmark at the issue's target sizes, judged against its target.

:func:`run_benchmarks` runs the throughput cases of :mod:`benchmarks.cases` (the batched
simulator at several world counts, the bare compiled RK4, the PettingZoo env, the vector env
on all cores and on one, the LQR-I evaluation) and the long memory runs of
:mod:`benchmarks.memory` (PettingZoo and simulator), and returns the report that
``swarm-land bench --json`` writes. :func:`summary_rows` turns it into one row per benchmark
with its :data:`TARGETS` verdict, and :func:`format_table` prints those rows under the
machine's CPU and load average.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from baselines.text import fmt, text_table
from benchmarks.cases import bench_eval, bench_parallel_env, bench_rk4, bench_simulator, bench_vec_env
from benchmarks.memory import memory_parallel_env, memory_simulator
from benchmarks.realism import bench_realism
from benchmarks.timing import machine_info, peak_rss_mb

__all__ = [
    "MEMORY_GROWTH_LIMIT_MB",
    "TARGETS",
    "BenchSizes",
    "Progress",
    "format_table",
    "run_benchmarks",
    "summary_rows",
]

#: Called with a line before each benchmark (e.g. a printer to stderr), or ``None``.
Progress = Callable[[str], None] | None

#: RSS growth after warm-up above which a long run counts as growing, MB. A leak of one
#: 4096-world state array per episode (3.9 MB) or of one info dict per PettingZoo step
#: (about 100 MB over 10^5 steps) is far above it; allocator noise is well below.
MEMORY_GROWTH_LIMIT_MB = 1.0

#: The issue's targets: key -> (threshold, "min" or "max", the size it applies at, text).
TARGETS: dict[str, tuple[float, str, int | None, str]] = {
    "simulator_1024": (5e6, "min", 1024, ">= 5 M drone-steps/s"),
    "simulator_1_world": (2e4, "min", 1, ">= 20 k steps/s"),
    "parallel_env": (1e4, "min", None, ">= 10 k steps/s"),
    "vec_env": (3e6, "min", 1024, ">= 3 M drone-steps/s"),
    "eval": (50.0, "min", 1000, ">= 50 episodes/s (1000 in < 20 s)"),
    "simulator_sea_state_6": (3e6, "min", 1024, ">= 3 M drone-steps/s"),
    "parallel_env_sea_state_6": (1.2e4, "min", None, ">= 12 k steps/s"),
    # issue 17: the contact model's share of the step over whole episodes, and sea_state_6 against paper
    "touchdown_share": (10.0, "max", 256, "<= 10 % of the step"),
    "sea_state_6_over_paper": (0.45, "min", 1024, ">= 0.45x paper"),
    "memory_parallel_env": (MEMORY_GROWTH_LIMIT_MB, "max", 100_000, f"growth <= {MEMORY_GROWTH_LIMIT_MB:g} MB"),
    "memory_simulator": (MEMORY_GROWTH_LIMIT_MB, "max", 10_000, f"growth <= {MEMORY_GROWTH_LIMIT_MB:g} MB"),
}


def _say(progress: Progress, message: str) -> None:
    if progress is not None:
        progress(message)


@dataclass(frozen=True)
class BenchSizes:
    """Sizes of one ``swarm-land bench`` run; the defaults are the issue's target sizes.

    Attributes:
        worlds: world counts of the simulator benchmark.
        repeats: timed repeats of the simulator, RK4, env benchmarks (evaluation: one).
        sim_steps: simulator steps per repeat, ``None`` for :func:`~benchmarks.cases.default_sim_steps`.
        rk4_worlds: worlds of ten drones for the bare RK4.
        pz_max_cycles: PettingZoo episode cap, ``None`` for the whole episode.
        vec_worlds: worlds of the vector env.
        vec_steps: vector env steps per repeat.
        eval_episodes: episodes of the evaluation benchmark.
        mem_pz_steps: PettingZoo steps of the memory run.
        mem_sim_worlds: worlds of the simulator memory run.
        mem_sim_steps: steps of the simulator memory run.
    """

    worlds: tuple[int, ...] = (1, 64, 1024, 4096)
    repeats: int = 5
    sim_steps: int | None = None
    rk4_worlds: int = 1024
    pz_max_cycles: int | None = None
    vec_worlds: int = 1024
    vec_steps: int = 200
    eval_episodes: int = 1000
    mem_pz_steps: int = 100_000
    mem_sim_worlds: int = 4096
    mem_sim_steps: int = 10_000
    realism_worlds: int = 1024
    realism_steps: int = 200

    @classmethod
    def quick(cls, worlds: Sequence[int] | None = None) -> BenchSizes:
        """Small sizes for a CI smoke test (seconds); the figures are not comparable with the targets."""
        return cls(
            worlds=(1, 64) if worlds is None else tuple(worlds),
            repeats=2,
            sim_steps=20,
            rk4_worlds=64,
            pz_max_cycles=200,
            vec_worlds=4,
            vec_steps=20,
            eval_episodes=4,
            mem_pz_steps=500,
            mem_sim_worlds=16,
            mem_sim_steps=200,
            realism_worlds=8,
            realism_steps=10,
        )


def run_benchmarks(
    worlds: Sequence[int] | None = None, *, quick: bool = False, progress: Progress = None
) -> dict[str, Any]:
    """Run every benchmark and return the report that ``swarm-land bench --json`` writes.

    Args:
        worlds: world counts of the simulator benchmark; default 1, 64, 1024, 4096 (quick: 1, 64).
        quick: small sizes for a smoke test.
        progress: called with a line before each benchmark (e.g. a printer to stderr).

    Returns:
        ``{"simulator": [{"n_worlds", "drone_steps_per_s", ...}], "parallel_env_steps_per_s",
        "vec_env_drone_steps_per_s", "eval_episodes_per_s", "peak_rss_mb"}`` plus the details:
        ``simulator_1_world_steps_per_s``, ``compiled_rk4_drone_steps_per_s``,
        ``parallel_env``, ``vec_env``, ``eval``, ``rk4``, ``memory``, ``machine``, ``sizes``,
        ``quick`` and ``checks`` (the table's rows).
    """
    sizes = BenchSizes.quick(worlds) if quick else BenchSizes()
    if worlds is not None and not quick:
        sizes = replace(sizes, worlds=tuple(worlds))
    machine = machine_info()
    machine["load_average_start"] = machine.pop("load_average")
    started = time.perf_counter()

    simulator = []
    for w in sizes.worlds:
        _say(progress, f"simulator: {w} world(s)")
        simulator.append(bench_simulator(w, steps=sizes.sim_steps, repeats=sizes.repeats))
    _say(progress, f"bare compiled RK4: {sizes.rk4_worlds} worlds x 10 drones")
    rk4 = bench_rk4(sizes.rk4_worlds, steps=sizes.sim_steps, repeats=sizes.repeats)
    _say(progress, "PettingZoo env: one paper episode, zero residual")
    pz = bench_parallel_env(repeats=min(sizes.repeats, 3), max_cycles=sizes.pz_max_cycles)
    _say(progress, f"vector env: {sizes.vec_worlds} worlds, random actions")
    vec = bench_vec_env(sizes.vec_worlds, steps=sizes.vec_steps, repeats=sizes.repeats)
    _say(progress, f"vector env: {sizes.vec_worlds} worlds, random actions, one core (parallel=False)")
    vec_one = bench_vec_env(sizes.vec_worlds, steps=sizes.vec_steps, repeats=sizes.repeats, parallel=False)
    _say(progress, f"evaluation: {sizes.eval_episodes} paper episodes of the LQR-I baseline")
    ev = bench_eval(sizes.eval_episodes)
    _say(progress, f"memory: {sizes.mem_pz_steps} PettingZoo steps")
    mem_pz = memory_parallel_env(sizes.mem_pz_steps, sample_every=max(1, sizes.mem_pz_steps // 100))
    _say(progress, f"memory: {sizes.mem_sim_steps} steps of {sizes.mem_sim_worlds} worlds")
    mem_sim = memory_simulator(
        sizes.mem_sim_worlds, sizes.mem_sim_steps, sample_every=max(1, sizes.mem_sim_steps // 100)
    )

    _say(progress, f"realism: {sizes.realism_worlds} worlds of sea_state_6, and each part's cost")
    realism = bench_realism(
        sizes.realism_worlds, steps=sizes.realism_steps, repeats=min(sizes.repeats, 3),
        pz_max_cycles=sizes.pz_max_cycles,
    )  # fmt: skip

    one_world = next((s["steps_per_s"] for s in simulator if s["n_worlds"] == 1), None)
    machine["load_average_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    machine["wall_time_s"] = time.perf_counter() - started
    report: dict[str, Any] = {
        "simulator": simulator,
        "parallel_env_steps_per_s": pz["steps_per_s"],
        "vec_env_drone_steps_per_s": vec.get("drone_steps_per_s"),
        "eval_episodes_per_s": ev["episodes_per_s"],
        "peak_rss_mb": peak_rss_mb(),
        "simulator_1_world_steps_per_s": one_world,
        "compiled_rk4_drone_steps_per_s": rk4["drone_steps_per_s"],
        "rk4": rk4,
        "parallel_env": pz,
        "vec_env": vec,
        "vec_env_one_core": vec_one,
        "vec_env_drone_steps_per_s_one_core": vec_one.get("drone_steps_per_s"),
        "eval": ev,
        "memory": {"parallel_env": mem_pz, "simulator": mem_sim},
        "realism": realism,
        "machine": machine,
        "sizes": asdict(sizes),
        "quick": quick,
    }
    report["checks"] = summary_rows(report)
    return report


# -------------------------------------------------------------------- table
def _si(value: float | None, unit: str) -> str:
    if value is None or not np.isfinite(value):
        return "-"
    for scale, prefix in ((1e6, "M "), (1e3, "k ")):
        if abs(value) >= scale:
            return f"{value / scale:.2f} {prefix}{unit}"
    return f"{value:.1f} {unit}"


def _verdict(key: str, value: float | None, size: int | None) -> tuple[str, str]:
    threshold, sense, at, text = TARGETS[key]
    if value is None or not np.isfinite(value):
        return text, "-"
    if at is not None and size != at:
        return text, "n/a (size)"
    ok = value >= threshold if sense == "min" else value <= threshold
    return text, "ok" if ok else "below target"


def summary_rows(report: dict[str, Any]) -> list[dict[str, Any]]:
    """The table's rows: benchmark, best and median figure, unit, target, verdict and a note.

    The verdict is ``"ok"`` or ``"below target"``; ``"n/a (size)"`` when the run's size is not
    the target's (``--quick``), ``""`` for figures without a target.
    """
    rows: list[dict[str, Any]] = []

    def add(name: str, best: Any, median: Any, unit: str, check: tuple[str, str] = ("", ""), note: str = "") -> None:
        target, verdict = check
        row = {"benchmark": name, "best": best, "median": median, "unit": unit}
        rows.append(row | {"target": target, "verdict": verdict, "note": note})

    for s in report["simulator"]:
        w = s["n_worlds"]
        check = _verdict("simulator_1024", s["drone_steps_per_s"], w) if w == 1024 else ("", "")
        note = f"{s['steps_timed']} steps x {s['repeats']}; {s['steps_per_s']:.0f} world-steps/s"
        name = f"simulator, {w} world{'s' if w > 1 else ''}"
        add(name, s["drone_steps_per_s"], s["drone_steps_per_s_median"], "drone-steps/s", check, note)
        if w == 1:
            check = _verdict("simulator_1_world", s["steps_per_s"], 1)
            add("simulator, 1 world of 10 drones", s["steps_per_s"], s["steps_per_s_median"], "steps/s", check)
    rk4 = report["rk4"]
    name = f"bare compiled RK4, {rk4['n_worlds']} x {rk4['n_drones']} drones"
    check = ("(reference: issue ~6 M)", "")
    add(name, rk4["drone_steps_per_s"], rk4["drone_steps_per_s_median"], "drone-steps/s", check, "no LQR-I, no contact")
    pz = report["parallel_env"]
    check = _verdict("parallel_env", pz["steps_per_s"], None)
    if report["sizes"]["pz_max_cycles"] is not None:
        check = (check[0], "n/a (size)")
    note = f"{pz['episode_steps']} steps, zero residual"
    add("PettingZoo env, paper episode", pz["steps_per_s"], pz["steps_per_s_median"], "steps/s", check, note)
    for key in ("vec_env", "vec_env_one_core"):
        vec = report.get(key)
        if vec is None:
            continue
        name = f"vector env, {vec['n_worlds']} worlds" + (", one core" if key == "vec_env_one_core" else "")
        if "skipped" in vec:
            add(name, None, None, "drone-steps/s", (TARGETS["vec_env"][3], "-"), vec["skipped"])
        else:
            check = _verdict("vec_env", vec["drone_steps_per_s"], vec["n_worlds"])
            note = f"random actions, {vec['steps_timed']} steps x {vec['repeats']}, {vec.get('threads', 1)} thread(s)"
            add(name, vec["drone_steps_per_s"], vec["drone_steps_per_s_median"], "drone-steps/s", check, note)
    ev = report["eval"]
    check = _verdict("eval", ev["episodes_per_s"], ev["episodes"])
    note = f"{ev['seconds']:.1f} s; {ev['method']}"
    add(f"evaluation, LQR-I, {ev['episodes']} episodes", ev["episodes_per_s"], ev["episodes_per_s_median"],
        "episodes/s", check, note)  # fmt: skip
    for key, label in (
        ("parallel_env", "{steps} PettingZoo steps"),
        ("simulator", "{steps} steps x {n_worlds} worlds"),
    ):
        m = report["memory"][key]
        check = _verdict(f"memory_{key}", m["growth_mb"], m["steps"])
        note = (
            f"RSS {m['rss_after_warmup_mb']:.1f} -> {m['rss_end_mb']:.1f} MB after warm-up, "
            f"max {m['rss_max_mb']:.1f}, slope {fmt(m['slope_mb_per_10k_steps'], '+.3f')} MB/10k steps"
        )
        add(f"memory, {label.format(**m)}", m["growth_mb"], None, "MB growth", check, note)
    re = report.get("realism")
    if re is not None:
        check = _verdict("simulator_sea_state_6", re["drone_steps_per_s"], re["n_worlds"])
        note = (f"every realism model on, one core, {re['airframe']} ({re['flying_share']:.0%} flying at the end); "
                f"paper: {_si(re['paper_drone_steps_per_s'], 'drone-steps/s')}, "
                f"ratio {re['sea_state_6_over_paper']:.2f}x")  # fmt: skip
        add(f"simulator, {re['n_worlds']} worlds of sea_state_6", re["drone_steps_per_s"],
            re["drone_steps_per_s_median"], "drone-steps/s", check, note)  # fmt: skip
        check = _verdict("sea_state_6_over_paper", re["sea_state_6_over_paper"], re["n_worlds"])
        add("  sea_state_6 over paper", re["sea_state_6_over_paper"], None, "x", check, "same run, same worlds")
        for part, cost in re["parts_us_per_world_step"].items():
            flying = re["parts_flying_share"][part]
            add(f"  cost of {part}", cost, None, "us/world-step",
                note=f"sea_state_6 minus the part ({flying:.0%} flying without it)")  # fmt: skip
        te = re["touchdown_episodes"]
        note = (f"physical {te['physical_us_per_world_step']:.2f} vs instant {te['instant_us_per_world_step']:.2f}"
                " us/world-step, approach to the end of the dwell")  # fmt: skip
        check = _verdict("touchdown_share", te["contact_share"] * 100, te["n_worlds"])
        add(f"  touchdown over whole episodes, {te['n_worlds']} worlds", te["contact_share"] * 100, None,
            "% of the step", check, note)  # fmt: skip
        pzr = re["parallel_env"]
        check = _verdict("parallel_env_sea_state_6", pzr["steps_per_s"], None)
        if report["sizes"]["pz_max_cycles"] is not None:
            check = (check[0], "n/a (size)")
        add("PettingZoo env, sea_state_6 episode", pzr["steps_per_s"], pzr["steps_per_s_median"], "steps/s", check,
            f"{pzr['episode_steps']} steps, zero residual")  # fmt: skip
    add("peak RSS", report["peak_rss_mb"], None, "MB", note="getrusage ru_maxrss, whole run")
    return rows


def _cell(value: Any, unit: str) -> str:
    if unit == "us/world-step" and value is not None:
        return f"{fmt(value, '+.3f')} us/world-step"
    if unit == "x" and value is not None:
        return f"{fmt(value, '.2f')}x"
    if unit == "% of the step" and value is not None:
        return f"{fmt(value, '.1f')} % of the step"
    if value is None or unit not in ("MB", "MB growth"):
        return _si(value, unit)
    return f"{fmt(value, '+.2f' if unit == 'MB growth' else '.1f')} MB"


def format_table(report: dict[str, Any]) -> str:
    """The report as an aligned text table (:func:`~baselines.text.text_table`), one benchmark a row,
    with the machine and load above it."""
    m = report["machine"]
    load = ", ".join(
        f"{name} {' '.join(f'{x:.2f}' for x in m[key])}"
        for name, key in (("start", "load_average_start"), ("end", "load_average_end"))
        if m.get(key)
    )  # fmt: skip
    head = [
        f"machine: {m['cpu']}, {m['usable_cores']} of {m['logical_cores']} cores usable; python {m['python']}, "
        f"numpy {m['numpy']}, numba {m['numba']}",
        f"load average (1, 5, 15 min): {load}; wall time {m['wall_time_s']:.0f} s"
        + ("; QUICK sizes: figures not comparable with the targets" if report["quick"] else ""),
        "",
    ]
    cols = ("benchmark", "best", "median", "target", "verdict", "note")
    body = [
        (r["benchmark"], _cell(r["best"], r["unit"]), _cell(r["median"], r["unit"]) if r["median"] is not None else "",
         r["target"], r["verdict"], r["note"])
        for r in report["checks"]
    ]  # fmt: skip
    return "\n".join(head) + "\n" + text_table(cols, body)

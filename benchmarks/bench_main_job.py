"""The README's main job from a fresh clone, timed by phase, beside an earlier version's.

The main job is the README's quick start::

    python3 -m venv .venv && .venv/bin/pip install -q -e . && .venv/bin/swarm-land reproduce

For each version (this checkout's ``HEAD`` and ``--previous``, default ``ff8c99f``), each repeat:

* **first clone, cold cache**: ``git clone`` of the repository into a new temporary directory,
  the three commands above with ``XDG_CACHE_HOME`` pointing at a new empty directory (numba's cache
  is empty: every kernel compiles);
* **second clone, same cache**: another fresh clone, in another directory, of the same commit, the
  same commands with the cache the first clone left (a user's second checkout, or a new venv);
* **warm re-run**: ``swarm-land reproduce`` again in the second clone (everything cached).

Each row gives the wall-clock seconds of ``venv``, ``pip install`` and ``reproduce`` and their sum
(the clone itself, about 0.1 s, is not counted), the CPU seconds (user + system) of ``reproduce`` and
of the three, and the 1-minute load average before the row. The machine may be shared: the wall
clock then stretches with the load, the CPU seconds much less. pip's caches are whatever this
machine has (the dependencies are wheels, so nothing is built but the project's editable wheel).
``NUMBA_CACHE_DIR`` is removed from the children's environment.

Usage::

    python benchmarks/bench_main_job.py [--previous ff8c99f|none] [--repeats 2] [--json PATH] [--keep]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from baselines.io import write_json_atomic
from baselines.text import text_table
from benchmarks.timing import cpu_model

REPO = Path(__file__).resolve().parents[1]


def _load() -> float:
    return os.getloadavg()[0]


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _timed(command: list[str], cwd: Path, env: dict[str, str]) -> tuple[float, float]:
    """Wall-clock and CPU seconds (user + system, of the command and every process it waited for)."""
    cpu, start = _children_cpu(), time.perf_counter()
    done = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"bench_main_job: {' '.join(command)} failed in {cwd} ({done.returncode}):\n{done.stderr}")
    return time.perf_counter() - start, _children_cpu() - cpu


def main_job(commit: str, where: Path, cache: Path) -> dict[str, float]:
    """Clone ``commit`` into ``where`` and time the README's three commands with ``XDG_CACHE_HOME=cache``."""
    subprocess.run(["git", "clone", "-q", str(REPO), str(where)], check=True)
    subprocess.run(["git", "-C", str(where), "checkout", "-q", commit], check=True)
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "VIRTUAL_ENV", "PYTHONPATH")}
    env["XDG_CACHE_HOME"] = str(cache)
    load = _load()
    venv, venv_cpu = _timed(["python3", "-m", "venv", ".venv"], where, env)
    pip, pip_cpu = _timed([".venv/bin/pip", "install", "-q", "-e", "."], where, env)
    reproduce, reproduce_cpu = _timed([".venv/bin/swarm-land", "reproduce"], where, env)
    return {
        "load": load, "venv_s": venv, "pip_s": pip, "reproduce_s": reproduce, "total_s": venv + pip + reproduce,
        "reproduce_cpu_s": reproduce_cpu, "total_cpu_s": venv_cpu + pip_cpu + reproduce_cpu,
    }  # fmt: skip


def rerun(where: Path, cache: Path) -> dict[str, float]:
    """``swarm-land reproduce --overwrite`` once more in an installed clone (everything cached)."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "VIRTUAL_ENV", "PYTHONPATH")}
    env["XDG_CACHE_HOME"] = str(cache)
    load = _load()
    reproduce, cpu = _timed([".venv/bin/swarm-land", "reproduce", "--overwrite"], where, env)
    return {"load": load, "reproduce_s": reproduce, "total_s": reproduce, "reproduce_cpu_s": cpu, "total_cpu_s": cpu}


def measure(commit: str, repeats: int, scratch: Path) -> list[dict[str, Any]]:
    """The three rows of each repeat for one commit (see the module doc)."""
    rows: list[dict[str, Any]] = []
    for r in range(repeats):
        cache = scratch / f"{commit}-{r}-cache"
        cache.mkdir()
        first = main_job(commit, scratch / f"{commit}-{r}-first", cache)
        rows.append({"commit": commit, "repeat": r, "case": "first clone, cold cache", **first})
        print(_line(rows[-1]), flush=True)
        second_dir = scratch / f"{commit}-{r}-second"
        second = main_job(commit, second_dir, cache)
        rows.append({"commit": commit, "repeat": r, "case": "second clone, same cache", **second})
        print(_line(rows[-1]), flush=True)
        rows.append({"commit": commit, "repeat": r, "case": "warm re-run", **rerun(second_dir, cache)})
        print(_line(rows[-1]), flush=True)
    return rows


def _cell(row: dict[str, Any], key: str) -> str:
    return f"{row[key]:.1f}" if key in row else "-"


def _line(row: dict[str, Any]) -> str:
    return (
        f"  {row['commit']} #{row['repeat']} {row['case']}: total {row['total_s']:.1f} s, "
        f"{row['total_cpu_s']:.1f} CPU s (load {row['load']:.2f})"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--previous", default="ff8c99f", help="the commit to time beside HEAD ('none': HEAD only)")
    parser.add_argument("--repeats", type=int, default=2, help="repeats of each case (default 2)")
    parser.add_argument("--json", type=Path, help="also write the rows as JSON here")
    parser.add_argument("--keep", action="store_true", help="keep the clones and caches (printed)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats: expected an integer >= 1, got {args.repeats}")
    head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                          check=True).stdout.strip()  # fmt: skip
    scratch = Path(tempfile.mkdtemp(prefix="bench-main-job-"))
    print(f"{cpu_model()}, {os.cpu_count()} logical cores; load average {os.getloadavg()}; scratch {scratch}")
    rows: list[dict[str, Any]] = []
    try:
        for commit in (head,) if args.previous == "none" else (args.previous, head):
            rows += measure(commit, args.repeats, scratch)
    finally:
        if not args.keep:
            shutil.rmtree(scratch, ignore_errors=True)
    header = ("commit", "case", "#", "load", "venv s", "pip s", "reproduce s", "total s", "reproduce CPU s",
              "total CPU s")  # fmt: skip
    table = [
        (r["commit"], r["case"], str(r["repeat"]), f"{r['load']:.2f}", _cell(r, "venv_s"), _cell(r, "pip_s"),
         _cell(r, "reproduce_s"), f"{r['total_s']:.1f}", _cell(r, "reproduce_cpu_s"), _cell(r, "total_cpu_s"))
        for r in rows
    ]  # fmt: skip
    print(text_table(header, table))
    print(f"load average at the end {os.getloadavg()}")
    if args.json is not None:
        write_json_atomic(args.json, {"rows": rows, "cpu": cpu_model(), "head": head, "previous": args.previous})
    return 0


if __name__ == "__main__":
    sys.exit(main())

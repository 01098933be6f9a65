"""``swarm-land robustness``: where a policy holds and where it breaks (:mod:`baselines.robustness`).

Evaluates each ``--policy`` (and, unless ``--no-reference``, both LQR-I laws as reference rows)
on a grid of sea state x ship speed x wind turbulence, on the same held-out episodes in every
cell; writes ``DIR/robustness.json`` and one heat-map figure per metric
(:mod:`baselines.robustness_figures`), and prints each policy's worst cells and the cells where
a policy is less safe than the better LQR-I law. ``--sea-states``, ``--speeds`` and
``--turbulence`` choose a sub-grid (or another grid); ``--sensing`` adds the sensing axis (the drones'
and the deck's sensing presets, ``ideal``, ``rtk``, ``gnss``; ``base``: the base scenario's own). With
a base flying the recovery procedure, the rows carry the recovery report's figures (losses per 1000
recoveries, all recovered within the budget...) and two more heat maps are drawn. ``--ray`` runs the
evaluations as Ray tasks (:mod:`baselines.ray_backend`; the same numbers).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from baselines import robustness as rb
from baselines.ray_address import address_argument
from baselines.runs import EXIT_OK, UsageError, bounded_int, output_dir_argument, scenario_argument, seed_argument
from baselines.text import fmt, text_table
from swarm_env.errors import ConfigError

__all__ = ["HELP", "add_arguments", "format_below_reference", "format_worst", "run"]

HELP = (
    "map where policies hold: sea state x ship speed x turbulence, LQR-I laws as reference rows; "
    "write robustness.json and heat maps, print the worst cells"
)
PROG = "swarm-land robustness"
#: Files the command writes in ``--out``.
FILES = (rb.JSON_FILE, "robustness_safe.png", "robustness_on_slot.png", "robustness_error.png",
         "robustness_energy.png", "robustness_losses.png", "robustness_recovered.png")  # fmt: skip


def _list_of(parse: Callable[[str], Any], expected: str) -> Callable[[str], list[Any]]:
    """An argparse type: values separated by commas, each parsed by ``parse`` (``ValueError`` when bad)."""

    def parse_list(text: str) -> list[Any]:
        items = [t.strip() for t in text.split(",")]
        try:
            if not all(items):
                raise ValueError
            return list(dict.fromkeys(parse(t) for t in items))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, separated by commas; got {text!r}") from None

    return parse_list


def _sea_state(text: str) -> int:
    value = int(text)
    if value not in rb.SEA_STATES:
        raise ValueError(text)
    return value


def _speed(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= rb.MAX_SPEED_MPS:  # NaN fails too
        raise ValueError(text)
    return value


def _turbulence(text: str) -> str:
    if text not in rb.TURBULENCE_LEVELS:
        raise ValueError(text)
    return text


def _sensing(text: str) -> str | None:
    if text == "base":
        return None
    if text not in rb.SENSING_PRESETS:
        raise ValueError(text)
    return text


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``robustness`` options to ``parser``."""
    parser.add_argument(
        "--policy", action="append", default=None, metavar="P",
        help="lqri-paper, lqri-tracking, a trained model directory, pretrained:NAME or an exported FILE.onnx; "
        "repeat for several "
        "(default: the reference rows alone)",
    )  # fmt: skip
    parser.add_argument(
        "--out", type=output_dir_argument, default=Path("runs") / "robustness", metavar="DIR",
        help="output directory, created if missing (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--overwrite", action="store_true",
        help="write into an --out that holds something else, after moving it aside to DIR.replaced-<date-time>",
    )  # fmt: skip
    parser.add_argument(
        "--episodes", type=bounded_int(1, 100_000), default=rb.DEFAULT_EPISODES, metavar="N",
        help="episodes per cell and policy (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--seed", type=seed_argument, default=rb.DEFAULT_SEED, metavar="K",
        help="episode e has seed K + e in every cell (default: %(default)s, held out from training)",
    )  # fmt: skip
    parser.add_argument(
        "--workers", type=bounded_int(1, 1024), default=None, metavar="T",
        help="threads stepping the LQR-I's episodes at once; results do not depend on it (default: the CPUs available)",
    )  # fmt: skip
    parser.add_argument("--no-reference", action="store_true", help="skip the LQR-I reference rows")
    parser.add_argument(
        "--scenario", type=scenario_argument, default=rb.BASE_SCENARIO, metavar="BASE",
        help=f"the preset or scenario file each cell changes (its sea, ship speed and turbulence: its ship and "
        f"wind must be on, as in sea_state_4 and sea_state_6; default: {rb.BASE_SCENARIO})",
    )  # fmt: skip
    parser.add_argument(
        "--sea-states", type=_list_of(_sea_state, "Bales sea states from 3 to 6"), metavar="LIST",
        default=list(rb.SEA_STATES), help="sea states of the grid (default: 3,4,5,6)",
    )  # fmt: skip
    parser.add_argument(
        "--speeds", type=_list_of(_speed, f"ship speeds in [0, {rb.MAX_SPEED_MPS:g}] m/s"), metavar="LIST",
        default=list(rb.SPEEDS_MPS), help="ship speeds of the grid, m/s (default: 0,1,2,3)",
    )  # fmt: skip
    parser.add_argument(
        "--turbulence", type=_list_of(_turbulence, f"turbulence levels among {', '.join(rb.TURBULENCE_LEVELS)}"),
        metavar="LIST", default=list(rb.TURBULENCE),
        help="turbulence levels of the grid (default: light,moderate,severe)",
    )  # fmt: skip
    parser.add_argument(
        "--sensing", type=_list_of(_sensing, f"sensing presets among base, {', '.join(rb.SENSING_PRESETS)}"),
        metavar="LIST", default=[None],
        help="sensing presets of the grid (the drones' and the deck's; base: the base scenario's own; default: base)",
    )  # fmt: skip
    parser.add_argument(
        "--worst", type=bounded_int(1, 10_000), default=5, metavar="K",
        help="worst cells printed and recorded per policy (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--batch-size", type=bounded_int(1, 100_000), default=1000, metavar="W",
        help="worlds simulated together; results do not depend on it (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument("--no-figures", action="store_true", help="write robustness.json only")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar (default: shown on a terminal)")
    parser.add_argument(
        "--ray", action="store_true",
        help="run the evaluations as Ray tasks on a cluster (RAY_ADDRESS, or a local Ray instance); the same numbers "
        "(needs pip install -e '.[ray]')",
    )  # fmt: skip
    parser.add_argument(
        "--ray-address", type=address_argument, default=None, metavar="ADDR",
        help="the Ray cluster to run on, e.g. 10.0.0.5:6379 or ray://host:10001 (implies --ray)",
    )  # fmt: skip


def _wants_ray(args: argparse.Namespace) -> bool:
    return bool(args.ray or args.ray_address)


def _evaluator(args: argparse.Namespace, thresholds: Any, workers: int, progress: bool, total: int) -> rb.Evaluator:
    if _wants_ray(args):
        from baselines.ray_backend import evaluate_on_ray, require_ray

        option = "--ray-address" if args.ray_address else "--ray"
        require_ray(option)  # now, not after the first cells: one line saying how to install it
        if args.workers is not None:
            print(f"{PROG}: note: --workers is for local threads; with {option} every CPU of the cluster runs chunks",
                  file=sys.stderr)  # fmt: skip

        def on_ray(policies: Any, scenarios: Any, episodes: int, seed: int) -> list[Any]:
            return evaluate_on_ray(policies, scenarios, episodes, seed, thresholds=thresholds,
                                   batch_size=args.batch_size, address=args.ray_address, progress=progress,
                                   option=option)  # fmt: skip

        return on_ray
    from tqdm.auto import tqdm

    bar = tqdm(total=total, desc="robustness", unit="cell", disable=not progress, leave=False)

    def step(label: str) -> None:
        bar.set_postfix_str(label, refresh=False)
        bar.update()

    local = rb.local_evaluator(thresholds=thresholds, workers=workers, batch_size=args.batch_size, progress=step)

    def run_local(policies: Any, scenarios: Any, episodes: int, seed: int) -> list[Any]:
        try:
            return local(policies, scenarios, episodes, seed)
        finally:
            bar.close()

    return run_local


def run(args: argparse.Namespace) -> int:
    """Run ``swarm-land robustness`` on the parsed arguments; the exit status."""
    from baselines.io import write_json_atomic
    from baselines.outputs import claim_output_dir
    from baselines.rollout import available_cpus
    from swarm_env.swarm.outcomes import SafetyThresholds
    from swarm_env.swarm.seeding import MAX_SEED
    from training.pretrained import resolve_policy

    if args.seed + args.episodes - 1 > MAX_SEED:
        raise UsageError(
            PROG, f"argument --seed: expected K + episodes - 1 <= 2**63 - 1, got {args.seed} + {args.episodes} - 1"
        )
    specs = list(dict.fromkeys([*(args.policy or []), *(() if args.no_reference else rb.REFERENCE_POLICIES)]))
    if not specs:
        raise UsageError(PROG, "expected at least one --policy with --no-reference, got none")
    cells = rb.make_grid(args.sea_states, args.speeds, args.turbulence, args.sensing)
    try:
        rb.check_base(args.scenario)  # before any work: a base that cannot vary the axes maps nothing
    except ConfigError as exc:
        raise UsageError(PROG, f"argument --scenario: {exc}") from None
    target = claim_output_dir(args.out, "robustness", FILES, overwrite=args.overwrite)
    workers = available_cpus() if args.workers is None else args.workers
    if workers > available_cpus():
        print(f"{PROG}: note: --workers {workers} is more than the {available_cpus()} CPUs available; using "
              f"{available_cpus()}", file=sys.stderr)  # fmt: skip
        workers = available_cpus()
    thresholds = SafetyThresholds()
    progress = not args.no_progress and sys.stderr.isatty()
    policies = []
    for spec in specs:
        try:
            policies.append(resolve_policy(spec))
        except ValueError as exc:
            raise UsageError(PROG, f"argument --policy: {str(exc).removeprefix('policy: ')}") from None
    evaluator = _evaluator(args, thresholds, workers, progress, len(cells) * len(specs))
    backend = "ray" if _wants_ray(args) else "local"
    rmap = rb.run_map(
        policies, cells, args.episodes, args.seed, evaluator=evaluator, thresholds=thresholds, base=args.scenario,
        settings={"backend": backend, "workers": workers if backend == "local" else None,
                  "batch_size": args.batch_size, "worst": args.worst},
    )  # fmt: skip
    print(f"{len(cells)} cells x {len(policies)} policies x {args.episodes} episodes in "
          f"{rmap.settings['wall_time_s']:.1f} s ({backend})\n")  # fmt: skip
    print(format_worst(rmap, args.worst))
    print()
    print(format_below_reference(rmap))
    data = rmap.to_json(args.worst)
    with target as directory:  # written beside --out and swapped in whole (baselines.outputs)
        written = [write_json_atomic(directory / rb.JSON_FILE, data)]
        if not args.no_figures:
            from baselines.robustness_figures import save_robustness_figures

            written += save_robustness_figures(data, directory)
        written = target.commit(written)
    if target.moved_to is not None:
        print(f"{PROG}: --overwrite: moved the earlier contents of {args.out} to {target.moved_to}", file=sys.stderr)
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK


# ----------------------------------------------------------------------- text
def _rate(row: dict[str, Any], key: str) -> str:
    """``0.950 [0.900, 1.000]``: a rate and its 95 % interval (none when every episode is the same one)."""
    ci = row[f"{key}_ci95"]
    return f"{row[key]:.3f}" + ("" if ci is None else f" [{ci[0]:.3f}, {ci[1]:.3f}]")


def _failures(row: dict[str, Any]) -> str:
    return ", ".join(f"{k} {n}" for k, n in row["failures"].items() if n) or "none"


def format_worst(rmap: rb.RobustnessMap, k: int = 5) -> str:
    """Each policy's ``k`` least safe cells: safe rate [95 % interval], on-slot rate, error, energy, failures;
    with the recovery procedure, losses per 1000 recoveries and the share of episodes recovering every drone."""
    s = rmap.settings
    header: tuple[str, ...] = ("policy", "cell", "safe [95 % CI]", "on slot", "error [m]", "energy [J]", "failures")
    rows = [
        [p, r["cell"], _rate(r, "safe_touchdown_rate"), f"{r['on_slot_rate']:.3f}", fmt(r["landing_error_m"], ".3f"),
         fmt(r["impact_energy_j"], ".4f"), _failures(r)]
        + ([fmt(r["recovery_losses_per_1000"], ".1f"), fmt(r["recovery_all_recovered_share"], ".3f")]
           if "recovery_losses_per_1000" in r else [])
        for p in rmap.policies for r in rmap.worst(p, k)
    ]  # fmt: skip
    if any(len(row) > len(header) for row in rows):
        header = (*header, "losses /1000", "all recovered")
        rows = [row + ["-", "-"] * (len(row) == len(header) - 2) for row in rows]
    title = (f"worst cells by safe touchdown rate ({k} per policy; {s['episodes']} episodes x "
             f"{rmap.entries[rmap.policies[0]][rmap.cells[0].name]['n_drone_episodes'] // s['episodes']} drones "
             f"per cell, seeds {s['seeds'][0]}..{s['seeds'][1]}):")  # fmt: skip
    return f"{title}\n{text_table(header, rows)}"


def format_below_reference(rmap: rb.RobustnessMap) -> str:
    """The cells where a policy is less safe than the better LQR-I law, or a line saying there are none."""
    below = rmap.below_reference()
    if below is None:
        return "no LQR-I reference row ran (--no-reference): cells below the reference not computed"
    others = [p for p in rmap.policies if p not in rmap.references]
    if not others:
        return "only reference rows ran: no policy to compare with the better LQR-I law"
    if not below:
        return (f"every policy ({', '.join(others)}) is at least as safe as the better LQR-I law "
                f"({' or '.join(rmap.references)}) in all {len(rmap.cells)} cells")  # fmt: skip
    header = ("policy", "cell", "safe [95 % CI]", "better LQR-I law", "its safe [95 % CI]")
    rows = [
        [b["policy"], b["cell"], _rate(b, "safe_touchdown_rate"), b["reference_policy"],
         _rate(b, "reference_safe_touchdown_rate")]
        for b in below
    ]  # fmt: skip
    counts = ", ".join(f"{p} {sum(b['policy'] == p for b in below)} of {len(rmap.cells)}" for p in others)
    return f"cells where a policy is less safe than the better LQR-I law ({counts}):\n{text_table(header, rows)}"

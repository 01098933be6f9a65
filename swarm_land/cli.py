"""The ``swarm-land`` command line.

Sub-commands are registered in :data:`COMMANDS`, each a :class:`Command` with a help line,
a function that adds its arguments and a function that runs it; adding ``eval``, ``bench``
or ``train`` means adding one entry. Run functions return the exit status; errors become one
line on stderr through :func:`baselines.runs.run_command`: 0 success, 1 a failure while
running (a full disk...), 2 bad usage or bad input, 130 interrupted (Ctrl-C).

Output directories (``--out``) are claimed before any work (:mod:`baselines.outputs`): one
run's outputs per directory, with a manifest; another command's directory is refused unless
``--overwrite`` (which moves it aside).

Usage errors are one line on stderr, naming what was expected and what was given, e.g.::

    swarm-land reproduce: error: argument --scenario: invalid choice: 'atlantis' (choose from 'paper', 'rough_sea')
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import swarm_land
from baselines.runs import (
    AIRFRAME_NAMES,
    EXIT_OK,
    ArgumentParser,
    UsageError,
    bounded_int,
    output_dir_argument,
    run_command,
    scenario_argument,
    seed_argument,
)
from swarm_land import envelope, robustness
from swarm_land.vocabulary import LAWS, ON_SLOT_ERROR_M, SAFE_NORMAL_SPEED_MPS, SAFE_TILT_DEG, SCENARIO_PRESETS

if TYPE_CHECKING:
    from swarm_env.swarm.scenario import ScenarioConfig

if signal.getsignal(signal.SIGINT) is swarm_land.quiet_interrupt:  # imported: main() catches a Ctrl-C from here
    signal.signal(signal.SIGINT, signal.default_int_handler)

__all__ = ["COMMANDS", "MAX_BATCH_SIZE", "MAX_EPISODES", "Command", "UsageError", "build_parser", "main"]

PROG = "swarm-land"
#: The most episodes per scenario ``eval`` takes (ten drone records each are kept in memory).
MAX_EPISODES = 1_000_000
#: The most worlds ``eval`` simulates together.
MAX_BATCH_SIZE = 100_000


@dataclass(frozen=True)
class Command:
    """One sub-command.

    Attributes:
        help: the one-line description shown by ``swarm-land --help``.
        add_arguments: adds the sub-command's arguments to its parser.
        run: runs it on the parsed arguments and returns the exit status.
    """

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


# ------------------------------------------------------------------ reproduce
#: ``--seed``: an integer in [0, 2**63 - 1] (:func:`swarm_env.swarm.seeding.validate_seed`).
_seed = seed_argument


def _add_overwrite_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--overwrite", action="store_true",
        help="write into an --out that holds something else, after moving it aside to DIR.replaced-<date-time>",
    )  # fmt: skip


def _add_reproduce_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--law", choices=LAWS, default="paper", help="LQR-I law (default: %(default)s)")
    parser.add_argument(
        "--scenario", type=scenario_argument, default="paper", metavar="NAME",
        help=f"scenario preset, one of {', '.join(SCENARIO_PRESETS)}, or a scenario file PATH.toml "
        "(default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--seed", type=_seed, default=None, metavar="K",
        help="episode seed, >= 0; the paper scenario draws nothing from it (default: 0)",
    )  # fmt: skip
    parser.add_argument(
        "--out", type=output_dir_argument, default=None, metavar="DIR",
        help="output directory, created if missing (default: runs/reproduce-<scenario>-<law>)",
    )  # fmt: skip
    _add_overwrite_argument(parser)
    parser.add_argument("--no-figures", action="store_true", help="write metrics.json only, no figures")
    from swarm_land.video import add_video_arguments

    add_video_arguments(parser, directory=False)


def _run_reproduce(args: argparse.Namespace) -> int:
    # imported here so that `swarm-land --help` does not pay for numba and matplotlib
    from baselines.figures import FIG6_FILES, FIG7_FILES
    from baselines.io import write_json_atomic
    from baselines.outputs import claim_output_dir
    from baselines.reproduce import format_summary, format_table, metrics_dict, run_reproduction
    from swarm_land.video import video_plan, write_reproduce_video

    label = Path(args.scenario).stem if args.scenario.endswith(".toml") else args.scenario
    out: Path = args.out if args.out is not None else Path("runs") / f"reproduce-{label}-{args.law}"
    target = claim_output_dir(out, "reproduce", ("metrics.json", *FIG6_FILES, *FIG7_FILES), overwrite=args.overwrite)
    from swarm_env.swarm.scenario import make_scenario

    video_request = video_plan(args, f"{PROG} reproduce", directory=False)
    seed = 0 if args.seed is None else args.seed
    config = make_scenario(args.scenario)
    if args.seed is not None and not _uses_seed(config):
        print(f"{PROG} reproduce: note: {config.name} draws nothing from the seed (no perturbation, no random "
              f"model): --seed {seed} gives the run of every other seed", file=sys.stderr)  # fmt: skip
    rep = run_reproduction(config, args.law, seed, progress=sys.stderr.isatty())
    metrics = metrics_dict(rep)
    print(format_table(metrics))
    print(format_summary(metrics))
    with target as staging:  # written beside --out and swapped in whole (baselines.outputs)
        written = [write_json_atomic(staging / "metrics.json", metrics)]
        if not args.no_figures:
            from baselines.figures import fig6, fig7

            written += fig6(rep, staging) + fig7(rep, staging)
        written = target.commit(written)
    _note_moved(f"{PROG} reproduce", out, target.moved_to)
    if video_request is not None:
        written += write_reproduce_video(video_request, args.scenario, args.law, seed)
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK


def _uses_seed(config: ScenarioConfig) -> bool:
    """Whether an episode of the scenario ``config`` depends on its seed.

    It does when it draws initial perturbations, deck phases or amplitudes or domain randomisation,
    or runs a model with random parts (sea, ship, wind, sensing, links); ``paper`` does none of these.
    """
    r = config.randomisation
    drawn = bool(r.position_std or r.velocity_std or r.attitude_std_deg) or r.domain
    deck = config.deck.randomise_phases or tuple(config.deck.amplitude_scale_range) != (1.0, 1.0)
    models = (config.sea, config.ship, config.wind, config.sensors, config.deck_sensing, config.link)
    return bool(drawn or deck or any(model.enabled for model in models))


def _note_moved(prog: str, out: Path, moved_to: Path | None) -> None:
    if moved_to is not None:
        print(f"{prog}: --overwrite: moved the earlier contents of {out} to {moved_to}", file=sys.stderr)


# ----------------------------------------------------------------------- eval
def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {value}")
    return value


def _cpus() -> int:
    """The CPUs this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return os.cpu_count() or 1  # pragma: no cover - not Linux


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def _flown(scenario: str, airframe: str | None) -> ScenarioConfig | str:
    """The scenario ``scenario`` names, flown by ``airframe`` when given (``--airframe``)."""
    if airframe is None:
        return scenario
    from swarm_env.swarm.airframes import apply_airframe
    from swarm_env.swarm.scenario import make_scenario

    return apply_airframe(make_scenario(scenario), airframe)


def _add_eval_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--policy", action="append", default=None, metavar="P",
        help="lqri-paper, lqri-tracking, a trained model directory, pretrained:NAME or an exported FILE.onnx; "
        "repeat to compare "
        "(default: lqri-paper)",
    )  # fmt: skip
    parser.add_argument(
        "--scenario", action="append", type=scenario_argument, default=None, metavar="S",
        help=f"scenario preset, one of {', '.join(SCENARIO_PRESETS)}, or a scenario file PATH.toml; "
        "repeat for several (default: paper)",
    )  # fmt: skip
    parser.add_argument(
        "--airframe", choices=AIRFRAME_NAMES, default=None, metavar="NAME",
        help=f"fly every scenario with this airframe, one of {', '.join(AIRFRAME_NAMES)} "
        "(default: the scenario's, paper_quad in every preset)",
    )  # fmt: skip
    parser.add_argument(
        "--episodes", type=bounded_int(1, MAX_EPISODES), default=100, metavar="N",
        help=f"episodes per scenario, 1 to {MAX_EPISODES:,} (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--seed", type=_seed, default=0, metavar="K", help="episode e has seed K + e, K >= 0 (default: %(default)s)"
    )
    parser.add_argument(
        "--out", type=output_dir_argument, default=Path("runs") / "eval", metavar="DIR",
        help="output directory, created if missing (default: %(default)s)",
    )  # fmt: skip
    _add_overwrite_argument(parser)
    parser.add_argument(
        "--safe-normal-speed", type=_positive_float, default=SAFE_NORMAL_SPEED_MPS, metavar="V",
        help="largest safe touchdown speed along the deck normal, m/s (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--safe-tilt-deg", type=_positive_float, default=SAFE_TILT_DEG, metavar="DEG",
        help="largest safe tilt at touchdown, deg (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--on-slot-error", type=_positive_float, default=ON_SLOT_ERROR_M, metavar="M",
        help="largest landing error counted as on the slot, m (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--batch-size", type=bounded_int(1, MAX_BATCH_SIZE), default=1000, metavar="W",
        help="worlds simulated together; results do not depend on it (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument(
        "--workers", type=_positive_int, default=None, metavar="T",
        help="threads stepping LQR-I batches at once, at most the CPUs available; results do not depend on it "
        "(default: the CPUs available)",
    )  # fmt: skip
    parser.add_argument("--no-progress", action="store_true", help="no progress bar (default: shown on a terminal)")
    parser.add_argument("--no-figures", action="store_true", help="write summary.json and episodes.csv only")
    from swarm_land.video import add_video_arguments

    add_video_arguments(parser, directory=True)
    from swarm_land import ray_eval

    ray_eval.add_arguments(parser)


def _run_eval(args: argparse.Namespace) -> int:
    from baselines.evaluate import evaluate
    from baselines.outputs import claim_output_dir
    from baselines.report import EVAL_FILES, format_comparison, label_results, write_outputs
    from swarm_env.swarm.outcomes import SafetyThresholds
    from swarm_env.swarm.seeding import MAX_SEED
    from swarm_land.video import video_plan, write_eval_videos
    from training.pretrained import resolve_policy

    prog = f"{PROG} eval"
    if args.seed + args.episodes - 1 > MAX_SEED:
        raise UsageError(
            prog, f"argument --seed: expected K + episodes - 1 <= 2**63 - 1, got {args.seed} + {args.episodes} - 1"
        )
    target = claim_output_dir(args.out, "eval", EVAL_FILES, overwrite=args.overwrite)
    video_request = video_plan(args, prog, directory=True)
    workers = args.workers
    if workers is not None and workers > _cpus():
        print(f"{prog}: note: --workers {workers} is more than the {_cpus()} CPUs available; using {_cpus()}",
              file=sys.stderr)  # fmt: skip
        workers = _cpus()
    specs = list(dict.fromkeys(args.policy or ["lqri-paper"]))
    scenarios = list(dict.fromkeys(args.scenario or ["paper"]))
    policies = []
    for spec in specs:
        try:
            policies.append(resolve_policy(spec))
        except ValueError as exc:
            raise UsageError(prog, f"argument --policy: {str(exc).removeprefix('policy: ')}") from None
    thresholds = SafetyThresholds(
        safe_normal_speed_mps=args.safe_normal_speed,
        safe_tilt_deg=args.safe_tilt_deg,
        on_slot_error_m=args.on_slot_error,
    )
    progress = not args.no_progress and sys.stderr.isatty()
    from swarm_land import ray_eval

    if ray_eval.wanted(args):  # on a Ray cluster: the same results
        results = ray_eval.evaluate(args, policies, scenarios, thresholds, progress, prog)
    else:
        results = [
            evaluate(
                policy, _flown(scenario, args.airframe), args.episodes, args.seed,
                thresholds=thresholds, batch_size=args.batch_size, workers=workers, progress=progress,
            )
            for scenario in scenarios
            for policy in policies
        ]  # fmt: skip
    results = label_results(results, [scenario for scenario in scenarios for _ in policies])  # unique labels
    print(format_comparison(results))
    for result in results:
        if result.summary["distinct_episodes"] == 1 and result.episodes > 1:
            print(
                f"{prog}: note: {result.scenario} has no randomisation: its {result.episodes} episodes are one "
                f"episode under {result.policy} (distinct_episodes: 1 in summary.json; no intervals)",
                file=sys.stderr,
            )
    written = write_outputs(target, results, figures=not args.no_figures)
    _note_moved(prog, args.out, target.moved_to)
    if video_request is not None:
        written += write_eval_videos(video_request, policies, scenarios, args.seed)
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK


def _add_bench_arguments(parser: argparse.ArgumentParser) -> None:
    from benchmarks.cli import add_arguments

    add_arguments(parser)


def _run_bench(args: argparse.Namespace) -> int:
    from benchmarks.cli import run

    return run(args)


def _add_train_arguments(parser: argparse.ArgumentParser) -> None:
    from training.train_residual import add_arguments

    add_arguments(parser)


def _run_train(args: argparse.Namespace) -> int:
    from training.train_residual import run_from_args

    return run_from_args(args)


def _add_sweep_arguments(parser: argparse.ArgumentParser) -> None:
    from swarm_land.sweep import add_arguments

    add_arguments(parser)


def _run_sweep(args: argparse.Namespace) -> int:
    from swarm_land.sweep import run

    return run(args)


def _add_export_arguments(parser: argparse.ArgumentParser) -> None:
    from swarm_land.export import add_arguments

    add_arguments(parser)


def _run_export(args: argparse.Namespace) -> int:
    from swarm_land.export import run

    return run(args)


#: The sub-commands, by name.
COMMANDS: dict[str, Command] = {
    "reproduce": Command(
        help="run one episode of a scenario (default: the paper's section 5) with the LQR-I; print the per-drone "
        "table, write metrics.json and Fig. 6/7",
        add_arguments=_add_reproduce_arguments,
        run=_run_reproduce,
    ),
    "eval": Command(
        help="evaluate policies over seeded episodes in the batched simulator; write summary.json, episodes.csv, plots",
        add_arguments=_add_eval_arguments,
        run=_run_eval,
    ),
    "bench": Command(
        help="time the simulator, the envs and evaluation, check memory; print the figures against their targets",
        add_arguments=_add_bench_arguments,
        run=_run_bench,
    ),
    "train": Command(
        help="train a Stable-Baselines3 residual agent on the batched vector env (PPO or SAC)",
        add_arguments=_add_train_arguments,
        run=_run_train,
    ),
    "sweep": Command(
        help="sweep training hyper-parameters and seeds on Ray Tune (ASHA early stopping); write sweep.csv, sweep.png",
        add_arguments=_add_sweep_arguments,
        run=_run_sweep,
    ),
    "export": Command(
        help="export a trained policy to ONNX (normalisation inside; raw observations in, actions out) for flight code",
        add_arguments=_add_export_arguments,
        run=_run_export,
    ),
    "robustness": Command(help=robustness.HELP, add_arguments=robustness.add_arguments, run=robustness.run),
    "envelope": Command(help=envelope.HELP, add_arguments=envelope.add_arguments, run=envelope.run),
}


def build_parser(commands: dict[str, Command] | None = None, *, only: str | None = None) -> argparse.ArgumentParser:
    """The ``swarm-land`` parser with one sub-parser per entry of ``commands`` (default :data:`COMMANDS`).

    Args:
        commands: the sub-commands.
        only: add the arguments of this sub-command alone (the one the command line names; the
            others keep their help line): adding some commands' arguments imports their modules.
    """
    commands = COMMANDS if commands is None else commands
    parser = ArgumentParser(
        prog=PROG, description="Swarm landing on a moving deck: the paper's LQR-I baseline and tools."
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=ArgumentParser)
    for name, command in commands.items():
        command_parser = sub.add_parser(name, help=command.help, description=command.help)
        if only is None or name == only:
            command.add_arguments(command_parser)
        command_parser.set_defaults(_run=command.run)
    return parser


def _named_command(argv: Sequence[str]) -> str | None:
    """The sub-command ``argv`` names: its first word that is not an option (``swarm-land`` takes none but -h)."""
    return next((word for word in argv if not word.startswith("-")), None)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``swarm-land`` with ``argv`` (default ``sys.argv[1:]``) and return the exit status.

    ``--help`` prints help and returns 0; bad usage or bad input prints one line on stderr and
    returns 2; an error while running (a full disk...) prints one line and returns 1; Ctrl-C
    prints one line and returns 130 (:func:`baselines.runs.run_command`).
    """

    words = list(sys.argv[1:] if argv is None else argv)
    named = _named_command(words)
    only = named if named in COMMANDS else None

    def parse() -> int:
        args = build_parser(only=only).parse_args(words)
        if args.command is None:
            raise UsageError(PROG, f"expected a command, one of {', '.join(COMMANDS)}; got none (see {PROG} --help)")
        from swarm_env._cache import announce_compilation

        announce_compilation(lambda note: print(f"{PROG}: {note}", file=sys.stderr))
        return run_command(f"{PROG} {args.command}", lambda: args._run(args))

    # the command's name prefixes every message, a Ctrl-C while its arguments load their modules included
    return run_command(PROG if only is None else f"{PROG} {only}", parse)


if __name__ == "__main__":
    sys.exit(main())

"""The ``swarm-land`` command line.

Sub-commands are registered in :data:`COMMANDS`, each a :class:`Command` with a help line,
a function that adds its arguments and a function that runs it; adding ``eval``, ``bench``
or ``train`` means adding one entry. Run functions return the exit status: 0 success,
1 a failure while running (an unwritable output directory...), 2 bad usage.

Usage errors are one line on stderr, naming what was expected and what was given, e.g.::

    swarm-land reproduce: error: argument --scenario: invalid choice: 'atlantis' (choose from 'paper', 'rough_sea')
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

from swarm_env.errors import ConfigError
from swarm_env.swarm.lqri import LAWS
from swarm_env.swarm.scenario import scenario_names

__all__ = ["COMMANDS", "Command", "build_parser", "main"]

PROG = "swarm-land"
EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """Bad command-line input; the message is printed as one line and the exit status is 2."""

    def __init__(self, prog: str, message: str) -> None:
        super().__init__(f"{prog}: error: {message}")


class _Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors raise :class:`UsageError` instead of printing usage and exiting."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(self.prog, message)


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
def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {value}")
    return value


def _add_reproduce_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--law", choices=LAWS, default="paper", help="LQR-I law (default: %(default)s)")
    parser.add_argument(
        "--scenario", choices=scenario_names(), default="paper", metavar="NAME",
        help=f"scenario preset, one of {', '.join(scenario_names())} (default: %(default)s)",
    )  # fmt: skip
    parser.add_argument("--seed", type=_seed, default=0, metavar="K", help="episode seed, >= 0 (default: %(default)s)")
    parser.add_argument(
        "--out", type=Path, default=None, metavar="DIR",
        help="output directory, created if missing (default: runs/reproduce-<scenario>-<law>)",
    )  # fmt: skip
    parser.add_argument("--no-figures", action="store_true", help="write metrics.json only, no figures")


def _run_reproduce(args: argparse.Namespace) -> int:
    # imported here so that `swarm-land --help` does not pay for numba and matplotlib
    from baselines.io import write_json_atomic
    from baselines.reproduce import format_summary, format_table, metrics_dict, run_reproduction

    out: Path = args.out if args.out is not None else Path("runs") / f"reproduce-{args.scenario}-{args.law}"
    if out.exists() and not out.is_dir():
        raise UsageError(f"{PROG} reproduce", f"argument --out: expected a directory, got the file {str(out)!r}")
    rep = run_reproduction(args.scenario, args.law, args.seed, progress=sys.stderr.isatty())
    metrics = metrics_dict(rep)
    print(format_table(metrics))
    print(format_summary(metrics))
    out.mkdir(parents=True, exist_ok=True)
    written = [write_json_atomic(out / "metrics.json", metrics)]
    if not args.no_figures:
        from baselines.figures import fig6, fig7

        written += fig6(rep, out) + fig7(rep, out)
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK


#: The sub-commands, by name.
COMMANDS: dict[str, Command] = {
    "reproduce": Command(
        help="run the paper's section 5 scenario once; print the per-drone table, write metrics.json and Fig. 6/7",
        add_arguments=_add_reproduce_arguments,
        run=_run_reproduce,
    ),
}


def build_parser(commands: dict[str, Command] | None = None) -> argparse.ArgumentParser:
    """The ``swarm-land`` parser with one sub-parser per entry of ``commands`` (default :data:`COMMANDS`)."""
    commands = COMMANDS if commands is None else commands
    parser = _Parser(prog=PROG, description="Swarm landing on a moving deck: the paper's LQR-I baseline and tools.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, command in commands.items():
        command_parser = sub.add_parser(name, help=command.help, description=command.help)
        command.add_arguments(command_parser)
        command_parser.set_defaults(_run=command.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``swarm-land`` with ``argv`` (default ``sys.argv[1:]``) and return the exit status.

    ``--help`` prints help and returns 0; bad usage prints one line on stderr and returns 2;
    an error while running (an unwritable directory...) prints one line and returns 1.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if args.command is None:
            raise UsageError(PROG, f"expected a command, one of {', '.join(COMMANDS)}; got none (see {PROG} --help)")
        return int(args._run(args))
    except SystemExit as exc:  # --help exits through argparse
        if exc.code is None or isinstance(exc.code, int):
            return exc.code or EXIT_OK
        print(exc.code, file=sys.stderr)
        return EXIT_FAILURE
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return EXIT_USAGE
    except ConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())

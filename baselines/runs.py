"""What every command of the project shares: usage errors, exit statuses, argument types, one error handler.

:func:`run_command` runs a command's body and turns what it raises into one line on stderr
and an exit status, so that ``swarm-land train`` and ``python -m training.train_residual``
(and every other command) answer the same input with the same line and the same status:

====  ==========================================================================================
0     success (also ``--help``, and a resumed run that has nothing left to do)
1     a failure while running that is not the input's fault: an ``OSError`` (a full disk...)
2     bad usage or bad input: a :class:`UsageError`, or a :class:`~swarm_env.errors.ConfigError`
      (a bad value, an unreadable model directory, an output directory that is not ours)
130   interrupted (Ctrl-C): ``prog: interrupted``, or the :class:`Interrupted` message (how to resume)
====  ==========================================================================================

Anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NoReturn

from swarm_env.errors import ConfigError

#: The airframe presets (``swarm_env.physics.airframe.AIRFRAMES``; a test checks they agree), named
#: here so that parsing a command line (``--airframe``) does not import the physics.
AIRFRAME_NAMES = ("heavy_maritime", "paper_quad")

__all__ = [
    "AIRFRAME_NAMES",
    "EXIT_FAILURE",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_USAGE",
    "ArgumentParser",
    "Interrupted",
    "UsageError",
    "bounded_float",
    "bounded_int",
    "output_dir_argument",
    "run_command",
    "seed_argument",
]

EXIT_OK, EXIT_FAILURE, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


class UsageError(Exception):
    """Bad command-line input; the message is printed as one line and the exit status is 2."""

    def __init__(self, prog: str, message: str) -> None:
        super().__init__(f"{prog}: error: {message}")


class Interrupted(KeyboardInterrupt):
    """A Ctrl-C that has something to say (where the run stopped, how to resume it); exit status 130."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


class ArgumentParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors raise :class:`UsageError` instead of printing usage and exiting."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(self.prog, message)


def _one_line(text: object) -> str:
    return " ".join(str(text).split("\n"))


def run_command(prog: str, body: Callable[[], int]) -> int:
    """Run ``body`` and return its exit status; errors become one line on stderr (see the module doc).

    Args:
        prog: the command's name, the prefix of its messages (``"swarm-land train"``).
        body: parses the arguments and runs the command, returning its exit status.
    """
    try:
        return int(body())
    except SystemExit as exc:  # --help exits through argparse
        if exc.code is None or isinstance(exc.code, int):
            return exc.code or EXIT_OK
        print(_one_line(exc.code), file=sys.stderr)
        return EXIT_FAILURE
    except UsageError as exc:
        print(_one_line(exc), file=sys.stderr)
        return EXIT_USAGE
    except ConfigError as exc:
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except Interrupted as exc:
        print(f"{prog}: {_one_line(exc.message)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OSError as exc:
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_FAILURE


# ------------------------------------------------------------ argument types
def bounded_int(low: int, high: int) -> Callable[[str], int]:
    """An argparse type: an integer in ``[low, high]``; the error gives the range."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer in [{low}, {high:,}], got {text!r}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"expected an integer in [{low}, {high:,}], got {value}")
        return value

    return parse


def bounded_float(low: float, high: float, *, include_low: bool = True) -> Callable[[str], float]:
    """An argparse type: a number in ``[low, high]`` (``(low, high]`` without ``include_low``)."""
    interval = f"{'[' if include_low else '('}{low:g}, {high:g}]"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number in {interval}, got {text!r}") from None
        if not (low <= value <= high if include_low else low < value <= high):
            raise argparse.ArgumentTypeError(f"expected a number in {interval}, got {text!r}")
        return value

    return parse


def seed_argument(text: str) -> int:
    """An argparse type: a seed, an integer in ``[0, 2**63 - 1]`` (:func:`~swarm_env.swarm.seeding.validate_seed`)."""
    from swarm_env.swarm.seeding import validate_seed

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer in [0, 2**63 - 1], got {text!r}") from None
    try:
        return validate_seed(value)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("seed: ")) from None


def output_dir_argument(text: str) -> Path:
    """An argparse type: a directory to write into (missing is fine); not empty, not an existing file."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a directory path, got {text!r}")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"expected a directory, got the file {text!r}")
    return path


def scenario_argument(text: str) -> str:
    """``--scenario``: a preset name, or the path of a scenario file (``*.toml``), checked now.

    Raises:
        argparse.ArgumentTypeError: naming the presets, or what is wrong with the file.
    """
    from swarm_env.swarm.scenario import make_scenario, scenario_names

    if text in scenario_names():
        return text
    if not text.endswith(".toml"):
        raise argparse.ArgumentTypeError(
            f"expected a preset, one of {', '.join(scenario_names())}, or a scenario file (*.toml); got {text!r}"
        )
    try:
        make_scenario(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text

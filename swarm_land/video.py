"""The ``--video`` options of ``swarm-land reproduce`` and ``swarm-land eval`` (:mod:`baselines.video`).

* ``reproduce --video PATH``: the run's episode as ``PATH`` (``.mp4`` or ``.gif``); an existing
  file is refused unless ``--overwrite``, which moves it aside to ``PATH.replaced-<date-time>``.
* ``eval --video DIR``: the first episode (seed ``--seed``) of each policy and scenario as
  ``DIR/<policy>-<scenario>.<format>`` (``--video-format``, default mp4), a directory claimed like
  ``--out`` (a manifest; another command's directory is refused unless ``--overwrite``).

``--video-speed X`` plays X simulated seconds per second (default 1, real time) and
``--video-fps N`` sets the frame rate (default 25). Everything is checked before the simulation
starts (an MP4 without imageio says how to install it); the episode is re-run with a recorder
after the command's own work, so the outputs without ``--video`` are the same as ever. The
scenarios the videos show are read with the plan, before any work: a scenario file inside a
directory that ``--overwrite`` moves aside when the run is committed is read before it moves.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from baselines.runs import UsageError, bounded_float, output_dir_argument
from swarm_env.errors import ConfigError

if TYPE_CHECKING:  # the video machinery (numba, matplotlib) is imported when a video is asked for
    from baselines.outputs import OutputDir
    from baselines.policies import Policy
    from swarm_env.swarm.scenario import ScenarioConfig

__all__ = ["VideoPlan", "add_video_arguments", "video_plan", "write_eval_videos", "write_reproduce_video"]

#: ``baselines.video.VIDEO_FORMATS``' formats and ``DEFAULT_FPS``, here so that ``--help`` imports neither.
VIDEO_FORMAT_NAMES = ("gif", "mp4")
DEFAULT_FPS = 25.0
_MAX_FPS = 100.0
_MAX_SPEED = 1000.0


def _file_argument(text: str) -> Path:
    """``reproduce --video``: a file path, not empty."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a file path such as run.mp4, got {text!r}")
    return Path(text)


def add_video_arguments(parser: argparse.ArgumentParser, *, directory: bool) -> None:
    """Add ``--video`` (a file, or with ``directory`` a directory and ``--video-format``),
    ``--video-speed`` and ``--video-fps``."""
    if directory:
        parser.add_argument(
            "--video", type=output_dir_argument, default=None, metavar="DIR",
            help="also write a video of the first episode of each policy and scenario into DIR "
            "(DIR/<policy>-<scenario>.mp4; not --out itself)",
        )  # fmt: skip
        parser.add_argument(
            "--video-format", choices=VIDEO_FORMAT_NAMES, default=None,
            help="format of the --video files (default: mp4; gif needs no extra)",
        )  # fmt: skip
    else:
        parser.add_argument(
            "--video", type=_file_argument, default=None, metavar="PATH",
            help="also write a 3-D video of the episode to PATH, .mp4 (pip install -e '.[video]') or .gif",
        )  # fmt: skip
    parser.add_argument(
        "--video-speed", type=bounded_float(0.0, _MAX_SPEED, include_low=False), default=None, metavar="X",
        help="simulated seconds per second of --video (default: 1, real time; 4: four times real time)",
    )  # fmt: skip
    parser.add_argument(
        "--video-fps", type=bounded_float(0.0, _MAX_FPS, include_low=False), default=None, metavar="N",
        help=f"frames per second of --video (default: {DEFAULT_FPS:g})",
    )  # fmt: skip


@dataclass
class VideoPlan:
    """What ``--video`` asks for, checked before any work.

    Attributes:
        path: the video file (reproduce) or directory (eval).
        fmt: ``"mp4"`` or ``"gif"``.
        fps: frames per second.
        speed: simulated seconds per second of video.
        overwrite: move an existing file aside (reproduce).
        claim: the claimed directory (eval).
        progress: progress bars while drawing.
        scenarios: the scenarios the videos show, by the name the command line gave (a preset or a
            file), read when the plan was made and flown by ``--airframe`` when given.
    """

    path: Path
    fmt: str
    fps: float
    speed: float
    overwrite: bool = False
    claim: OutputDir | None = None
    progress: bool = False
    scenarios: dict[str, ScenarioConfig] = field(default_factory=dict)

    def scenario(self, name: str) -> ScenarioConfig | str:
        """The :class:`~swarm_env.swarm.scenario.ScenarioConfig` read for ``name`` (``name`` itself if none was)."""
        return self.scenarios.get(name, name)


def _read_scenarios(names: Sequence[str], airframe: str | None) -> dict[str, ScenarioConfig]:
    """The scenarios ``names`` give, read now (the files may be moved aside before the videos are drawn)."""
    from swarm_env.swarm.scenario import make_scenario

    read: dict[str, ScenarioConfig] = {}
    for name in names:
        config = make_scenario(name)
        if airframe is not None:  # the video shows what the command evaluated
            from swarm_env.swarm.airframes import apply_airframe

            config = apply_airframe(config, airframe)
        read[name] = config
    return read


def video_plan(args: argparse.Namespace, prog: str, *, directory: bool) -> VideoPlan | None:
    """The checked ``--video`` request of parsed arguments, or ``None`` without ``--video``.

    Raises:
        UsageError: a ``--video-*`` option without ``--video``, or ``eval --video`` equal to ``--out``.
        ConfigError: a bad suffix, a directory where the file should be (or the reverse), a file
            that exists without ``--overwrite``, an unwritable place, or an MP4 without imageio.
    """
    from baselines.outputs import claim_output_dir, ensure_writable
    from baselines.video import require_video_format, video_format

    extras = {"--video-speed": args.video_speed, "--video-fps": args.video_fps}
    if directory:
        extras["--video-format"] = args.video_format
    if args.video is None:
        given = [name for name, value in extras.items() if value is not None]
        if given:
            raise UsageError(prog, f"argument {given[0]}: expected --video too, got {given[0]} alone")
        return None
    path: Path = args.video
    speed = 1.0 if args.video_speed is None else float(args.video_speed)
    fps = DEFAULT_FPS if args.video_fps is None else float(args.video_fps)
    progress = sys.stderr.isatty() and not getattr(args, "no_progress", False)
    if directory:
        fmt = args.video_format or "mp4"
        if path.resolve() == Path(args.out).resolve():
            raise UsageError(prog, f"argument --video: expected a directory other than --out, got {str(path)!r} "
                             f"(e.g. {Path(args.out) / 'videos'})")  # fmt: skip
        require_video_format(fmt)
        claim = claim_output_dir(path, "video", (), overwrite=args.overwrite, option="--video")
        scenarios = _read_scenarios(list(dict.fromkeys(args.scenario or ["paper"])), getattr(args, "airframe", None))
        return VideoPlan(path, fmt, fps, speed, claim=claim, progress=progress, scenarios=scenarios)
    fmt = video_format(path)
    require_video_format(fmt)
    if path.is_dir():
        raise ConfigError(f"argument --video: expected a file path, got the directory {str(path)!r}")
    if path.exists() and not args.overwrite:
        raise ConfigError(
            f"argument --video: {path} exists; choose another path, or pass --overwrite to move it aside "
            f"to {path.name}.replaced-<date-time>"
        )
    ensure_writable(path.parent, "--video")
    scenarios = _read_scenarios([args.scenario], getattr(args, "airframe", None))
    return VideoPlan(path, fmt, fps, speed, overwrite=bool(args.overwrite), progress=progress, scenarios=scenarios)


def write_reproduce_video(plan: VideoPlan, scenario: str, law: str, seed: int) -> list[Path]:
    """Re-run the reproduced episode (the LQR-I ``law`` on ``scenario``, ``seed``) and write its video."""
    from baselines.outputs import move_aside
    from baselines.policies import LQRIPolicy
    from baselines.video import record_episode, write_video

    frames = record_episode(LQRIPolicy(law), plan.scenario(scenario), seed, fps=plan.fps, speed=plan.speed)
    if plan.path.exists():
        moved = move_aside(plan.path, "--video")
        print(f"swarm-land reproduce: --overwrite: moved the earlier {plan.path} to {moved}", file=sys.stderr)
    plan.path.parent.mkdir(parents=True, exist_ok=True)
    return [write_video(frames, plan.path, progress=plan.progress)]


def _file_stem(name: str) -> str:
    """A file-name-safe form of a policy name (``pretrained:paper`` -> ``pretrained_paper``)."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "policy"


def write_eval_videos(plan: VideoPlan, policies: Sequence[Policy], scenarios: Sequence[str], seed: int) -> list[Path]:
    """The first episode (seed ``seed``) of each policy and scenario, as ``DIR/<policy>-<scenario>.<format>``."""
    from baselines.video import record_episode, write_video

    if plan.claim is None:
        raise ValueError("write_eval_videos: expected the plan of an eval --video directory, got a file's")
    written: list[Path] = []
    with plan.claim as directory:  # written beside DIR and swapped in whole (baselines.outputs)
        for scenario in scenarios:
            for policy in policies:
                frames = record_episode(policy, plan.scenario(scenario), seed, fps=plan.fps, speed=plan.speed)
                stem = f"{_file_stem(policy.name)}-{_file_stem(frames.scenario.name)}"
                target = directory / f"{stem}.{plan.fmt}"
                k = 2
                while target in written:  # two policies (or scenario files) with the same safe name
                    target = directory / f"{stem}-{k}.{plan.fmt}"
                    k += 1
                written.append(write_video(frames, target, progress=plan.progress))
        return plan.claim.commit(written)

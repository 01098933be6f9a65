"""Videos (``baselines.video``, ``--video``) and the env's render: frames, files, options, known answers."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import swarm_env
from baselines.outputs import MANIFEST
from baselines.policies import LQRIPolicy
from baselines.reproduce import run_reproduction
from baselines.video import DEFAULT_FPS, VIDEO_FORMATS, record_episode, require_video_format, write_video
from swarm_env.errors import ConfigError
from swarm_env.physics.deck import N_POSE, heading_trig
from swarm_env.rl.render import SwarmRenderer, deck_corners
from swarm_env.swarm.scenario import make_scenario
from swarm_env.swarm.simulator import SwarmSimulator
from swarm_land import video as cli_video
from swarm_land.cli import main

SHORT = make_scenario("paper", max_time=2.0)  # 200 control steps, truncated


def _main(argv: list[str]) -> tuple[int, str]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = main(argv)
    return status, out.getvalue()


# --------------------------------------------------------------- the frames
def test_frames_are_sampled_at_the_video_times() -> None:
    frames = record_episode(LQRIPolicy("paper"), SHORT, 0, fps=10, speed=1.0)
    assert frames.n_frames == 21  # t = 0, 0.1, ..., 2.0 s
    np.testing.assert_allclose(frames.time, np.arange(21) * 0.1, atol=1e-12)
    assert frames.positions.shape == (21, 10, 3) and frames.status.shape == (21, 10)
    assert frames.deck.shape == (21, N_POSE) and frames.wind is None  # the paper's air is still


def test_speed_factor_and_the_last_frame_is_the_episode_end() -> None:
    twice = record_episode(LQRIPolicy("paper"), SHORT, 0, fps=10, speed=2.0)
    np.testing.assert_allclose(twice.time, np.arange(11) * 0.2, atol=1e-12)  # 2 simulated s per video s
    odd = record_episode(LQRIPolicy("paper"), make_scenario("paper", max_time=2.05), 0, fps=10, speed=1.0)
    assert odd.n_frames == 22 and math.isclose(odd.time[-1], 2.05)  # 0 ... 2.0, then the end


def test_the_rerun_episode_is_the_reproduced_one() -> None:
    rep = run_reproduction("rough_sea", "tracking", 3)
    frames = record_episode(LQRIPolicy("tracking"), "rough_sea", 3, fps=5, speed=4.0)
    rows = np.rint(frames.time / rep.control_period_s).astype(int)
    assert rows[-1] == len(rep.time) - 1  # the same end
    np.testing.assert_array_equal(frames.positions, rep.positions[rows])
    np.testing.assert_array_equal(frames.status, rep.status[rows])
    np.testing.assert_array_equal(frames.deck, rep.deck[rows])


def test_wind_is_the_mean_air_velocity_over_the_drones() -> None:
    sea = make_scenario("sea_state_4")
    # one second of flight: the touchdown dwell must fit in the episode, and the recovery procedure (whose
    # budget sets the episode's length) is off
    sea = sea.replace(max_time=1.0, touchdown=dataclasses.replace(sea.touchdown, dwell_s=0.5),
                      recovery=dataclasses.replace(sea.recovery, enabled=False))  # fmt: skip
    frames = record_episode(LQRIPolicy("tracking"), sea, 0, fps=10, speed=1.0)
    assert frames.wind is not None and frames.wind.shape == (11, 3)
    speed = np.linalg.norm(frames.wind[1:, :2], axis=1)
    assert np.all((speed > 1.0) & (speed < 30.0))  # a sea state 4 wind, m/s


# ---------------------------------------------------------------- the files
def test_gif_has_one_frame_per_video_time_and_the_gif_size(tmp_path: Path) -> None:
    iio = pytest.importorskip("imageio.v3")
    frames = record_episode(LQRIPolicy("paper"), SHORT, 0, fps=10, speed=1.0)
    path = write_video(frames, tmp_path / "episode.gif")
    images = iio.imread(path, index=None)
    assert images.shape == (21, 360, 480, 3)
    assert images[0].std() > 0 and not np.array_equal(images[0], images[-1])  # drawn, and it moves
    from PIL import Image

    with Image.open(path) as gif:
        assert gif.info["duration"] == 100 and gif.info["loop"] == 0  # 10 fps, looping
    assert [p.name for p in tmp_path.iterdir()] == ["episode.gif"]  # no temporary file left


def test_mp4_has_one_frame_per_video_time(tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    import imageio.v2 as imageio

    frames = record_episode(LQRIPolicy("paper"), SHORT, 0, fps=10, speed=1.0)
    path = write_video(frames, tmp_path / "episode.mp4")
    reader = imageio.get_reader(path)
    try:
        assert reader.count_frames() == 21
        assert reader.get_meta_data()["size"] == (640, 480) and reader.get_meta_data()["fps"] == 10
    finally:
        reader.close()


def test_mp4_without_imageio_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "imageio", None)
    with pytest.raises(ConfigError, match=r"pip install -e '\.\[video\]'"):
        require_video_format("mp4")
    require_video_format("gif")  # Pillow, which matplotlib brings


def test_the_cli_constants_are_the_video_modules() -> None:
    assert sorted(cli_video.VIDEO_FORMAT_NAMES) == sorted(VIDEO_FORMATS.values())
    assert cli_video.DEFAULT_FPS == DEFAULT_FPS


# -------------------------------------------------------------- the render
def test_deck_corners_follow_heading_heave_and_pitch() -> None:
    pose = np.zeros(N_POSE)
    pitch = math.radians(2.0)
    pose[[0, 1, 2]] = (5.0, -3.0, 0.7)
    pose[10:14] = (1.0, 0.0, math.cos(pitch), math.sin(pitch))  # no roll, pitched 2 deg
    pose[14:16] = heading_trig(90.0)
    corners = deck_corners(pose, (-10.0, 20.0, -4.0, 6.0))
    # heading 90 deg: deck x along world y, deck y along world -x; pitch lowers the bow (deck x > 0)
    expected_xy = [(5.0 + 4.0, -3.0 - 10.0 * math.cos(pitch)), (5.0 + 4.0, -3.0 + 20.0 * math.cos(pitch))]
    np.testing.assert_allclose(corners[:2, :2], expected_xy, atol=1e-12)
    np.testing.assert_allclose(corners[:, 2], 0.7 - math.sin(pitch) * np.array([-10.0, 20.0, 20.0, -10.0]))


def test_render_draws_the_wind_arrow_and_the_deck_profile() -> None:
    sim = SwarmSimulator("rough_sea", 1, seed=0)
    renderer = SwarmRenderer(sim.scenario)
    args = (sim.state[0], sim.status[0], sim.deck[0], sim.slots, 0.0)
    still = renderer.draw(*args)
    windy = renderer.draw(*args, wind=np.array([8.0, -3.0, 0.0]))
    assert still.shape == windy.shape and not np.array_equal(still, windy)
    tilted = sim.deck[0].copy()
    tilted[12:14] = (math.cos(0.05), math.sin(0.05))  # pitch the profile
    assert not np.array_equal(renderer.draw(sim.state[0], sim.status[0], tilted, sim.slots, 0.0), still)


def _level_pose(z: float) -> np.ndarray:
    """A deck pose at height ``z``, level, heading 0 (``DECK_POSE_NAMES``)."""
    pose = np.zeros(N_POSE)
    pose[2] = z
    pose[10:14] = (1.0, 0.0, 1.0, 0.0)  # cos and sin of roll and pitch
    pose[14:16] = heading_trig(0.0)
    return pose


@pytest.mark.parametrize(("name", "sea_level"), [("paper", 0.0), ("sea_state_4", -5.0)])
def test_render_draws_the_sea_at_the_water_level_below_a_flight_deck(name: str, sea_level: float) -> None:
    # with a ship the flight deck stands ShipConfig.deck_height_m (5 m) above the water, not at it
    sc = make_scenario(name)
    assert sc.water_level == sea_level and sc.deck.initial_position[2] == 0.0
    renderer = SwarmRenderer(sc)
    state = np.zeros((10, 12))
    state[:, 11] = 8.0
    renderer.draw(state, np.zeros(10, dtype=np.int64), _level_pose(0.0), np.zeros((10, 2)), 0.0)
    lines = [np.asarray(line.get_ydata(), dtype=float) for line in renderer.side.get_lines()]
    assert [float(y[0]) for y in lines if np.ptp(y) == 0.0] == [sea_level]  # the one water line, at sea level
    assert renderer.side.get_ylim()[0] < sea_level  # and in view


def test_the_video_draws_the_sea_at_the_water_level_below_a_flight_deck() -> None:
    from baselines.scene3d import EpisodeFrames, SceneRenderer, scene_limits

    sc = make_scenario("sea_state_4")
    positions = np.zeros((1, 10, 3))
    positions[..., 2] = 8.0
    frames = EpisodeFrames(
        scenario=sc, label="test", seed=0, fps=1.0, speed=1.0, time=np.zeros(1), positions=positions,
        status=np.zeros((1, 10), dtype=np.int64), deck=_level_pose(0.0)[None], slots=np.zeros((10, 2)), wind=None,
    )  # fmt: skip
    limits = scene_limits(frames)
    assert limits.z[0] == pytest.approx(-5.5)  # the box holds the sea, 0.5 m below it
    renderer = SceneRenderer(sc)
    drawn: list[np.ndarray] = []
    set_verts = renderer.water.set_verts
    renderer.water.set_verts = lambda verts, *a, **k: (drawn.append(np.asarray(verts)), set_verts(verts, *a, **k))
    renderer.draw(frames, 0, limits)
    assert len(drawn) == 1 and drawn[0].shape == (1, 4, 3)
    np.testing.assert_array_equal(drawn[0][0, :, 2], -5.0)  # the water's z: 5 m below the deck


def test_env_renders_a_windy_scenario() -> None:
    env = swarm_env.parallel_env(scenario="sea_state_4", render_mode="rgb_array", max_cycles=5)
    env.reset(seed=0)
    env.step({a: np.zeros(4, dtype=np.float32) for a in env.agents})
    frame = env.render()
    assert frame is not None and frame.dtype == np.uint8 and frame.ndim == 3


# ------------------------------------------------------------------ the CLI
def test_reproduce_video_writes_a_gif_and_refuses_to_replace_it(tmp_path: Path) -> None:
    gif = tmp_path / "clips" / "paper.gif"
    argv = ["reproduce", "--out", str(tmp_path / "run"), "--no-figures", "--video", str(gif)]
    status, stdout = _main([*argv, "--video-speed", "30", "--video-fps", "5"])
    assert status == 0 and f"wrote {gif}" in stdout and gif.stat().st_size > 0
    assert _main([*argv, "--video-speed", "30"])[0] == 2  # the GIF is there: refused
    status, _ = _main([*argv, "--video-speed", "30", "--video-fps", "2", "--overwrite"])
    assert status == 0 and len(list(gif.parent.glob("paper.gif.replaced-*"))) == 1  # moved aside, not lost


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--video", "clip.avi"], "expected a path ending in .mp4 or .gif"),
        (["--video-speed", "2"], "expected --video too"),
        (["--video", "clip.gif", "--video-speed", "0"], "expected a number in (0, 1000]"),
    ],
)
def test_reproduce_video_usage_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    assert main(["reproduce", "--out", str(tmp_path / "run"), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "run").exists()  # refused before any work


def test_eval_video_writes_one_file_per_policy_and_scenario(tmp_path: Path) -> None:
    out, videos = tmp_path / "eval", tmp_path / "eval" / "videos"
    argv = ["eval", "--episodes", "1", "--out", str(out), "--no-figures", "--no-progress", "--video", str(videos)]
    status, stdout = _main([*argv, "--video-format", "gif", "--video-speed", "40", "--video-fps", "4"])
    assert status == 0 and f"wrote {videos / 'lqri-paper-paper.gif'}" in stdout
    manifest = json.loads((videos / MANIFEST).read_text())
    assert manifest["kind"] == "video" and manifest["files"] == ["lqri-paper-paper.gif"]
    assert main(["eval", "--out", str(out), "--video", str(out)]) == 2  # not --out itself

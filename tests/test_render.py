"""Videos at real time: a step is a whole stride, so the frames and ``render_fps`` must agree for a
recorded video to last as long as the simulated episode; the `human` mode's missing-pygame error names the
`render` extra; `rhex-gym render` writes GIFs (and MP4s) at real time."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import rhex_gym  # noqa: F401 (registers RHexSLIP-v0)

ENV = "RHexSLIP-v0"


def _actions(env, n):
    """Jogging with t_c alternating 0.47 / 0.53 / 0.59 s: strides of different lengths."""
    base = env.unwrapped.action_to_physical(env.unwrapped.physical_to_action("jogging"))
    out = []
    for i in range(n):
        g = base.copy()
        g[0] = (0.47, 0.53, 0.59)[i % 3]
        out.append(env.unwrapped.physical_to_action(g))
    return out


def _episode(env, n):
    obs, info = env.reset(seed=3)
    t0 = env.unwrapped.sim.get_state()["t"][0]
    for a in _actions(env, n):
        assert not any(env.step(a)[2:4])
    return float(env.unwrapped.sim.get_state()["t"][0] - t0)


def _list_episode(strides):
    """An episode's rgb_array_list frames, its start and the simulated time."""
    env = gym.make(ENV, render_mode="rgb_array_list", width=64, height=48)
    env.reset(seed=3)
    frames = list(env.render())
    start = env.unwrapped.sim.get_state()["t"][0]
    for a in _actions(env, strides):
        assert not any(env.step(a)[2:4])  # no fall: every stride moves
        frames += env.render()
    return env.metadata["render_fps"], frames, start, env.unwrapped.sim.get_state()["t"][0] - start


def test_rgb_array_list_frames_concatenate_to_real_time():
    fps, frames, _, simulated = _list_episode(9)
    assert simulated == pytest.approx(9 * 0.53, abs=1e-6)  # 9 strides of 0.47-0.59 s
    # One frame per 1/fps of simulated time (plus the first): the video lasts what the episode lasted.
    assert len(frames) == int(np.floor(simulated * fps + 1e-9)) + 1


def test_rgb_array_list_frames_are_on_the_episodes_clock():
    env = gym.make(ENV, render_mode="rgb_array_list", width=64, height=48)
    env.reset(seed=3)
    start = env.unwrapped.sim.get_state()["t"][0]
    times = [start]
    for a in _actions(env, 6):
        env.step(a)
        times += list(env.unwrapped._frames.frame_times())
    np.testing.assert_allclose(np.diff(times), 1.0 / env.metadata["render_fps"], rtol=0, atol=1e-9)


@pytest.fixture
def moviepy():
    return pytest.importorskip("moviepy")


def _video_seconds(folder):
    import imageio_ffmpeg

    (path,) = folder.glob("*.mp4")
    frames, seconds = imageio_ffmpeg.count_frames_and_secs(str(path))
    return frames, seconds


def test_record_video_of_rgb_array_list_lasts_the_simulated_time(tmp_path, moviepy):
    from rhex_gym.envs import RecordVideo

    env = RecordVideo(gym.make(ENV, render_mode="rgb_array_list", width=64, height=48), str(tmp_path),
                      episode_trigger=lambda e: e == 0, disable_logger=True)
    simulated = _episode(env, 9)
    fps = env.metadata["render_fps"]
    recorded = len(env.recorded_frames)
    env.close()
    frames, seconds = _video_seconds(tmp_path)
    assert recorded == int(np.floor(simulated * fps + 1e-9)) + 1
    assert abs(frames - recorded) <= 1  # moviepy may leave out the last frame
    assert abs(seconds - simulated) <= 1.5 / fps, (seconds, simulated)


def test_gymnasiums_record_video_of_rgb_array_plays_at_the_stride_rate(tmp_path, moviepy):
    """One frame per step: ``render_fps`` is the initial gait's stride rate, so Gymnasium's own wrapper plays
    strides of that gait at real time (the video lasts the episode, give or take the first frame)."""
    env = gym.wrappers.RecordVideo(gym.make(ENV, render_mode="rgb_array", width=64, height=48), str(tmp_path),
                                   episode_trigger=lambda e: e == 0, disable_logger=True)
    assert env.metadata["render_fps"] == pytest.approx(1 / 0.53)
    env.reset(seed=3)
    t0 = env.unwrapped.sim.get_state()["t"][0]
    jog = env.unwrapped.physical_to_action("jogging")
    for _ in range(12):
        env.step(jog)
    simulated = env.unwrapped.sim.get_state()["t"][0] - t0
    env.close()
    frames, seconds = _video_seconds(tmp_path)
    assert frames == 13 and simulated == pytest.approx(12 * 0.53, abs=1e-6)
    assert abs(seconds - simulated) <= 0.53 + 1e-6, (seconds, simulated)


def test_human_mode_without_pygame_names_the_render_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pygame", None)  # import pygame raises ImportError
    with pytest.raises(gym.error.DependencyNotInstalled, match=r'pip install "rhex-gym\[render\]"'):
        gym.make(ENV, render_mode="human")


def test_human_mode_shows_each_strides_frames(monkeypatch):
    pytest.importorskip("pygame")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    from rhex_gym.envs import render

    shown = []
    monkeypatch.setattr(render.Window, "show", lambda self, frames: shown.append(len(frames)))
    env = gym.make(ENV, render_mode="human", width=64, height=48)
    env.reset(seed=0)
    env.step(env.unwrapped.physical_to_action("jogging"))
    assert env.render() is None
    assert shown[0] == 1 and shown[1] == 26 and shown[2] == 1  # reset, a 0.53 s stride at 50 fps, render()
    env.close()


def test_render_command_writes_a_gif_at_real_time(tmp_path):
    from PIL import Image

    out = tmp_path / "jog.gif"
    r = subprocess.run([sys.executable, "-m", "rhex_gym.cli", "render", "--strides", "3", "--settle", "1",
                        "--width", "96", "--height", "64", "--out", str(out), "--no-mp4"],
                       capture_output=True, text=True, timeout=120, cwd="/")
    assert r.returncode == 0, r.stderr
    with Image.open(out) as im:
        n, delay = im.n_frames, im.info["duration"]
        assert im.size == (96, 64)
    assert delay == 40  # 25 fps
    # 3 jogging strides of 0.53 s at 25 fps: frames at 0, 0.04, ..., 1.56 s
    assert n == int(np.floor(3 * 0.53 * 25 + 1e-9)) + 1
    assert f"{n} frames at 25 fps" in r.stdout and "1.56 s of video for 1.59 s simulated" in r.stdout


def test_render_command_puts_the_step_in_view(tmp_path):
    out = tmp_path / "step.gif"
    r = subprocess.run([sys.executable, "-m", "rhex_gym.cli", "render", "--strides", "2", "--step", "-0.03",
                        "--width", "96", "--height", "64", "--out", str(out), "--no-mp4"],
                       capture_output=True, text=True, timeout=120, cwd="/")
    assert r.returncode == 0 and out.stat().st_size > 1000, r.stderr
    assert "-3.0 cm step" in r.stdout
    bad = subprocess.run([sys.executable, "-m", "rhex_gym.cli", "render", "--fps", "30", "--out", str(out)],
                         capture_output=True, text=True, timeout=120, cwd="/")
    assert bad.returncode == 2 and "invalid choice: 30" in bad.stderr and "Traceback" not in bad.stderr



def test_vector_envs_render_fps_agrees_with_their_frames():
    one = gym.make_vec(ENV, num_envs=2, render_mode="rgb_array", width=32, height=24)
    assert one.metadata["render_fps"] == pytest.approx(1 / 0.53)  # a frame per env per step
    lists = gym.make_vec(ENV, num_envs=2, render_mode="rgb_array_list", width=32, height=24)
    assert lists.metadata["render_fps"] == 50


def test_sb3_video_recorder_plays_at_the_stride_rate(tmp_path, moviepy):
    """SB3's VecVideoRecorder (what rl-zoo3's record_video uses) records a frame a step at ``render_fps``."""
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import VecVideoRecorder

    from rhex_gym.sb3_vec_env import RHexSLIPVecEnv

    venv = RHexSLIPVecEnv(num_envs=1, render_mode="rgb_array", width=64, height=48)
    rec = VecVideoRecorder(venv, str(tmp_path), record_video_trigger=lambda step: step == 0, video_length=12)
    rec.reset()
    jog = venv.vector_env.physical_to_action("jogging")
    for _ in range(13):
        rec.step(np.stack([jog]))
    rec.close()
    frames, seconds = _video_seconds(tmp_path)
    assert frames in (12, 13) and abs(seconds - 12 * 0.53) <= 0.53 + 1e-6, (frames, seconds)

"""Videos of the env at real time: ``RecordVideo`` for Gymnasium users, and the GIF and MP4 writers of
``rhex-gym render``.

A step of ``RHexSLIP-v0`` is a whole stride (0.25-1 s), so one frame per step cannot play at real time
at a fixed rate. ``render_mode="rgb_array_list"`` returns each stride's frames on the episode's clock
(rhex_gym/envs/render.py); Gymnasium's ``RecordVideo`` keeps only the last frame of each step's list, this
one keeps them all, so its video lasts as long as the simulated episode."""

from __future__ import annotations

import pathlib
import shutil
import subprocess
from collections.abc import Sequence

import gymnasium as gym
import numpy as np


class RecordVideo(gym.wrappers.RecordVideo):
    """``gymnasium.wrappers.RecordVideo`` (same arguments, moviepy needed) for ``render_mode=
    "rgb_array_list"``: every frame of every stride is recorded, at the env's ``render_fps``."""

    def _capture_frame(self):
        assert self.recording, "Cannot capture a frame, recording wasn't started."
        frames = self.env.render()
        if isinstance(frames, np.ndarray):  # rgb_array: one frame per step, as Gymnasium records it
            frames = [frames]
        if not isinstance(frames, list):
            self.stop_recording()
            gym.logger.warn(f"Recording stopped: render() returned {type(frames)}, not frames")
            return
        self.recorded_frames.extend(frames)

    def render(self):
        return self.env.render()  # the step's frames are recorded once, in _capture_frame


def write_gif(frames: Sequence[np.ndarray], path: str | pathlib.Path, fps: int) -> pathlib.Path:
    """An animated GIF of ``frames`` at ``fps`` (GIF delays are in 1/100 s: ``100 / fps`` must be whole),
    looping, with one shared palette (the frames have few colours), through Pillow."""
    from PIL import Image

    if 100 % fps:
        raise ValueError(f"fps = {fps}: a GIF frame lasts a whole number of 1/100 s (fps dividing 100)")
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    palette = Image.fromarray(np.concatenate([frames[0], frames[len(frames) // 2]], axis=0)).quantize(colors=64)
    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=1000 // fps, loop=0, optimize=True,
                   disposal=1)
    return path


def ffmpeg() -> str | None:
    """An ffmpeg executable: the one imageio-ffmpeg ships (the ``render`` extra), else one on PATH."""
    try:
        import imageio_ffmpeg

        return imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return shutil.which("ffmpeg")


def write_mp4(frames: Sequence[np.ndarray], path: str | pathlib.Path, fps: int, exe: str) -> pathlib.Path:
    """An H.264 MP4 of ``frames`` at ``fps`` through ffmpeg (raw RGB frames on its stdin)."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    h, w = frames[0].shape[:2]
    cmd = [exe, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", str(fps),
           "-i", "-", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2",
           "-movflags", "+faststart", str(path)]
    proc = subprocess.run(cmd, input=b"".join(np.ascontiguousarray(f).tobytes() for f in frames),
                          capture_output=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"ffmpeg failed ({proc.returncode}): {proc.stderr.decode(errors='replace')[-500:]}")
    return path

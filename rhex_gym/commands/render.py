"""``rhex-gym render``: an animated GIF (and an MP4 where ffmpeg is found) of a gait at real time, drawn
from the dense trajectory as the env's ``render()`` draws it: body, both tripods, the ground, the COM trail.

The robot starts as the env starts it (a warm-up to the first stride boundary), runs ``--settle`` strides
of the gait unrecorded, then ``--strides`` recorded ones. ``--step H`` puts a step of H metres (negative:
down) ``--step-ahead`` metres in front of the COM where the recording starts: a first run on flat ground
finds that place, and the run with the step is the same run up to it (the ground before the step is flat).

Under ``[plant] body = "pitching"`` the pitching body instead (``rhex_gym.pitching_render``): from its periodic
gait (else the preset's start), ``--settle`` strides unrecorded, ``--strides`` recorded; ``--step``,
``--step-ahead`` and ``--seed`` are refused by name."""

from __future__ import annotations

import pathlib
import sys

from rhex_gym import ConfigError
from rhex_gym.commands.flags import int_in, out_file

HELP = "animated GIF (and MP4 with ffmpeg) of a gait at real time: body, legs, ground, COM trail"
FPS = (1, 2, 4, 5, 10, 20, 25, 50)  # whole GIF delays (1/100 s)


def add_parser(sub) -> None:
    p = sub.add_parser("render", help=HELP, description=HELP)
    p.add_argument("--gait", help="preset gait (default: the config's [gait] preset, else jogging)")
    p.add_argument("--config", help="plant config TOML (e.g. configs/slip_stiff.toml)")
    p.add_argument("--strides", type=int_in(1, 1000), default=8, help="recorded strides, 1-1000 (default 8)")
    p.add_argument("--settle", type=int_in(0, 1000), default=6,
                   help="strides run before recording, so the gait is on its orbit, 0-1000 (default 6)")
    p.add_argument("--step", type=float, metavar="H", help="a step of H m in the ground (negative: down)")
    p.add_argument("--step-ahead", type=float, default=None, metavar="M",
                   help="the step's distance ahead of the COM at the first recorded frame, m (default 0.3)")
    p.add_argument("--fps", type=int, choices=FPS, default=25, help="frames per second (default 25)")
    p.add_argument("--width", type=int_in(16, 4096), default=480, help="frame width, px (default 480)")
    p.add_argument("--height", type=int_in(16, 4096), default=240, help="frame height, px (default 240)")
    p.add_argument("--seed", type=int_in(0, 2**63 - 1), default=None,
                   help="reset seed (the starting state; default 0)")
    p.add_argument("--out", type=out_file, default="render.gif",
                   help="the GIF to write (default render.gif); the MP4 goes beside it")
    p.add_argument("--no-mp4", action="store_true", help="write no MP4 even where ffmpeg is found")
    p.set_defaults(run=main)


def config_gait(config: str | None) -> str:
    """The ``[gait] preset`` of a plant config, or jogging."""
    if config is None:
        return "jogging"
    from rhex_gym._rhex import load_config

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib
    gait = tomllib.loads(load_config(config)).get("gait", {})
    return str(gait.get("preset", "jogging")) if isinstance(gait, dict) else "jogging"


def _env(args, gait: str, terrain: dict | None):
    from rhex_gym.envs.rhex_slip import RHexSLIPEnv

    return RHexSLIPEnv(config=args.config, initial_gait=gait, terrain=terrain, render_mode="rgb_array_list",
                       width=args.width, height=args.height)


def record(args, gait: str, terrain: dict | None = None) -> tuple[list, dict]:
    """The frames of ``--strides`` strides after ``--settle``, and what happened (``y0``: the COM's position
    at the first recorded frame; ``time``: the simulated time recorded; ``fell``)."""
    from rhex_gym.envs.render import Frames

    env = _env(args, gait, terrain)
    frames_of: Frames = env._frames  # the env's own drawing state, at this command's frame rate
    frames_of.fps = args.fps
    env.reset(seed=args.seed)
    action = env.physical_to_action(gait)
    for _ in range(args.settle):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            raise ConfigError(f"gait {gait!r} fell while settling ({args.settle} strides): try --settle 0")
    # Restart the frame clock and the trail at the first recorded frame.
    pose = dict(frames_of.pose or {})
    frames_of.start(pose, frames_of.ground)
    out = [frames_of.frame()]
    fell = False
    for _ in range(args.strides):
        _, _, terminated, truncated, _ = env.step(action)
        out += env.render()
        if terminated or truncated:
            fell = True
            break
    return out, {"y0": float(pose["y"]), "time": (len(out) - 1) / args.fps, "fell": fell,
                 "t": float(frames_of.pose["t"]) - float(pose["t"])}


# Flags of the point model's env that the pitching body's trace has no use for (it starts on its periodic
# gait, deterministically, on flat ground): refused by name rather than ignored.
NOT_PITCHING = {"step": "--step", "step_ahead": "--step-ahead", "seed": "--seed"}


def main_pitching(args, gait: str) -> int:
    """The pitching body (``[plant] body = "pitching"``) from ``pitching::report::run_trace``."""
    from rhex_gym import pitching_render
    from rhex_gym.envs import video

    given = [flag for key, flag in NOT_PITCHING.items() if getattr(args, key) is not None]
    if given:
        raise ConfigError(f"{', '.join(given)}: not available under plant.body = \"pitching\" (the pitching "
                          "trace starts on its periodic gait, deterministically, on flat ground)")
    tr = pitching_render.trace(args.config, gait, args.settle, args.strides, args.fps)
    if not tr["samples"]:
        raise ConfigError(f"gait {gait!r} under the pitching body: {tr['end']}: try --settle 0")
    frames = pitching_render.frames(tr, args.width, args.height, args.fps)
    out = pathlib.Path(args.out)
    video.write_gif(frames, out, args.fps)
    wrote = [str(out)]
    exe = None if args.no_mp4 else video.ffmpeg()
    if exe is not None:
        wrote.append(str(video.write_mp4(frames, out.with_suffix(".mp4"), args.fps, exe)))
    fell = tr["end"] != "completed"
    print(f"{gait} (pitching body, from the {tr['start']}, {tr['settle']} strides settled): {len(frames)} frames at "
          f"{args.fps} fps = {(len(frames) - 1) / args.fps:.2f} s of video for {tr['samples'][-1]['t']:.2f} s "
          f"simulated, {tr['strides']} strides" + (f" ({tr['end']})" if fell else ""))
    print("wrote " + ", ".join(wrote) + ("" if exe or args.no_mp4 else " (no ffmpeg found: no MP4)"))
    return 0


def main(args) -> int:
    from rhex_gym import claims_pitching
    from rhex_gym.envs import video

    gait = args.gait or config_gait(args.config)
    if args.config is not None and claims_pitching.is_pitching(args.config):
        return main_pitching(args, gait)
    args.step_ahead = 0.3 if args.step_ahead is None else args.step_ahead
    args.seed = 0 if args.seed is None else args.seed
    frames, info = record(args, gait)
    if args.step is not None:
        terrain = {"kind": "step", "at": info["y0"] + args.step_ahead, "height": args.step}
        frames, info = record(args, gait, terrain)
    out = pathlib.Path(args.out)
    video.write_gif(frames, out, args.fps)
    wrote = [str(out)]
    exe = None if args.no_mp4 else video.ffmpeg()
    if exe is not None:
        wrote.append(str(video.write_mp4(frames, out.with_suffix(".mp4"), args.fps, exe)))
    step = "" if args.step is None else f", a {100 * args.step:+.1f} cm step {args.step_ahead} m ahead"
    print(f"{gait}{step}: {len(frames)} frames at {args.fps} fps = {info['time']:.2f} s of video for "
          f"{info['t']:.2f} s simulated" + (" (fell)" if info["fell"] else ""))
    print("wrote " + ", ".join(wrote) + ("" if exe or args.no_mp4 else " (no ffmpeg found: no MP4)"))
    return 0

"""rgb_array drawing of the sagittal RHex-SLIP robot with plain numpy (no GUI or plotting dependency).

The robot is a point mass with two massless tripod legs hinged at the COM: the body is drawn as a bar
centred on the COM, tripod 1 red and tripod 2 blue (thick in stance, thin in flight), feet as discs, the
ground profile (treads and risers, docs/TERRAIN.md) with world-fixed ticks (so forward motion shows),
and the COM's recent path as a green trail.
The camera follows the COM horizontally.

Real time: a step is a whole stride (0.25-1 s), so the frames of a stride are sampled on the episode's
clock at ``fps`` (times t0 + k / fps), each stride giving those in (its start, its end]: the frames of an
episode concatenated play at real time at ``fps``, however long each stride was.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from rhex_gym.envs import inputs

BACKGROUND = (236, 241, 246)
GROUND = (126, 104, 84)
GROUND_LINE = (70, 58, 48)
BODY = (55, 58, 70)
TRIPOD = ((214, 64, 46), (38, 104, 214))
TRAIL = (46, 160, 84)
COM = (250, 250, 250)
TRAIL_SECONDS = 1.5  # how much of the COM's path the frames show


def boundary_leg_angles(gait: np.ndarray) -> tuple[float, float]:
    """Both tripods' reference angles at a stride boundary under a constant gait (docs/MODEL.md, Clock).

    Tripod 1 has just ended its slow sweep; tripod 2 runs half a period behind. Used to draw flight legs
    when no trajectory sample exists (right after reset: the core does not record its warm-up).
    """
    t_c, duty, phi_s, phi_o = (float(v) for v in gait[:4])
    t_s = duty * t_c
    phi_1 = phi_o + phi_s / 2.0
    t = 0.5 * t_c  # tripod 2's time into its own cycle
    recirculation = t_c - t_s
    if t < recirculation:
        phi_2 = phi_o + phi_s / 2.0 + (2.0 * math.pi - phi_s) * t / recirculation
    else:
        phi_2 = phi_o - phi_s / 2.0 + phi_s * (t - recirculation) / t_s
    return phi_1, phi_2


def render_size(width: Any, height: Any) -> tuple[int, int]:
    """The frame size ``(width, height)``: ints in [16, 4096] pixels."""
    return inputs.integer("width", width, 16, 4096), inputs.integer("height", height, 16, 4096)


class RobotRenderer:
    """Draws frames of ``width`` x ``height`` pixels. The view spans up to ``4.5 * leg_length``
    horizontally and at least ``2.5 * leg_length`` above the ground (a flight leg can point straight up)."""

    def __init__(self, width: int = 480, height: int = 320, leg_length: float = 0.17):
        self.width, self.height = render_size(width, height)
        self.leg_length = float(leg_length)
        self.ground_px = int(round(0.8 * self.height))  # image row of z = 0
        self.scale = min(self.width / 4.5, self.ground_px / 2.5) / self.leg_length  # px per m
        rows, cols = np.mgrid[0 : self.height, 0 : self.width]
        self._rows = rows.astype(np.float64)
        self._cols = cols.astype(np.float64)

    def _px(self, y: np.ndarray | float, z: np.ndarray | float, y_cam: float):
        col = (np.asarray(y) - y_cam) * self.scale + self.width / 2.0
        row = self.ground_px - np.asarray(z) * self.scale
        return col, row

    def _segment(self, img, c0, r0, c1, r1, radius, color):
        """A segment of half-width ``radius`` px, rasterised by distance within its bounding box."""
        lo_c = max(int(math.floor(min(c0, c1) - radius)), 0)
        hi_c = min(int(math.ceil(max(c0, c1) + radius)) + 1, self.width)
        lo_r = max(int(math.floor(min(r0, r1) - radius)), 0)
        hi_r = min(int(math.ceil(max(r0, r1) + radius)) + 1, self.height)
        if lo_c >= hi_c or lo_r >= hi_r:
            return
        pc = self._cols[lo_r:hi_r, lo_c:hi_c] - c0
        pr = self._rows[lo_r:hi_r, lo_c:hi_c] - r0
        dc, dr = c1 - c0, r1 - r0
        n2 = dc * dc + dr * dr
        s = np.clip((pc * dc + pr * dr) / n2, 0.0, 1.0) if n2 > 0 else 0.0
        d2 = (pc - s * dc) ** 2 + (pr - s * dr) ** 2
        img[lo_r:hi_r, lo_c:hi_c][d2 <= radius * radius] = color

    def draw(
        self,
        pose: Mapping[str, object],
        trail_y: np.ndarray | None = None,
        trail_z: np.ndarray | None = None,
        ground: np.ndarray | None = None,
    ) -> np.ndarray:
        """One frame (uint8, ``height x width x 3``) of ``pose``: ``y``, ``z`` (COM, m), ``phi``, ``zeta``
        (per tripod: leg angle from vertical, positive = foot behind the hip; leg length) and ``stance``;
        ``ground``: treads as rows ``(start, end, height)`` (``BatchSim.ground``; None: flat)."""
        y, z = float(pose["y"]), float(pose["z"])  # type: ignore[arg-type]
        phi = np.asarray(pose["phi"], dtype=np.float64)
        zeta = np.asarray(pose["zeta"], dtype=np.float64)
        stance = np.asarray(pose["stance"], dtype=np.float64)
        img = np.empty((self.height, self.width, 3), dtype=np.uint8)
        img[:] = BACKGROUND
        img[self.ground_px :] = GROUND
        u = max(1.0, self.scale * 0.006)  # line unit, px
        treads = None if ground is None or len(ground) == 0 else np.asarray(ground, dtype=np.float64)
        if treads is not None:
            self._draw_ground(img, treads, y, u)
        # Ground ticks every 0.1 m, fixed in the world, on the ground's surface.
        half_span = self.width / (2.0 * self.scale)
        for k in range(int(math.floor((y - half_span) / 0.1)), int(math.ceil((y + half_span) / 0.1)) + 1):
            h = 0.0
            if treads is not None:
                i = min(int(np.searchsorted(treads[:, 1], k * 0.1, side="right")), len(treads) - 1)
                h = float(treads[i, 2])
            c, r = self._px(k * 0.1, h, y)
            r = float(r)
            self._segment(img, c, r, c - 2 * u, r + 4 * u, 0.5 * u, GROUND_LINE)
        if treads is None:
            self._segment(img, 0, self.ground_px, self.width - 1, self.ground_px, 0.6 * u, GROUND_LINE)
        if trail_y is not None and trail_z is not None and len(trail_y) > 1:
            tc, tr = self._px(trail_y, trail_z, y)
            for i in range(len(tc) - 1):
                self._segment(img, tc[i], tr[i], tc[i + 1], tr[i + 1], 0.5 * u, TRAIL)
        hc, hr = self._px(y, z, y)
        hc, hr = float(hc), float(hr)
        # Flight legs first, so stance legs (which carry the body) are drawn over them.
        for j in sorted(range(2), key=lambda j: stance[j]):
            fy = y - zeta[j] * math.sin(phi[j])
            fz = z - zeta[j] * math.cos(phi[j])
            fc, fr = self._px(fy, fz, y)
            width = 1.6 * u if stance[j] > 0.5 else 0.8 * u
            self._segment(img, hc, hr, float(fc), float(fr), width, TRIPOD[j])
            self._segment(img, float(fc), float(fr), float(fc), float(fr), width + 1.2 * u, TRIPOD[j])
        half = self.leg_length * self.scale
        self._segment(img, hc - half, hr, hc + half, hr, 2.2 * u, BODY)
        self._segment(img, hc, hr, hc, hr, 1.2 * u, COM)
        return img


    def _draw_ground(self, img: np.ndarray, treads: np.ndarray, y_cam: float, u: float) -> None:
        """Fills each tread's column down from its height and draws its top and risers."""
        img[self.ground_px :] = BACKGROUND
        prev_row = None
        for a, b, h in treads:
            (c0, c1), r = self._px(np.array([a, b]), h, y_cam)
            lo, hi = max(int(math.floor(c0)), 0), min(int(math.ceil(c1)), self.width)
            if lo < hi:
                img[max(int(round(float(r))), 0) :, lo:hi] = GROUND
            self._segment(img, float(c0), float(r), float(c1), float(r), 0.6 * u, GROUND_LINE)
            if prev_row is not None:
                self._segment(img, float(c0), prev_row, float(c0), float(r), 0.6 * u, GROUND_LINE)
            prev_row = float(r)


def pose_from_state(state: Mapping[str, np.ndarray], i: int, gait: np.ndarray, leg: float) -> dict[str, Any]:
    """The robot's pose at a stride boundary from ``BatchSim.get_state()`` and the gait in force."""
    y, z = float(state["y"][i]), float(state["z"][i])
    flight = boundary_leg_angles(gait)
    phi, zeta, stance = [0.0, 0.0], [leg, leg], [0.0, 0.0]
    for j in range(2):
        stance[j] = float(state["stance"][i, j])
        if stance[j] > 0.5:
            rel = float(state["foot"][i, j])  # foot minus COM
            up = z - float(state["foot_z"][i, j]) if "foot_z" in state else z  # hip above the foot
            phi[j], zeta[j] = math.atan2(-rel, up), math.hypot(rel, up)
        else:
            phi[j] = flight[j]
    return {"t": float(state["t"][i]), "y": y, "z": z, "phi": phi, "zeta": zeta, "stance": stance}


def stride_rate(gait: str) -> float:
    """Strides per second of a preset gait (1 / t_c): the rate at which one frame per step plays at real time."""
    from rhex_gym import presets

    for p in presets():
        if p["name"] == gait:
            return 1.0 / float(p["t_c"])
    raise KeyError(gait)


class Frames:
    """Rendering state of one robot: the last stride's samples and the COM trail."""

    def __init__(self, renderer: RobotRenderer, fps: int):
        self.renderer = renderer
        self.fps = fps
        self.stride: dict[str, np.ndarray] | None = None
        self.pose: dict[str, Any] | None = None
        self.trail = np.zeros((3, 0))  # t, y, z
        self.ground: np.ndarray | None = None  # the episode's treads (None: flat)
        self.t0 = 0.0  # the episode's start: frame k is at t0 + k / fps
        self.frames_k = (1, 0)  # the first and last frame index of the last stride (none yet)

    def start(self, pose: dict[str, Any], ground: np.ndarray | None = None) -> None:
        self.stride, self.pose, self.ground = None, pose, ground
        self.t0 = float(pose["t"])
        self.frames_k = (1, 0)
        self.trail = np.array([[pose["t"]], [pose["y"]], [pose["z"]]])

    def add_stride(self, traj: dict[str, np.ndarray]) -> None:
        if len(traj["t"]) == 0:  # a finished episode does not move
            return
        self.stride = traj
        # The frames after the previous stride's last one, to this stride's last sample (a frame time between
        # that sample and the boundary falls to the next stride's first samples).
        last = math.floor((float(traj["t"][-1]) - self.t0) * self.fps + 1e-9)
        self.frames_k = (self.frames_k[1] + 1, max(last, self.frames_k[1]))
        k = len(traj["t"]) - 1
        self.pose = self._pose(k)
        t_now = float(traj["t"][-1])
        step = max(1, len(traj["t"]) // 50)
        new = np.vstack([traj["t"][::step], traj["y"][::step], traj["z"][::step]])
        trail = np.hstack([self.trail, new, [[traj["t"][-1]], [traj["y"][-1]], [traj["z"][-1]]]])
        self.trail = trail[:, trail[0] >= t_now - TRAIL_SECONDS]

    def _pose(self, k: int) -> dict[str, Any]:
        s = self.stride
        assert s is not None
        return {
            "t": float(s["t"][k]),
            "y": float(s["y"][k]),
            "z": float(s["z"][k]),
            "phi": s["phi"][k],
            "zeta": s["zeta"][k],
            "stance": s["stance"][k],
        }

    def _frame(self, pose: dict[str, Any]) -> np.ndarray:
        keep = self.trail[0] <= pose["t"]
        return self.renderer.draw(pose, self.trail[1, keep], self.trail[2, keep], self.ground)

    def frame(self) -> np.ndarray:
        assert self.pose is not None, "call reset() before render()"
        return self._frame(self.pose)

    def frame_times(self) -> np.ndarray:
        """The frame times of the last stride: t0 + k / fps after the previous stride's last frame, up to
        this stride's last sample."""
        first, last = self.frames_k
        return self.t0 + np.arange(first, last + 1) / self.fps

    def stride_frames(self) -> list[np.ndarray]:
        """The last stride's frames at ``fps`` on the episode's clock (right after reset: the first frame).
        Each sample shown is the first at or after its frame time."""
        if self.stride is None:
            return [self.frame()]
        t = self.stride["t"]
        idx = np.searchsorted(t, self.frame_times() - 1e-9).clip(0, len(t) - 1)
        return [self._frame(self._pose(int(k))) for k in idx]


class Window:
    """The ``human`` render mode's pygame window: shows frames at real time (``fps``)."""

    def __init__(self, width: int, height: int, fps: int):
        self.pygame = require_pygame()
        self.size, self.fps = (width, height), fps
        self.screen = None
        self.clock = None

    def show(self, frames: list[np.ndarray]) -> None:
        pg = self.pygame
        if self.screen is None:
            pg.init()
            pg.display.set_caption("RHexSLIP-v0")
            self.screen = pg.display.set_mode(self.size)
            self.clock = pg.time.Clock()
        for frame in frames:
            pg.event.pump()  # keeps the window responsive
            self.screen.blit(pg.surfarray.make_surface(np.ascontiguousarray(frame.swapaxes(0, 1))), (0, 0))
            pg.display.flip()
            self.clock.tick(self.fps)

    def close(self) -> None:
        if self.screen is not None:
            self.pygame.display.quit()
            self.screen = None


def require_pygame():
    """pygame, or Gymnasium's DependencyNotInstalled naming the extra that brings it. Without a display
    (no DISPLAY or WAYLAND_DISPLAY) SDL's dummy driver draws into memory: a headless checker runs."""
    import os

    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")  # pygame prints a banner on stdout otherwise
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    try:
        import pygame
    except ImportError:
        from gymnasium.error import DependencyNotInstalled

        raise DependencyNotInstalled(
            'render_mode="human" needs pygame, which is not installed: pip install "rhex-gym[render]"'
        ) from None
    return pygame

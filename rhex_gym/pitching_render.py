"""Frames of the pitching body (issue 25, docs/PITCHING.md) for ``rhex-gym render --config <pitching config>``.

The trace is the core's (``_rhex.pitching_run_trace_json``, ``pitching::report::run_trace``): the COM, the
pitch, the three hips and all six feet, sampled every ``1 / fps`` s of simulated time, so the frames play at
real time. The body is drawn as a bar of ``[body] length`` through the COM along the pitch angle, the hips
(front, middle, rear at ``+d, 0, -d`` along it) as dots, each tripod's three legs from its hips to its feet
(tripod 1 red, tripod 2 blue; thick in stance), the ground and the COM's recent path, with the point
model's drawing code (``rhex_gym.envs.render.RobotRenderer``).
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from rhex_gym import _rhex
from rhex_gym.envs.render import BODY, COM, TRAIL, TRAIL_SECONDS, TRIPOD, RobotRenderer

HIP = (250, 220, 90)


def trace(config: Any, gait: str | None, settle: int, strides: int, fps: int) -> dict:
    """``strides`` strides of the pitching body after ``settle``, sampled at ``fps`` (``run_trace``)."""
    return json.loads(_rhex.pitching_run_trace_json(config, gait, settle, strides, 1.0 / fps))


def bar_endpoints(sample: dict, length: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """The body's front and rear ends: the COM +- (length / 2)(cos theta, sin theta), m."""
    c, s = math.cos(sample["theta"]), math.sin(sample["theta"])
    h = 0.5 * length
    y, z = sample["y"], sample["z"]
    return (y + h * c, z + h * s), (y - h * c, z - h * s)


def geometry(tr: dict, k: int) -> dict:
    """What frame ``k`` draws, in metres: the bar's ends, the hips, each leg as ``(hip, foot, stance)``."""
    s = tr["samples"][k]
    legs = [
        (tuple(s["hips"][i]), (s["feet"][j][i][0], s["feet"][j][i][1]), s["feet"][j][i][2] > 0.5)
        for j in range(2)
        for i in range(3)
    ]
    return {"com": (s["y"], s["z"]), "bar": bar_endpoints(s, tr["body"]["length"]),
            "hips": [tuple(h) for h in s["hips"]], "legs": legs, "tripod": [j for j in range(2) for _ in range(3)]}


class PitchingRenderer(RobotRenderer):
    """The point model's renderer (view, ground, ticks, trail) with the pitching body drawn on it."""

    def draw_pitching(self, geom: dict, trail_y: np.ndarray, trail_z: np.ndarray) -> np.ndarray:
        y, z = geom["com"]
        # The ground, its ticks and the trail as the point model's frames draw them (its robot put out of
        # view below the ground: zero-length legs at z = -10 m), the pitching body over them.
        hidden = {"y": y, "z": -10.0, "phi": [0.0, 0.0], "zeta": [0.0, 0.0], "stance": [0, 0]}
        img = self.draw(hidden, trail_y, trail_z)
        u = max(1.0, self.scale * 0.006)
        order = sorted(range(len(geom["legs"])), key=lambda n: geom["legs"][n][2])  # flight legs first
        for n in order:
            (hy, hz), (fy, fz), stance = geom["legs"][n]
            color = TRIPOD[geom["tripod"][n]]
            (hc, hr), (fc, fr) = self._px(hy, hz, y), self._px(fy, fz, y)
            w = 1.6 * u if stance else 0.8 * u
            self._segment(img, float(hc), float(hr), float(fc), float(fr), w, color)
            self._segment(img, float(fc), float(fr), float(fc), float(fr), w + 1.2 * u, color)
        (ay, az), (by, bz) = geom["bar"]
        (ac, ar), (bc, br) = self._px(ay, az, y), self._px(by, bz, y)
        self._segment(img, float(ac), float(ar), float(bc), float(br), 2.2 * u, BODY)
        for hy, hz in geom["hips"]:
            c, r = self._px(hy, hz, y)
            self._segment(img, float(c), float(r), float(c), float(r), 1.0 * u, HIP)
        c, r = self._px(y, z, y)
        self._segment(img, float(c), float(r), float(c), float(r), 1.2 * u, COM)
        return img


def frames(tr: dict, width: int, height: int, fps: int) -> list[np.ndarray]:
    """One frame per sample of ``tr`` (every ``1 / fps`` s), the COM's last ``TRAIL_SECONDS`` as the trail."""
    r = PitchingRenderer(width, height, tr["leg_length"])
    ys = np.array([s["y"] for s in tr["samples"]])
    zs = np.array([s["z"] for s in tr["samples"]])
    keep = max(2, int(round(TRAIL_SECONDS * fps)))
    out = []
    for k in range(len(tr["samples"])):
        lo = max(0, k + 1 - keep)
        out.append(r.draw_pitching(geometry(tr, k), ys[lo : k + 1], zs[lo : k + 1]))
    return out


__all__ = ["HIP", "TRAIL", "PitchingRenderer", "bar_endpoints", "frames", "geometry", "trace"]

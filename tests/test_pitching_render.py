"""`rhex-gym render --config configs/pitching.toml` (issue 25): the pitching body drawn as a bar of
[body].length with three hips per tripod, from the core's multi-stride trace at real time."""

import math
import pathlib

import numpy as np
import pytest

from rhex_gym import ConfigError, analysis, pitching_render
from rhex_gym.envs.render import BODY

ROOT = pathlib.Path(__file__).resolve().parents[1]
PITCHING = ROOT / "configs" / "pitching.toml"
FPS = 25


@pytest.fixture(scope="module")
def walk():
    return pitching_render.trace(str(PITCHING), "medium_walking", 1, 3, FPS)


def test_the_trace_is_the_bodys_geometry_at_real_time(walk):
    tr = walk
    L, d, l0 = tr["body"]["length"], tr["body"]["hip_spacing"], tr["leg_length"]
    assert (L, d) == (0.53, 0.20) and tr["start"] == "periodic gait" and tr["end"] == "completed"
    assert tr["strides"] == 3
    t = np.array([s["t"] for s in tr["samples"]])
    assert np.allclose(np.diff(t), 1.0 / FPS, atol=1e-12)  # one sample per frame: real time
    period = analysis.analyze("medium_walking", config=str(PITCHING))["stride_period"]
    assert 3 * period - 1.0 / FPS <= t[-1] <= 3 * period
    pitched = 0.0
    for k, s in enumerate(tr["samples"]):
        c, n = math.cos(s["theta"]), math.sin(s["theta"])
        g = pitching_render.geometry(tr, k)
        front, rear = g["bar"]
        assert front == pytest.approx((s["y"] + L / 2 * c, s["z"] + L / 2 * n), abs=1e-12)
        assert rear == pytest.approx((s["y"] - L / 2 * c, s["z"] - L / 2 * n), abs=1e-12)
        # The core's hips are at +d, 0, -d along the body.
        for off, hip in zip((d, 0.0, -d), s["hips"]):
            assert hip == pytest.approx([s["y"] + off * c, s["z"] + off * n], abs=1e-12)
        for hip, foot, stance in g["legs"]:
            reach = math.dist(hip, foot)
            if stance:  # pinned on the flat ground, the spring compressed (never longer than at rest)
                assert abs(foot[1]) < 1e-12 and reach <= l0 + 1e-9
            else:  # at rest length along its hip angle
                assert reach == pytest.approx(l0, abs=1e-12)
        pitched = max(pitched, abs(s["theta"]))
    assert pitched > 1e-3


def test_frames_draw_the_bar_where_the_trace_puts_it(walk):
    frames = pitching_render.frames(walk, 480, 240, FPS)
    assert len(frames) == len(walk["samples"])
    r = pitching_render.PitchingRenderer(480, 240, walk["leg_length"])
    for k in (0, len(frames) // 2, len(frames) - 1):
        g = pitching_render.geometry(walk, k)
        y = g["com"][0]
        for end in g["bar"]:  # just inside each end, and not beyond it
            inside = tuple(0.95 * e + 0.05 * c for e, c in zip(end, g["com"]))
            col, row = r._px(*inside, y)
            assert tuple(frames[k][int(round(float(row))), int(round(float(col)))]) == BODY, (k, end)
        far = tuple(2.0 * e - c for e, c in zip(g["bar"][0], g["com"]))  # as far beyond the front end
        col, row = r._px(*far, y)
        if 0 <= row < 240 and 0 <= col < 480:
            assert tuple(frames[k][int(round(float(row))), int(round(float(col)))]) != BODY


def test_the_command_writes_the_gif_and_refuses_the_point_models_flags(cli, tmp_path):
    out = tmp_path / "p.gif"
    p = cli("render", "--config", str(PITCHING), "--gait", "medium_walking", "--strides", "2", "--settle", "0",
            "--no-mp4", "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert "pitching body" in p.stdout and out.stat().st_size > 1000
    from PIL import Image

    with Image.open(out) as im:
        assert im.n_frames >= 2 * 0.8 * FPS - 1
    for flag in (["--step", "0.02"], ["--step-ahead", "0.5"], ["--seed", "3"]):
        bad = cli("render", "--config", str(PITCHING), *flag, "--out", str(tmp_path / "x.gif"))
        assert bad.returncode != 0 and flag[0] in bad.stderr and "plant.body" in bad.stderr, bad.stderr
        assert not (tmp_path / "x.gif").exists()
    with pytest.raises(ConfigError, match="plant.body"):
        pitching_render.trace(None, "jogging", 0, 1, FPS)

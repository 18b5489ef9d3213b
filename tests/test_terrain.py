"""Terrain from Python (issue 16): the env's terrain kwargs, rough ground in info, the observation and
render(), the `rough` condition of `baselines` and `evaluate`, and `rhex-gym terrain`."""

import json

import gymnasium as gym
import numpy as np
import pytest

import rhex_gym  # noqa: F401
from rhex_gym import ConfigError
from rhex_gym.cli import main
from rhex_gym.envs import RHexSLIPVectorEnv

ENV = "RHexSLIP-v0"
ROUGH = {"terrain_height_std": (0.005, 0.015), "terrain_patch_length": (0.15, 0.4)}


def run(env, n, gait="jogging"):
    a = env.unwrapped.physical_to_action(gait) if hasattr(env, "unwrapped") else None
    out = []
    for _ in range(n):
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, info))
        if term or trunc:
            break
    return out


def test_a_step_in_the_plant_config_moves_the_footholds_up():
    env = gym.make(ENV, config={"terrain": {"kind": "step", "at": 0.5, "height": 0.03}})
    env.reset(seed=0)
    steps = run(env, 12)
    grounds = [info["td_ground"] for _, info in steps]
    assert grounds[0] == 0.0 and grounds[-1] == pytest.approx(0.03)
    names = env.unwrapped.obs_names
    change = [obs[names.index("td_ground_change")] for obs, _ in steps]
    assert sum(c != 0.0 for c in change) >= 1 and max(change) == pytest.approx(0.03)
    assert all(obs[names.index("ground_ahead")] == 0.0 for obs, _ in steps), "no terrain sensor by default"


def test_rough_ground_is_the_same_in_the_single_and_the_vector_env():
    single = gym.make(ENV, **ROUGH)
    obs, info = single.reset(seed=7)
    assert 0.005 <= info["terrain_height_std"] <= 0.015
    single_steps = run(single, 20)
    vec = RHexSLIPVectorEnv(3, **ROUGH)
    vobs, vinfo = vec.reset(seed=5)  # env 2 is seeded 7
    np.testing.assert_array_equal(vobs[2], obs)
    a = single.unwrapped.physical_to_action("jogging")
    for o, i in single_steps:
        vobs, _, vterm, vtrunc, vinfo = vec.step(np.tile(a, (3, 1)))
        np.testing.assert_array_equal(vobs[2], o)
        assert vinfo["td_ground"][2] == i["td_ground"]
    assert any(i["td_ground"] != 0.0 for _, i in single_steps)


def test_the_terrain_sensor_option_puts_the_next_foothold_in_the_observation():
    env = gym.make(ENV, terrain_sensor=True, **ROUGH)
    env.reset(seed=3)
    names = env.unwrapped.obs_names
    seen = 0
    for obs, info in run(env, 30):
        assert obs[names.index("ground_ahead")] == pytest.approx(info["next_ground"] - info["td_ground"], abs=1e-7)
        seen += info["next_ground"] != info["td_ground"]
    assert seen > 0


def test_bad_terrain_is_a_config_error_naming_field_value_and_range():
    with pytest.raises(ConfigError, match=r"terrain\.height = 0\.5 is outside the allowed range \[-0\.17, 0\.17\]"):
        gym.make(ENV, config={"terrain": {"kind": "step", "height": 0.5}})
    with pytest.raises(ConfigError, match=r"task\.terrain\.at = 0\.1"):
        gym.make(ENV, terrain={"kind": "step", "at": 0.1, "height": 0.01})
    with pytest.raises(ConfigError, match="terrain_height_std"):
        gym.make(ENV, terrain_height_std=(0.0, 0.5))
    with pytest.raises(ConfigError, match="kind"):
        gym.make(ENV, terrain={"kind": "hills"})


def test_render_draws_the_ground_profile():
    env = gym.make(ENV, render_mode="rgb_array", config={"terrain": {"kind": "step", "at": 0.4, "height": 0.05}})
    env.reset(seed=0)
    flat = gym.make(ENV, render_mode="rgb_array")
    flat.reset(seed=0)
    # Before the step both grounds look the same: the riser is out of view.
    img, img_flat = env.render(), flat.render()
    assert img.shape == img_flat.shape == (320, 480, 3)
    run(env, 3)
    run(flat, 3)
    diff = np.any(env.render() != flat.render(), axis=2)
    assert diff[200:].sum() > 500, "the raised tread is drawn"


def test_rough_condition_in_baselines(tmp_path):
    from rhex_gym.rl.config import CONDITIONS, condition_kwargs, load_domain

    assert "rough" in CONDITIONS
    assert condition_kwargs(load_domain(None), "rough") == ROUGH
    out = tmp_path / "b"
    assert main(["baselines", "--conditions", "rough", "--episodes", "2", "--strides", "20", "--out", str(out),
                 "--no-plot", "--no-progress"]) == 0
    res = json.loads((out / "benchmark.json").read_text())
    assert {r["condition"] for r in res["rows"]} == {"rough"}


def test_terrain_cli_json(capsys, tmp_path):
    assert main(["terrain", "--gait", "running", "--tolerance", "0.001", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["schema"] == "rhex-gym.terrain/1"
    (g,) = r["gaits"]
    assert g["gait"] == "running" and g["periodic"] and len(g["dp_dh"]) == len(g["labels"]) == 3
    for side in ("down", "up"):
        a, b = g[f"max_step_{side}"], g[f"max_step_{side}_half_tol"]
        assert a is not None and abs(a - b) <= 0.001
    rec = g["recovery"]
    assert rec["step"] == -0.03 and len(rec["t"]) == len(rec["ground"]) > 10
    assert main(["terrain", "--gait", "running", "--tolerance", "0.001", "--plot", str(tmp_path)]) == 0
    assert (tmp_path / "terrain_recovery.png").stat().st_size > 10_000
    assert main(["terrain", "--gait", "running", "--tolerance", "1.0"]) == 2

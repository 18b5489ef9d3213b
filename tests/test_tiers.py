"""The numerics tiers from Python (`[plant] numerics`, the envs' ``numerics`` kwarg): the defaults (env
tier in BatchSim and the envs, unless the config names one), the kwarg's precedence and errors, the
tiers' results close but not equal, and determinism across batch sizes and threads in each tier.
The stride-map contract itself is tests/tiers.rs."""

import json
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import rhex_gym  # noqa: F401  (registers RHexSLIP-v0)
from rhex_gym import BatchSim, ConfigError
from rhex_gym.envs.rhex_slip import RHexSLIPEnv
from rhex_gym.envs.spaces import ACTION_NAMES, DEFAULT_ACTION_BOUNDS
from rhex_gym.envs.vector import RHexSLIPVectorEnv

ROOT = Path(__file__).resolve().parents[1]


def tier(sim: BatchSim) -> str | None:
    return json.loads(sim.config_json)["plant"]["numerics"]


def box_actions(n, strides, seed):
    rng = np.random.default_rng(seed)
    lo = np.array([DEFAULT_ACTION_BOUNDS[k][0] for k in ACTION_NAMES])
    hi = np.array([DEFAULT_ACTION_BOUNDS[k][1] for k in ACTION_NAMES])
    return rng.uniform(lo, hi, size=(strides, n, 6))


def rollout(sim, acts):
    out = [sim.reset()[0].astype(np.float64)]
    for a in acts:
        obs, rew, term, trunc, info = sim.step(a)
        out.append(np.concatenate([obs.astype(np.float64), rew[:, None], info["reason"][:, None]], axis=1))
        done = term | trunc
        if done.any():
            out.append(sim.reset(mask=done.tolist())[0].astype(np.float64))
    return out


def test_the_rust_tests_sample_the_envs_action_box():
    # tests/tiers.rs and examples/tiers.rs draw their random gaits from src/tiers.rs ACTION_BOX.
    text = (ROOT / "src" / "tiers.rs").read_text()
    m = re.search(r"pub const ACTION_BOX: \[\(f64, f64\); 6\] = \[(.*?)\];", text, re.S)
    assert m, "ACTION_BOX not found in src/tiers.rs"
    pairs = [tuple(float(v) for v in p.split(",")) for p in re.findall(r"\(([^()]*)\)", m.group(1))]
    assert pairs == [tuple(DEFAULT_ACTION_BOUNDS[k]) for k in ACTION_NAMES]


def test_an_env_steps_in_the_env_tier_unless_told_otherwise():
    assert tier(BatchSim(1)) == "env"
    assert tier(BatchSim(1, config={"plant": {"numerics": "analysis"}})) == "analysis"
    assert tier(RHexSLIPEnv()._sim) == "env"
    assert tier(RHexSLIPEnv(numerics="analysis")._sim) == "analysis"
    # The kwarg wins over the config's key; None keeps the config's.
    assert tier(RHexSLIPEnv(config={"plant": {"numerics": "analysis"}}, numerics="env")._sim) == "env"
    assert tier(RHexSLIPEnv(config={"plant": {"numerics": "analysis"}})._sim) == "analysis"
    assert tier(RHexSLIPVectorEnv(num_envs=2, numerics="analysis")._sim) == "analysis"
    assert tier(gym.make("RHexSLIP-v0", numerics="analysis").unwrapped._sim) == "analysis"
    # A TOML path with the kwarg: the file's other keys are kept.
    sim = RHexSLIPEnv(config=str(ROOT / "configs" / "slip.toml"), numerics="analysis")._sim
    assert tier(sim) == "analysis"
    assert json.loads(sim.config_json)["plant"]["torque"] == "off"


@pytest.mark.parametrize("bad", ["fast", 1, "ENV"])
def test_a_bad_tier_is_named(bad):
    with pytest.raises(ConfigError, match="numerics"):
        RHexSLIPEnv(numerics=bad)
    with pytest.raises(ConfigError, match="numerics"):
        BatchSim(1, config={"plant": {"numerics": bad}})


def test_the_tiers_differ_below_float32_resolution():
    acts = box_actions(8, 3, seed=4)
    a = rollout(BatchSim(8, seed=3, config={"plant": {"numerics": "analysis"}}), acts)
    e = rollout(BatchSim(8, seed=3), acts)
    assert len(a) == len(e)
    worst, compared = 0.0, 0
    for x, y in zip(a, e):
        if x.shape[1] == len(BatchSim.obs_names):  # a reset's observations
            rows = np.ones(len(x), dtype=bool)
        else:
            # The same ends; a fall's state is taken at the step that finds it, which differs by tier.
            np.testing.assert_array_equal(x[:, -1], y[:, -1])
            rows = x[:, -1] == 0
        d = np.abs(x[rows] - y[rows]) / np.maximum(np.abs(x[rows]), 1.0)
        worst, compared = max(worst, float(d.max(initial=0.0))), compared + int(rows.sum())
    assert compared > 30
    assert worst < 1e-6, worst
    # Not the same numerics under two names.
    assert any(not np.array_equal(x, y) for x, y in zip(a, e))


@pytest.mark.parametrize("numerics", ["env", "analysis"])
def test_each_tier_is_deterministic_across_threads_and_batch_sizes(numerics):
    cfg = {"plant": {"numerics": numerics}}
    acts = box_actions(9, 6, seed=5)
    runs = [rollout(BatchSim(9, seed=7, config=cfg, num_threads=t), acts) for t in (1, 2, 4)]
    for other in runs[1:]:
        for x, y in zip(runs[0], other):
            np.testing.assert_array_equal(x, y)
    # Env i of a batch of 9 equals env i of a batch of 4 (seeds seed + i) while no reset intervenes.
    first = BatchSim(9, seed=7, config=cfg, num_threads=2)
    small = BatchSim(4, seed=7, config=cfg, num_threads=1)
    np.testing.assert_array_equal(first.reset()[0][:4], small.reset()[0])
    for a in acts[:2]:
        np.testing.assert_array_equal(first.step(a)[0][:4], small.step(a[:4])[0])

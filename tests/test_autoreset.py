"""Autoreset inside the core's batch step (``BatchSim.step_autoreset``) against the Python autoreset it
replaced: a step of the core followed by a second call that resets the ended envs. That path is kept
here as the reference (``StepThenReset``, ``SB3StepThenReset``: the vector env's and the SB3 VecEnv's
step as they were), and both are run side by side on seeded random actions with many episode ends
(falls under uniform actions, short time limits, perturbations, domain randomisation), compared bit
for bit: observations, rewards, flags, final observations and infos, and the SB3 reset infos. Then
determinism: env i of a batch equals a batch of one seeded with seed + i, whatever the thread count.

The reference classes repeat, on purpose, code that the package no longer has: they are the old
behaviour frozen as the oracle, so they must not be refactored onto the code under test."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import rhex_gym  # noqa: F401
from rhex_gym import BatchSim
from rhex_gym.envs import spaces as rspaces
from rhex_gym.envs.vector import RHexSLIPVectorEnv

N = 7
STEPS = 60
# Perturbations and domain randomisation draw from each env's stream at resets and strides, so a reset
# drawn out of order would show; a short limit gives truncations beside the falls of uniform actions.
KWARGS = dict(
    perturbation_probability=0.3,
    perturbation_speed=0.3,
    c=(10.0, 25.0),
    mass=(6.3, 7.7),
    clock_jitter=(0.0, 0.02),
    lo_rule={"vertical_force": 0.7, "leg_force": 0.3},
    max_episode_steps=6,
)


class StepThenReset(RHexSLIPVectorEnv):
    """The vector env's step before the core reset the ended envs itself: ``BatchSim.step``, then
    ``BatchSim.reset`` of the ended envs (the reference implementation)."""

    def step(self, actions):
        a = rspaces.float_actions(actions, "actions")
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            ended = self._autoreset.copy()
            a = np.where(ended[:, None], 0.0, a)
        else:
            ended = np.zeros(self.num_envs, dtype=np.bool_)
        gaits = rspaces.action_to_physical(a, (self._low, self._high))
        obs, reward, terminated, truncated, info = self._sim.step(gaits)
        self._clip(obs)
        done = terminated | truncated
        extra = {}
        if self.autoreset_mode == AutoresetMode.NEXT_STEP and ended.any():
            r_obs, r_info = self._reset_envs([None] * self.num_envs, ended, {})
            obs[ended] = r_obs[ended]
            for key, v in info.items():
                v[ended] = r_info[key][ended]
            reward[ended] = 0.0
            terminated[ended] = False
            truncated[ended] = False
            done = terminated | truncated
        elif self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(done):
                final_obs[i] = obs[i].copy()
            final_info = {}
            for key, v in info.items():
                final_info[key] = np.where(done, v, 0.0)
                final_info[f"_{key}"] = done.copy()
            extra = {"final_obs": final_obs, "_final_obs": done.copy(), "final_info": final_info,
                     "_final_info": done.copy()}
            r_obs, r_info = self._reset_envs([None] * self.num_envs, done, {})
            obs[done] = r_obs[done]
            for key, v in info.items():
                v[done] = r_info[key][done]
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            self._autoreset = done
        out = self._vector_info(info, None)
        out.update(extra)
        return obs, reward, terminated, truncated, out


def assert_same(a, b, where):
    """Bit-identical values of the same types: arrays (dtype, shape, bits), dicts, object arrays, scalars."""
    if isinstance(a, (tuple, list)):
        assert type(a) is type(b) and len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{k}]")
    elif isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), (where, set(a) ^ set(b))
        for k in a:
            assert_same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, np.ndarray) and a.dtype == object:
        assert isinstance(b, np.ndarray) and b.dtype == object and a.shape == b.shape, where
        for i, (x, y) in enumerate(zip(a, b)):
            assert (x is None) == (y is None), (where, i)
            if x is not None:
                assert_same(x, y, f"{where}[{i}]")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape, (where, a.dtype, b.dtype)
        assert a.tobytes() == b.tobytes(), (where, a, b)
    else:
        assert type(a) is type(b) and (a == b or (a != a and b != b)), (where, a, b)


def uniform_actions(seed):
    rng = np.random.default_rng(seed)
    jog = rspaces.physical_to_action("jogging")
    while True:
        # Mostly uniform over the box (many falls), with runs near jogging so that episodes also reach
        # the time limit; NaN rows are never sent (the reference ignores them no better).
        if rng.random() < 0.5:
            yield rng.uniform(-1.0, 1.0, (N, 6)).astype(np.float32)
        else:
            yield np.clip(jog + rng.normal(0.0, 0.05, (N, 6)), -1, 1).astype(np.float32)


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_env_core_autoreset_equals_the_python_autoreset(mode):
    ours = gym.make_vec("RHexSLIP-v0", num_envs=N, autoreset_mode=mode, num_threads=2, **KWARGS)
    ref = StepThenReset(num_envs=N, autoreset_mode=mode, num_threads=1, **KWARGS)
    assert_same(ours.reset(seed=5), ref.reset(seed=5), "reset")
    assert ours.unwrapped._core_autoreset()
    actions = uniform_actions(1)
    ended = truncs = resets_in_step = 0
    for t in range(STEPS):
        a = next(actions)
        r1, r2 = ours.step(a), ref.step(a)
        for k, (x, y) in enumerate(zip(r1, r2)):
            assert_same(x, y, f"step {t}, item {k}")
        ended += int((r1[2] | r1[3]).sum())
        truncs += int((r1[3] & ~r1[2]).sum())
        resets_in_step += int("final_obs" in r1[4])
    # Many ends of both kinds, and (SAME_STEP) many steps that reset within them.
    assert ended >= 40 and truncs >= 5, (ended, truncs)
    if mode == AutoresetMode.SAME_STEP:
        assert resets_in_step >= 20
    # The state after the run is the same too: the next reset draws the same episode.
    assert_same(ours.unwrapped.get_state()["autoreset"], ref.get_state()["autoreset"], "autoreset flags")
    assert_same(ours.reset(), ref.reset(), "reset after the run")


def test_sb3_vec_env_core_autoreset_equals_the_python_autoreset():
    pytest.importorskip("stable_baselines3")
    from rhex_gym.sb3_vec_env import RHexSLIPVecEnv

    class SB3StepThenReset(RHexSLIPVecEnv):
        """The SB3 VecEnv's step before the core reset the ended envs: through the vector env's Gymnasium
        step (``StepThenReset``) and its info dict."""

        def __init__(self, **kw):
            super().__init__(**kw)
            self.vector_env = StepThenReset(autoreset_mode=AutoresetMode.SAME_STEP, **kw)

        def step_wait(self):
            obs, reward, terminated, truncated, info = self.vector_env.step(self._actions)
            self._actions = None
            dones = terminated | truncated
            everyone = np.ones(self.num_envs, dtype=np.bool_)
            step_info = {k: v for k, v in info.items() if not k.startswith("_") and not k.startswith("final_")}
            infos = split(step_info, everyone)
            if dones.any():
                final = {k: v for k, v in info["final_info"].items() if not k.startswith("_")}
                for j, d in zip(np.flatnonzero(dones).tolist(), split(final, dones)):
                    self.reset_infos[j] = infos[j]
                    infos[j] = d
                    infos[j]["terminal_observation"] = info["final_obs"][j]
            for i in range(self.num_envs):
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            return obs, reward.astype(np.float32), dones, infos

    def split(info, mask):
        keys = [k for k in info if not k.startswith("_")]
        rows = np.stack([info[k][mask] for k in keys], axis=1).tolist()
        return [dict(zip(keys, row)) for row in rows]

    ours = RHexSLIPVecEnv(num_envs=N, num_threads=2, **KWARGS)
    ref = SB3StepThenReset(num_envs=N, num_threads=1, **KWARGS)
    ours.seed(9)
    ref.seed(9)
    assert_same(ours.reset(), ref.reset(), "reset")
    assert_same(ours.reset_infos, ref.reset_infos, "reset_infos")
    actions = uniform_actions(2)
    ended = 0
    for t in range(STEPS):
        a = next(actions)
        r1, r2 = ours.step(a), ref.step(a)
        for k in range(3):
            assert_same(r1[k], r2[k], f"step {t}, item {k}")
        assert len(r1[3]) == len(r2[3]) == N
        for i, (d1, d2) in enumerate(zip(r1[3], r2[3])):
            assert_same(d1, d2, f"step {t}, infos[{i}]")
        assert_same(ours.reset_infos, ref.reset_infos, f"step {t}, reset_infos")
        ended += int(r1[2].sum())
    assert ended >= 40


def test_next_step_reset_rows_ignore_their_actions_and_are_not_checked():
    sim = BatchSim(3, seed=4, num_threads=1, task={"max_strides": 1})
    sim.reset()
    jog = np.tile(rspaces.physical_gait("jogging"), (3, 1))
    first = sim.step_autoreset(jog, "next_step")
    assert first[2].tolist() == [False] * 3 and first[3].tolist() == [True] * 3  # a 1-stride limit
    bad = jog.copy()
    bad[1] = np.nan  # env 1 resets instead of stepping: its row is ignored
    obs, reward, term, trunc, table, final_mask, _, _ = sim.step_autoreset(bad, "next_step", [False, True, False])
    assert reward[1] == 0.0 and not term[1] and not trunc[1] and not final_mask.any()
    strides = table[list(BatchSim.info_rows).index("strides")]
    assert strides.tolist() == [1.0, 0.0, 1.0]  # finished envs repeat their last stride; env 1 restarted
    with pytest.raises(rhex_gym.ActionError, match=r"actions\[0\]\.t_c = NaN"):
        sim.step_autoreset(bad[[1, 0, 2]], "next_step", [False, True, False])
    with pytest.raises(rhex_gym.ConfigError, match="autoreset"):
        sim.step_autoreset(jog, "sometimes")
    with pytest.raises(rhex_gym.ConfigError, match="reset_mask"):
        sim.step_autoreset(jog, "same_step", [True, False, False])
    with pytest.raises(rhex_gym.ConfigError, match="mask has 2 entries"):
        sim.step_autoreset(jog, "next_step", [True, False])


@pytest.mark.parametrize("mode", ["next_step", "same_step"])
def test_core_autoreset_is_the_same_whatever_the_batch_size_and_threads(mode):
    """Env i of a batch of 5 seeded s (2 threads) equals a batch of one seeded s + i, step for step, under
    its own actions, through the ends and resets of its episodes."""
    n, seed = 5, 31
    task = {"max_strides": 4, "perturbation": {"probability": 0.3, "speed": [-0.3, 0.3]},
            "domain": {"c": [10.0, 25.0], "clock_jitter": [0.0, 0.02]}}
    big = BatchSim(n, seed=seed, num_threads=2, task=task)
    singles = [BatchSim(1, seed=seed + i, num_threads=1, task=task) for i in range(n)]
    big.reset()
    for s in singles:
        s.reset()
    rng = np.random.default_rng(3)
    low, high = rspaces.action_bounds()
    pending = np.zeros(n, dtype=np.bool_)
    ended = 0
    for t in range(40):
        gaits = rspaces.action_to_physical(rng.uniform(-1, 1, (n, 6)), (low, high))
        mask = pending.tolist() if mode == "next_step" and pending.any() else None
        out = big.step_autoreset(gaits, mode, mask)
        for i, s in enumerate(singles):
            one = s.step_autoreset(gaits[i : i + 1], mode, None if mask is None else [mask[i]])
            for k, (x, y) in enumerate(zip(out, one)):
                col = x[:, i : i + 1] if k in (4, 7) else x[i : i + 1]
                assert col.tobytes() == y.tobytes(), (t, i, k)
        pending = out[2] | out[3]
        ended += int(pending.sum())
    assert ended >= 20

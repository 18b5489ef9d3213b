"""rhex-gym train: config parsing (rl-zoo3-style YAML, domain specs; no SB3 needed), and checkpoint/resume
(an interrupted run resumes, its step count continues, and it ends bit-identical to an uninterrupted run;
needs the sb3 extra)."""

import json
import pathlib

import numpy as np
import pytest
import yaml

from rhex_gym import ConfigError
from rhex_gym.rl import config as C

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _write(tmp_path, data, name="cfg.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def test_shipped_ppo_config_parses():
    cfg = C.load_train_config(ROOT / "configs" / "ppo.yaml")
    assert cfg.algo == "ppo" and cfg.n_envs == 32 and cfg.n_timesteps == 1_000_000
    assert cfg.normalize == {"norm_obs": True, "norm_reward": True}
    assert cfg.policy_kwargs["net_arch"] == [64, 64] and "activation_fn" not in cfg.policy_kwargs
    assert cfg.algo_kwargs["n_steps"] == 64 and cfg.algo_kwargs["learning_rate"] == pytest.approx(3e-4)
    # the condition (perturbations + domain randomisation) and the task overrides reach the env kwargs
    assert cfg.env_kwargs["perturbation_probability"] == 0.1
    assert cfg.env_kwargs["c"] == (10.0, 25.0)
    assert cfg.env_kwargs["lo_rule"] == {"vertical_force": 0.7, "leg_force": 0.3}
    assert cfg.env_kwargs["target_speed"] == (0.3, 0.7) and cfg.env_kwargs["speed_weight"] == 2.0
    assert not any(k in cfg.algo_kwargs for k in C.ZOO_KEYS)


def test_shipped_sac_config_parses():
    cfg = C.load_train_config(ROOT / "configs" / "sac.yaml")
    assert cfg.algo == "sac" and cfg.normalize is not None


def test_domain_file_equals_builtin_default():
    assert C.load_domain(ROOT / "configs" / "domain_default.yaml") == C.load_domain(None)


def test_conditions():
    d = C.load_domain(None)
    assert C.condition_kwargs(d, "nominal") == {}
    assert set(C.condition_kwargs(d, "perturbed")) == set(C.PERTURBATION_KEYS)
    dr = C.condition_kwargs(d, "perturbed_dr")
    assert dr["mass"] == (6.3, 7.7) and dr["perturbation_speed"] == 0.4
    assert C.condition_kwargs(d, "strong")["perturbation_speed"] == 0.8
    with pytest.raises(ConfigError, match="unknown"):
        C.condition_kwargs(d, "windy")


def test_numbers_from_yaml_strings_and_defaults(tmp_path):
    p = _write(tmp_path, {"RHexSLIP-v0": {"n_timesteps": "2e5", "learning_rate": "1e-3", "normalize": False}})
    cfg = C.load_train_config(p)
    assert cfg.n_timesteps == 200_000 and cfg.algo_kwargs["learning_rate"] == 1e-3 and cfg.normalize is None
    assert cfg.condition == "perturbed_dr" and cfg.max_episode_steps == 200


@pytest.mark.parametrize(
    "data, match",
    [
        ({"CartPole-v1": {}}, "no section 'RHexSLIP-v0'"),
        ({"RHexSLIP-v0": {"policy_kwargs": "dict(net_arch=[64, 64])"}}, "not evaluated"),
        ({"RHexSLIP-v0": {"policy_kwargs": {"activation_fn": "nn.ReLU"}}}, "not evaluated"),
        ({"RHexSLIP-v0": {"policy_kwargs": {"activation_fn": "swish"}}}, "activation_fn"),
        ({"RHexSLIP-v0": {"normalize": "{'norm_obs': True}"}}, "not evaluated"),
        ({"RHexSLIP-v0": {"normalize": {"norm_everything": True}}}, "unknown keys"),
        ({"RHexSLIP-v0": {"n_envs": 0}}, "n_envs"),
        ({"RHexSLIP-v0": {"n_envs": 2.5}}, "integer"),
        ({"RHexSLIP-v0": {"policy": "CnnPolicy"}}, "MlpPolicy"),
        ({"RHexSLIP-v0": {"frame_stack": 4}}, "not supported"),
        ({"RHexSLIP-v0": {}, "rhex_gym": {"algo": "dqn"}}, "algo"),
        ({"RHexSLIP-v0": {}, "rhex_gym": {"colour": "red"}}, "unknown keys"),
        ({"RHexSLIP-v0": {}, "rhex_gym": {"condition": "windy"}}, "condition"),
        ({"RHexSLIP-v0": {}, "rhex_gym": {"env_kwargs": {"gravity": 3}}}, "unknown keys"),
        ({"RHexSLIP-v0": {}, "rhex_gym": {"env_kwargs": {"target_speed": [1.0]}}}, "env_kwargs"),
    ],
)
def test_bad_configs_name_the_key(tmp_path, data, match):
    with pytest.raises(ConfigError, match=match):
        C.load_train_config(_write(tmp_path, data))


def test_bad_domain_specs(tmp_path):
    with pytest.raises(ConfigError, match="unknown keys"):
        C.load_domain(_write(tmp_path, {"randomisation": {"gravity": [9, 10]}}, "d.yaml"))
    with pytest.raises(ConfigError, match="unknown sections"):
        C.load_domain(_write(tmp_path, {"weather": {}}, "d.yaml"))
    with pytest.raises(ConfigError):
        C.load_domain(_write(tmp_path, {"randomisation": {"c": [25.0, 10.0, 3.0]}}, "d.yaml"))


def test_train_without_sb3_or_config_is_a_clean_error(tmp_path):
    from rhex_gym.cli import main

    assert main(["train", "--out", str(tmp_path / "r")]) == 2


# -- checkpoints as a trust boundary (no SB3 needed) ----------------------------------------------------


class _Evil:
    """Unpickling this writes a file: the stand-in for a malicious checkpoint."""

    def __init__(self, path):
        self.path = path

    def __reduce__(self):
        return (pathlib.Path.write_text, (self.path, "unpickled"))


def test_a_checkpoint_with_a_wrong_checksum_is_refused_before_anything_is_unpickled(tmp_path):
    import hashlib
    import pickle

    from rhex_gym.rl import checkpoint as ck
    from rhex_gym.rl import training

    marker = tmp_path / "written_by_the_payload"
    payload = pickle.dumps(_Evil(marker))
    run = tmp_path / "run"
    run.mkdir()
    files = {"model": "model_1.zip", "state": "state_1.json", "replay": "replay_1.pkl"}
    for name in files.values():
        (run / name).write_bytes(payload)
    rec = {"format": ck.FORMAT, "num_timesteps": 1, "files": files, "sha256": {k: "0" * 64 for k in files},
           "algo": "sac", "seed": 0}
    (run / ck.CHECKPOINT).write_text(json.dumps(rec))
    with pytest.raises(ConfigError, match="checksum"):
        training.load_policy(run)
    with pytest.raises(ConfigError, match="checksum"):
        ck.load_bytes(run, ck.read(run))
    assert not marker.exists()
    # With matching checksums the state file is still only parsed as JSON: the pickle in it never runs.
    rec["sha256"] = {k: hashlib.sha256(payload).hexdigest() for k in files}
    (run / ck.CHECKPOINT).write_text(json.dumps(rec))
    data = ck.load_bytes(run, ck.read(run))
    with pytest.raises(ConfigError, match="not valid JSON"):
        ck.load_state(data["state"])
    assert not marker.exists()
    # A file name in checkpoint.json cannot point outside the run directory.
    rec["files"]["state"] = "../state_1.json"
    (run / ck.CHECKPOINT).write_text(json.dumps(rec))
    with pytest.raises(ConfigError, match="must not leave the run directory"):
        ck.load_bytes(run, ck.read(run))
    pickle.loads(payload)  # the payload is live: the checks above are what kept it from running
    assert marker.read_text() == "unpickled"


def test_checkpoint_state_is_plain_data_that_round_trips_exactly():
    import random

    import numpy as np

    from rhex_gym.rl import checkpoint as ck

    rng = np.random.default_rng(1)
    state = {
        "f32": rng.normal(size=(3, 24)).astype(np.float32),
        "f64": np.array([np.pi, 1e-310, -0.0, np.inf]),
        "flags": np.array([True, False]),
        "numpy_rng": np.random.get_state(),
        "python_rng": random.getstate(),
        "generator": rng.bit_generator.state,
        "bytes": b"\x00\xff",
        "nested": [{"r": np.float64(1.5), "l": np.int64(3)}, None, "x"],
    }
    back = ck.decode(json.loads(json.dumps(ck.encode(state))))
    for k in ("f32", "f64", "flags"):
        assert back[k].dtype == state[k].dtype and back[k].tobytes() == state[k].tobytes()
    np.random.set_state(back["numpy_rng"])
    random.setstate(back["python_rng"])
    assert back["generator"] == state["generator"] and back["bytes"] == state["bytes"]
    assert back["nested"] == [{"r": 1.5, "l": 3}, None, "x"]
    with pytest.raises(TypeError, match="not plain data"):
        ck.encode({"obj": np.array([object()])})
    with pytest.raises(TypeError, match="not plain data"):
        ck.encode({"f": lambda: 0})
    with pytest.raises(ConfigError, match="malformed"):
        ck.decode({"__ndarray__": "|O", "shape": [1], "data": ""})


# -- SB3: checkpoints and resume ------------------------------------------------------------------------

TINY = {
    "RHexSLIP-v0": {
        "n_envs": 4, "n_timesteps": 1536, "policy": "MlpPolicy", "normalize": True, "n_steps": 64,
        "batch_size": 128, "n_epochs": 2, "policy_kwargs": {"net_arch": [16, 16], "log_std_init": -1.0},
    },
    "rhex_gym": {"condition": "perturbed_dr", "checkpoint_every": 256, "max_episode_steps": 50,
                 "env_kwargs": {"target_speed": [0.4, 1.0]}},
}


def test_interrupted_run_resumes_and_matches_an_uninterrupted_one(tmp_path):
    pytest.importorskip("stable_baselines3")
    import torch

    from rhex_gym.cli import main
    from rhex_gym.rl import checkpoint as ck
    from rhex_gym.rl import training

    cfg = _write(tmp_path, TINY)
    straight, broken = tmp_path / "straight", tmp_path / "broken"
    assert main(["train", "--config", str(cfg), "--out", str(straight), "--no-progress", "--seed", "3"]) == 0
    assert main(["train", "--config", str(cfg), "--out", str(broken), "--no-progress", "--seed", "3",
                 "--interrupt-at", "700"]) == 130
    rec = ck.read(broken)
    # the checkpoint written on interrupt is the last rollout boundary before step 700
    assert rec["num_timesteps"] == 512 and rec["seed"] == 3
    files = sorted(p.name for p in broken.iterdir())
    assert files == ["checkpoint.json", "config.yaml", "log.json", "model_512.zip", "state_512.json"]
    # a second run into the same directory without --resume refuses
    assert main(["train", "--config", str(cfg), "--out", str(broken), "--no-progress"]) == 2
    assert main(["train", "--resume", "--out", str(broken), "--no-progress"]) == 0
    log = json.loads((broken / "log.json").read_text())
    steps = [r["num_timesteps"] for r in log]
    assert steps == sorted(steps) and steps[-1] == 1536
    before = [r["num_timesteps"] for r in log if "resumed_from" not in r]
    after = [r["num_timesteps"] for r in log if r.get("resumed_from") == 512]
    assert len(before) + len(after) == len(log) and max(before) == 512 and min(after) > 512  # the count continues
    a, va, ra = training.load_policy(straight)
    b, vb, rb = training.load_policy(broken)
    assert ra["num_timesteps"] == rb["num_timesteps"] == 1536
    sa, sb = a.policy.state_dict(), b.policy.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa), "resumed run differs from the uninterrupted one"
    assert (va.obs_rms.mean == vb.obs_rms.mean).all() and va.obs_rms.count == vb.obs_rms.count
    # The learning curve too: the episode statistics after the resume are the uninterrupted run's, bit for bit.
    curve = lambda run: [(r["num_timesteps"], r["mean_episode_return"], r["mean_episode_length"])  # noqa: E731
                         for r in json.loads((run / "log.json").read_text())]
    assert curve(broken) == curve(straight)
    # Resuming a finished run (a sweep trial retried after its last checkpoint) succeeds and leaves it as it is.
    before = {f: (broken / f).read_bytes() for f in ("checkpoint.json", "log.json")}
    assert main(["train", "--resume", "--out", str(broken), "--no-progress"]) == 0
    assert before == {f: (broken / f).read_bytes() for f in before}


def test_checkpoint_files_are_verified(tmp_path):
    pytest.importorskip("stable_baselines3")
    from rhex_gym.cli import main
    from rhex_gym.rl import checkpoint as ck
    from rhex_gym.rl import training

    cfg = _write(tmp_path, {**TINY, "RHexSLIP-v0": {**TINY["RHexSLIP-v0"], "n_timesteps": 256}})
    run = tmp_path / "r"
    assert main(["train", "--config", str(cfg), "--out", str(run), "--no-progress"]) == 0
    rec = ck.read(run)
    model = run / rec["files"]["model"]
    model.write_bytes(model.read_bytes()[:-10])
    with pytest.raises(ConfigError, match="checksum"):
        training.load_policy(run)


def test_sac_trains_and_resumes(tmp_path):
    pytest.importorskip("stable_baselines3")
    from rhex_gym.cli import main
    from rhex_gym.rl import checkpoint as ck

    data = {
        "RHexSLIP-v0": {"n_envs": 4, "n_timesteps": 400, "policy": "MlpPolicy", "normalize": True,
                        "learning_starts": 100, "batch_size": 64, "train_freq": 8, "gradient_steps": 1,
                        "policy_kwargs": {"net_arch": [16, 16]}},
        "rhex_gym": {"algo": "sac", "checkpoint_every": 100, "max_episode_steps": 50},
    }
    cfg = _write(tmp_path, data)
    run = tmp_path / "sac"
    assert main(["train", "--config", str(cfg), "--out", str(run), "--no-progress", "--interrupt-at", "200"]) == 130
    n = ck.read(run)["num_timesteps"]
    assert 0 < n <= 200 and "replay" in ck.read(run)["files"]
    assert main(["train", "--resume", "--out", str(run), "--no-progress"]) == 0
    assert ck.read(run)["num_timesteps"] >= 400


def test_residual_config_is_checked():
    from rhex_gym.rl.config import parse_residual

    assert parse_residual(None) is None
    assert parse_residual({"base": "control:lqr"}) == {"base": "control:lqr", "scale": 0.3}
    for bad in ({"base": "pid"}, {"base": "control:lqr", "scale": 0.0}, {"scale": 0.3}, "control:lqr",
                {"base": "control:lqr", "gain": 1}):
        with pytest.raises(ConfigError, match="residual"):
            parse_residual(bad)


@pytest.mark.sb3
def test_a_zero_residual_is_its_baseline():
    pytest.importorskip("stable_baselines3")
    from rhex_gym.rl.policies import ConstantGait
    from rhex_gym.rl.residual import ResidualVecEnv
    from rhex_gym.sb3_vec_env import RHexSLIPVecEnv

    base = ConstantGait("running")
    plain, wrapped = RHexSLIPVecEnv(num_envs=3), ResidualVecEnv(RHexSLIPVecEnv(num_envs=3), base, 0.3)
    plain.seed(5)
    wrapped.seed(5)
    o1, o2 = plain.reset(), wrapped.reset()
    for _ in range(5):
        o1, r1, d1, _ = plain.step(base(o1))
        o2, r2, d2, _ = wrapped.step(np.zeros((3, 6), dtype=np.float32))
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
    # A nonzero residual changes the gait.
    o3, *_ = wrapped.step(np.ones((3, 6), dtype=np.float32))
    o4, *_ = plain.step(base(o1))
    assert not np.array_equal(o3, o4)

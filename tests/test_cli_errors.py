"""Bad input to the command line is a one-line error naming the flag, config key or file, the value and what
is allowed, with exit code 2 (argparse's for a flag, the CLI's for a ConfigError), before any work starts:
never a traceback. The commands run in-process (``rhex_gym.cli.main``), so these tests exercise the source
tree they were collected from."""

import inspect
import json
import pathlib
import shutil

import numpy as np
import pytest
import yaml

import rhex_gym
from rhex_gym import ConfigError, analysis
from rhex_gym.cli import main
from rhex_gym.commands import flags
from rhex_gym.rl import checkpoint as ck
from rhex_gym.rl import config as C

ROOT = pathlib.Path(__file__).resolve().parents[1]
SMALL_ATLAS = ["--x", "t_c:0.5:0.6:2", "--y", "phi_s:0.6:0.7:2"]


def refused(capsys, argv, *names):
    """Runs the CLI and checks the refusal: code 2, every one of ``names`` in a one-line message, no traceback."""
    code = main(list(argv))
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    for n in names:
        assert n in last, (n, last)
    return last


# -- flags ------------------------------------------------------------------------------------------------

FLAG_CASES = [
    (["atlas", *SMALL_ATLAS, "--threads", "-1"], ("--threads", "-1", "[1, 1024]")),
    (["atlas", *SMALL_ATLAS, "--threads", "0"], ("--threads", "0", "[1, 1024]")),
    (["terrain", "--threads", "0"], ("--threads", "0", "[1, 1024]")),
    (["baselines", "--threads", "0"], ("--threads", "[1, 1024]")),
    (["evaluate", "gait:jogging", "--threads", "2000"], ("--threads", "2000", "[1, 1024]")),
    (["train", "--threads", "0"], ("--threads", "[1, 1024]")),
    (["gaits", "--strides", "99999999999999999999"], ("--strides", "99999999999999999999", "[1, 1000000]")),
    (["gaits", "--strides", "many"], ("--strides", "'many'", "not an integer")),
    (["gaits", "--strides", "9" * 5000], ("--strides", "9" * 40 + "...", "[1, 1000000]")),
    (["attractor", "--strides", "5"], ("--strides", "5", "[10, 10000000]")),
    (["claims", "--strides", "0"], ("--strides", "[10, 10000000]")),
    (["baselines", "--seed", "-5"], ("--seed", "-5", "[0, 18446744073709551615]")),
    (["baselines", "--conditions", ""], ("--conditions", "names no conditions", "nominal")),
    (["baselines", "--conditions", " , "], ("--conditions", "names no conditions")),
    (["baselines", "--conditions", "nominal,windy"], ("--conditions", "windy", "perturbed_dr")),
    (["baselines", "--episodes", "0"], ("--episodes", "0", "[1, 1048576]")),
    (["baselines", "--strides", "0"], ("--strides", "0", "[1, 1000000000]")),
    (["evaluate", "gait:jogging", "--episodes", "0"], ("--episodes", "[1, 1048576]")),
    (["evaluate", "gait:jogging", "--seed", "-1"], ("--seed", "-1")),
    (["evaluate", "gait:jogging", "--conditions", ""], ("--conditions", "names no conditions")),
    (["evaluate", "gait:jogging", "--eigen-targets", "abc"], ("--eigen-targets", "'abc'", "not a number")),
    (["evaluate", "gait:jogging", "--eigen-targets", "0.6,nan"], ("--eigen-targets", "nan", "[0, 10]")),
    (["train", "--timesteps", "0"], ("--timesteps", "0", "[1, inf)")),
    (["train", "--timesteps", "-5"], ("--timesteps", "-5", "[1, inf)")),
    (["train", "--checkpoint-every", "0"], ("--checkpoint-every", "0", "[1, inf)")),
    (["train", "--seed", "-1"], ("--seed", "-1", "[0, 4294967295]")),
    (["train", "--seed", str(2**32)], ("--seed", str(2**32), "[0, 4294967295]")),
]


@pytest.mark.parametrize("argv, names", FLAG_CASES, ids=[" ".join(c[0])[:60] for c in FLAG_CASES])
def test_a_bad_flag_is_refused_naming_it(capsys, tmp_path, argv, names):
    with_out = argv[0] not in ("gaits", "attractor", "terrain")  # the commands that write files
    refused(capsys, [*argv, "--out", str(tmp_path / "out")] if with_out else argv, *names)
    assert not (tmp_path / "out").exists()  # refused before anything ran


def test_an_output_path_that_cannot_be_written_is_refused_up_front(capsys, tmp_path):
    (tmp_path / "file").write_text("")
    folder, file, under = str(tmp_path), str(tmp_path / "file"), str(tmp_path / "file" / "sub")
    refused(capsys, ["baselines", "--out", file], "--out", file, "is a file, not a folder")
    refused(capsys, ["evaluate", "gait:jogging", "--out", under], "--out", "cannot be created", "is a file")
    refused(capsys, ["train", "--config", "x.yaml", "--export-zoo", folder], "--export-zoo", "is a folder, not a file")
    refused(capsys, ["atlas", *SMALL_ATLAS, "--out", folder], "--out", "is a folder, not a file")
    refused(capsys, ["analyze", "--plot", file], "--plot", "is a file, not a folder")
    refused(capsys, ["claims", "--out", under], "--out", "cannot be created")
    assert (tmp_path / "file").read_text() == ""


def test_library_flags_name_no_silent_empty_result(capsys):
    refused(capsys, ["library", "--seeds", ""], "--seeds", "names no seed presets", "jogging")
    refused(capsys, ["library", "--seeds", "jogging,bogus"], "--seeds", "bogus")
    refused(capsys, ["library", "--speeds", "0.3:1.2:0", "--no-design"], "--speeds", "'0.3:1.2:0'", "n >= 1")


def test_the_process_exits_2_with_one_line(tmp_path):
    """As a user runs it (a process, ``python -m rhex_gym.cli`` of the package these tests imported): exit code 2,
    the usage and one line for a flag, one line for a ConfigError, no traceback."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, PYTHONPATH=str(pathlib.Path(rhex_gym.__file__).resolve().parents[1]))
    for argv, lines in ((["atlas", "--threads", "-1"], None), (["train", "--config", str(tmp_path)], 1)):
        r = subprocess.run([sys.executable, "-m", "rhex_gym.cli", *argv], capture_output=True, text=True, cwd=tmp_path,
                           env=env, timeout=120, check=False)
        assert r.returncode == 2 and "Traceback" not in r.stderr and r.stdout == "", r.stderr
        if lines is not None:
            assert len(r.stderr.strip().splitlines()) == lines, r.stderr


def test_flag_ranges_are_the_cores():
    """The flags refuse what the core would: the core's own checks name the same bounds."""
    from rhex_gym._rhex import limits
    from rhex_gym.envs.settings import CORE_MAX_STRIDES

    with pytest.raises(ConfigError, match=rf"num_threads = {flags.MAX_THREADS + 1} .*\[1, {flags.MAX_THREADS}\]"):
        rhex_gym.BatchSim(1, num_threads=flags.MAX_THREADS + 1)
    with pytest.raises(ConfigError, match=rf"\[1, {flags.MAX_ENVS}\]"):
        rhex_gym.BatchSim(flags.MAX_ENVS + 1, num_threads=1)
    rhex_gym.BatchSim(2, seed=flags.MAX_SEED, num_threads=1)
    with pytest.raises(ConfigError, match="seed"):
        rhex_gym.BatchSim(2, seed=flags.MAX_SEED + 1, num_threads=1)
    lo, hi = flags.GAITS_STRIDES
    with pytest.raises(ConfigError, match=rf"strides = {hi + 1} .*\[{lo}, {hi}\]"):
        analysis.gait_table(strides=hi + 1)
    lo, hi = flags.ATTRACTOR_STRIDES
    with pytest.raises(ConfigError, match=rf"strides = {lo - 1} .*\[{lo}, {hi}\]"):
        analysis.attractor(strides=lo - 1)
    assert tuple(limits()["task"]["target_speed"]) == flags.TARGET_SPEED
    assert CORE_MAX_STRIDES == flags.MAX_EPISODE_STRIDES
    np.random.seed(flags.MAX_TRAIN_SEED)  # what SB3 does with a training seed
    with pytest.raises(ValueError):
        np.random.seed(flags.MAX_TRAIN_SEED + 1)


def test_every_help_page_prints(capsys):
    """argparse %-formats every help string: a bare "95%" in one (evaluate's) broke `rhex-gym --help`."""
    from rhex_gym.cli import build_parser

    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    commands = build_parser()._subparsers._group_actions[0].choices
    for cmd in commands:
        assert cmd in out or any(cmd in line for line in out.splitlines()), cmd
        assert main([cmd, "--help"]) == 0, cmd
    assert "95% intervals" in out


def test_help_states_the_thread_range(capsys):
    for cmd in ("atlas", "terrain", "baselines", "evaluate", "train"):
        assert main([cmd, "--help"]) == 0
        assert "1-1024" in " ".join(capsys.readouterr().out.split()), cmd


# -- files ------------------------------------------------------------------------------------------------


@pytest.fixture
def bad_files(tmp_path):
    (tmp_path / "binary.yaml").write_bytes(b"\xff\xfe\x00bad")
    (tmp_path / "broken.yaml").write_text("perturbations: [1, 2\nrandomisation: {}\n")
    (tmp_path / "plain").write_text("")
    return {
        "a directory": (tmp_path, "is a directory"),
        "missing": (tmp_path / "missing.yaml", "no such file"),
        "not UTF-8": (tmp_path / "binary.yaml", "not UTF-8"),
        "not YAML": (tmp_path / "broken.yaml", "not valid YAML"),
        "under a file": (tmp_path / "plain" / "x.yaml", "cannot be read"),
    }


@pytest.mark.parametrize("kind", ["a directory", "missing", "not UTF-8", "not YAML", "under a file"])
def test_an_unreadable_domain_or_config_file_is_named(capsys, tmp_path, bad_files, kind):
    path, what = bad_files[kind]
    out = tmp_path / "out"
    refused(capsys, ["baselines", "--domain", str(path), "--out", str(out), "--no-plot"], str(path), what)
    with pytest.raises(ConfigError, match=what):
        C.load_train_config(path)


def test_train_config_file_errors_name_the_file(capsys, tmp_path, bad_files):
    pytest.importorskip("stable_baselines3")
    path, _ = bad_files["a directory"]
    refused(capsys, ["train", "--config", str(path), "--out", str(tmp_path / "run")], str(path), "is a directory")
    assert not (tmp_path / "run").exists()


# -- training configs: hyperparameters checked by name, type and range before the model is built ----------


def _cfg(tmp_path, section, algo="ppo", name="cfg.yaml"):
    base = {"n_envs": 2, "n_timesteps": 64, "policy": "MlpPolicy"}
    data = {"RHexSLIP-v0": {**base, **section}, "rhex_gym": {"algo": algo, "condition": "nominal"}}
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


BAD_HYPERPARAMETERS = [
    ("ppo", {"foo": 1}, "unknown hyperparameter 'foo' for ppo"),
    ("ppo", {"buffer_size": 100}, "unknown hyperparameter 'buffer_size' for ppo"),  # SAC's, not PPO's
    ("sac", {"n_epochs": 3}, "unknown hyperparameter 'n_epochs' for sac"),
    ("ppo", {"seed": 3}, "RHexSLIP-v0.seed: not a hyperparameter"),
    ("ppo", {"learning_rate": "abc"}, "RHexSLIP-v0.learning_rate = 'abc' must be a number"),
    ("ppo", {"learning_rate": float("nan")}, "RHexSLIP-v0.learning_rate = nan is outside the allowed range (0, inf)"),
    ("ppo", {"learning_rate": 0.0}, "learning_rate = 0.0 is outside the allowed range (0, inf)"),
    ("ppo", {"n_steps": 0}, "RHexSLIP-v0.n_steps = 0 is outside the allowed range [1, inf)"),
    ("ppo", {"n_steps": 8.5}, "RHexSLIP-v0.n_steps = 8.5 must be an integer"),
    ("ppo", {"gamma": 1.5}, "RHexSLIP-v0.gamma = 1.5 is outside the allowed range [0, 1]"),
    ("ppo", {"normalize_advantage": "yes"}, "normalize_advantage = 'yes' must be true or false"),
    ("ppo", {"batch_size": 1}, "batch_size = 1 is outside the allowed range [2, inf)"),
    ("ppo", {"clip_range_vf": -0.1}, "clip_range_vf = -0.1 is outside the allowed range (0, inf)"),
    ("ppo", {"normalize": {"clip_obs": -1}}, "normalize.clip_obs = -1 is outside the allowed range (0, inf)"),
    ("ppo", {"normalize": {"norm_obs": "true"}}, "normalize.norm_obs = 'true' must be true or false"),
    ("sac", {"tau": 2}, "RHexSLIP-v0.tau = 2 is outside the allowed range [0, 1]"),
    ("sac", {"ent_coef": "auto_x"}, "ent_coef (initial value of 'auto_x')"),
    ("sac", {"ent_coef": "manual"}, "ent_coef = 'manual'; allowed: auto"),
    ("sac", {"train_freq": [4, "hour"]}, "train_freq = [4, 'hour'] must be an integer or [n, step|episode]"),
    ("sac", {"train_freq": [1, "episode"]}, "needs n_envs = 1"),
    ("sac", {"replay_buffer_kwargs": {"device": "cuda"}}, "replay_buffer_kwargs"),
    ("sac", {"optimize_memory_usage": True}, "handle_timeout_termination: false"),
    ("ppo", {"policy_kwargs": {"foo": 1}}, "policy_kwargs: unknown keys ['foo']"),
    ("ppo", {"policy_kwargs": {"clip_mean": 2.0}}, "unknown keys ['clip_mean']"),  # SAC's, not PPO's
    ("ppo", {"policy_kwargs": {"use_sde": True}}, "policy_kwargs: ['use_sde'] are not set by a config"),
    ("ppo", {"policy_kwargs": {"net_arch": [64, 0]}}, "policy_kwargs.net_arch[1] = 0 is outside the allowed range"),
    ("ppo", {"policy_kwargs": {"net_arch": {"pi": [8], "qf": [8]}}}, "net_arch: unknown keys ['qf']"),
    ("ppo", {"policy_kwargs": {"log_std_init": "abc"}}, "policy_kwargs.log_std_init = 'abc' must be a number"),
    ("ppo", {"policy_kwargs": {"optimizer_kwargs": {"eps": 0}}}, "optimizer_kwargs.eps = 0 is outside the allowed"),
    ("sac", {"policy_kwargs": {"n_critics": 0}}, "policy_kwargs.n_critics = 0 is outside the allowed range [1, inf)"),
]


@pytest.mark.parametrize("algo, section, match", BAD_HYPERPARAMETERS, ids=[m for _, _, m in BAD_HYPERPARAMETERS])
def test_a_bad_hyperparameter_is_named_before_anything_is_built(tmp_path, algo, section, match):
    path = _cfg(tmp_path, section, algo)
    with pytest.raises(ConfigError) as e:
        C.load_train_config(path)
    assert match in str(e.value) and str(e.value).startswith(f"{path}: ")


def test_train_refuses_a_bad_hyperparameter_before_training(capsys, tmp_path):
    pytest.importorskip("stable_baselines3")
    path = _cfg(tmp_path, {"learning_rate": float("nan")})
    refused(capsys, ["train", "--config", str(path), "--out", str(tmp_path / "run"), "--no-progress"],
            str(path), "learning_rate = nan", "(0, inf)")
    assert not (tmp_path / "run").exists()


def test_hyperparameter_tables_match_sb3():
    """Every hyperparameter a config may set is an argument of SB3's constructor, every argument is either in
    the table or set by the trainer, and SB3's own defaults pass the checks."""
    sb3 = pytest.importorskip("stable_baselines3")
    for algo, cls in (("ppo", sb3.PPO), ("sac", sb3.SAC)):
        params = {k: p for k, p in inspect.signature(cls.__init__).parameters.items() if k != "self"}
        table = C.HYPERPARAMETERS[algo]
        assert set(table) <= set(params), set(table) - set(params)
        assert set(params) <= set(table) | set(C.NOT_HYPERPARAMETERS), set(params) - set(table)
        defaults = {k: params[k].default for k in table}
        assert C.parse_hyperparameters(algo, defaults, n_envs=2) == defaults
        policy = cls.policy_aliases["MlpPolicy"]
        params = {k: p for k, p in inspect.signature(policy.__init__).parameters.items() if k != "self"}
        table = C.POLICY_KWARGS[algo]
        assert set(table) <= set(params), set(table) - set(params)
        assert set(params) <= set(table) | set(C.NOT_POLICY_KWARGS), set(params) - set(table)


def test_checked_hyperparameters_build_the_model(tmp_path):
    """Values the checks accept (strings YAML leaves as strings, lists for tuples) are what SB3 takes."""
    sb3 = pytest.importorskip("stable_baselines3")
    from rhex_gym.rl.training import build_env

    cases = {
        "ppo": {"n_steps": "16", "batch_size": 16, "learning_rate": "1e-3", "clip_range_vf": 0.2, "target_kl": 0.05,
                "normalize": {"clip_obs": 5.0},
                "policy_kwargs": {"net_arch": {"pi": [8], "vf": [16]}, "activation_fn": "relu", "ortho_init": False,
                                  "optimizer_kwargs": {"betas": [0.8, 0.9], "eps": 1e-6}}},
        "sac": {"train_freq": [2, "step"], "ent_coef": "auto_0.2", "target_entropy": -3, "buffer_size": "1e3",
                "learning_starts": 0, "replay_buffer_kwargs": {"handle_timeout_termination": False},
                "optimize_memory_usage": True, "policy_kwargs": {"net_arch": {"pi": [8], "qf": [8]}, "n_critics": 1}},
    }
    for algo, section in cases.items():
        cfg = C.load_train_config(_cfg(tmp_path, section, algo, name=f"{algo}.yaml"))
        cls = sb3.PPO if algo == "ppo" else sb3.SAC
        model = cls(cfg.policy, build_env(cfg, 0), seed=0, device="cpu", policy_kwargs=C.sb3_policy_kwargs(cfg),
                    **cfg.algo_kwargs)
        if algo == "ppo":
            assert (model.n_steps, model.learning_rate, model.target_kl) == (16, 1e-3, 0.05)
            assert model.policy.optimizer.defaults["betas"] == (0.8, 0.9)
        else:
            assert tuple(model.train_freq) == (2, sb3.common.type_aliases.TrainFrequencyUnit.STEP)
            assert model.buffer_size == 1000 and model.replay_buffer.handle_timeout_termination is False


def test_sweep_points_are_checked_as_train_checks_them(tmp_path):
    from rhex_gym.ray.sweep import load_sweep_config

    for f in ("ppo.yaml", "domain_default.yaml"):
        shutil.copy(ROOT / "configs" / f, tmp_path / f)

    def sweep(search):
        p = tmp_path / "sweep.yaml"
        p.write_text(yaml.safe_dump({"train": "ppo.yaml", "timesteps": 64, "checkpoint_every": 32, "seeds": [0],
                                     "search": search}))
        return p

    assert load_sweep_config(sweep({"learning_rate": {"grid": [1e-4, 3e-4]}})).search
    for search, match in [
        ({"learning_rate": {"grid": [1e-4, "abc"]}}, r"learning_rate = 'abc' must be a number"),
        ({"learning_rate": {"grid": [-1.0]}}, r"learning_rate = -1.0 is outside the allowed range \(0, inf\)"),
        ({"n_steps": {"grid": [0]}}, r"n_steps = 0 is outside the allowed range \[1, inf\)"),
        ({"bogus_hparam": {"grid": [1]}}, r"unknown hyperparameter 'bogus_hparam' for ppo"),
        ({"gamma": {"uniform": [0.9, 1.5]}}, r"gamma = 1.5 is outside the allowed range \[0, 1\]"),
        ({"n_epochs": {"uniform": [2, 8]}}, r"search.n_epochs.uniform: n_epochs is an integer; draw it with randint"),
    ]:
        with pytest.raises(ConfigError, match=match):
            load_sweep_config(sweep(search))
    assert load_sweep_config(sweep({"n_epochs": {"randint": [2, 8]}, "gamma": {"uniform": [0.9, 0.99]}})).search
    (tmp_path / "domain_default.yaml").write_bytes(b"\xff\xfe")
    with pytest.raises(ConfigError, match=r"rhex_gym.domain = 'domain_default.yaml': .*domain_default.yaml: not UTF-8"):
        load_sweep_config(sweep({}))


# -- run directories: checkpoint.json, config.yaml, log.json ----------------------------------------------


def _record(**over):
    rec = {"format": ck.FORMAT, "num_timesteps": 32, "files": {"model": "model_32.zip", "state": "state_32.json"},
           "sha256": {"model": "0" * 64, "state": "f" * 64}, "algo": "ppo", "seed": 0}
    rec.update(over)
    return rec


def _run_dir(tmp_path, checkpoint: str, config: str | None = None, log: str | None = None):
    run = tmp_path / "run"
    run.mkdir()
    (run / ck.CHECKPOINT).write_text(checkpoint)
    (run / "config.yaml").write_text(config if config is not None else _cfg(tmp_path, {}).read_text())
    if log is not None:
        (run / ck.LOG).write_text(log)
    return run


BAD_RECORDS = [
    ("{not json", "not valid JSON"),
    ("[1, 2]", "must be a JSON object"),
    (json.dumps(_record(num_timesteps="abc")), "num_timesteps = 'abc' must be an integer >= 0"),
    (json.dumps(_record(num_timesteps=-5)), "num_timesteps = -5"),
    (json.dumps(_record(files={"model": "m.zip"})), "files = "),
    (json.dumps(_record(sha256={"model": "0" * 64, "state": "nothex"})), "sha256 = "),
    (json.dumps(_record(seed=-1)), "seed = -1 is outside the allowed range [0, 4294967295]"),
    (json.dumps(_record(algo="dqn")), "algo = 'dqn'; allowed: ppo, sac"),
    (json.dumps(_record(format=1)), "checkpoint format 1 is not 2"),
]


@pytest.mark.parametrize("text, match", BAD_RECORDS, ids=[m for _, m in BAD_RECORDS])
def test_a_damaged_checkpoint_record_is_named(tmp_path, text, match):
    run = _run_dir(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        ck.read(run)
    assert str(e.value).startswith(f"{run / ck.CHECKPOINT}: ") and match in str(e.value)


def test_evaluate_and_resume_name_a_damaged_checkpoint(capsys, tmp_path):
    pytest.importorskip("stable_baselines3")
    run = _run_dir(tmp_path, "{not json")
    out = tmp_path / "eval"
    refused(capsys, ["evaluate", str(run), "--out", str(out), "--no-plot"], str(run / ck.CHECKPOINT), "not valid JSON")
    refused(capsys, ["train", "--resume", "--out", str(run), "--no-progress"], str(run / ck.CHECKPOINT))
    assert not out.exists() and sorted(p.name for p in run.iterdir()) == ["checkpoint.json", "config.yaml"]


def test_resume_names_a_damaged_config_or_log_before_training(capsys, tmp_path):
    pytest.importorskip("stable_baselines3")
    run = _run_dir(tmp_path, json.dumps(_record()), config=": : bad\n")
    refused(capsys, ["train", "--resume", "--out", str(run), "--no-progress"], str(run / "config.yaml"),
            "not valid YAML", "line 1")
    shutil.rmtree(run)
    run = _run_dir(tmp_path, json.dumps(_record()), log='{"a": 1}')
    refused(capsys, ["train", "--resume", "--out", str(run), "--no-progress"], str(run / ck.LOG), "JSON list")


def test_a_checkpoint_file_that_is_gone_is_named(tmp_path):
    run = _run_dir(tmp_path, json.dumps(_record()))
    with pytest.raises(ConfigError, match=r"model_32\.zip \(named by checkpoint\.json\): cannot be read"):
        ck.load_bytes(run, ck.read(run))


# -- atlas --out: the resume file ---------------------------------------------------------------------------


def _atlas(capsys, out, *extra):
    return main(["atlas", *SMALL_ATLAS, "--out", str(out), "--threads", "1", *extra])


def test_atlas_refuses_a_damaged_resume_file_and_keeps_it(capsys, tmp_path):
    out = tmp_path / "atlas.json"
    assert _atlas(capsys, out) == 0
    good = json.loads(out.read_text())
    capsys.readouterr()
    cases = [
        ("{not json", "not valid JSON"),
        ("[1, 2]", "not an atlas result"),
        (json.dumps(dict(good, rows_done=-5)), "rows_done = -5 is outside the allowed range [0, 2]"),
        (json.dumps(dict(good, rows_done=1)), "cells has 4 entries; 1 finished rows of 2 make 2"),
        (json.dumps(dict(good, cells=good["cells"][::-1])), "cells[0] must be the cell i = 0, j = 0"),
        (json.dumps(dict(good, cells=[dict(good["cells"][0], periodic="yes"), *good["cells"][1:]])),
         "cells[0].periodic = 'yes' must be true or false"),
        (json.dumps(dict(good, seconds=None)), "seconds = None"),
        (json.dumps(dict(good, x=dict(good["x"], values=[0, 1]))), "x = "),
    ]
    for text, match in cases:
        out.write_text(text)
        refused(capsys, ["atlas", *SMALL_ATLAS, "--out", str(out)], str(out), match)
        assert out.read_text() == text  # not overwritten
    # A file the atlas wrote, cut after its first row, still resumes to the same cells.
    out.write_text(json.dumps(dict(good, rows_done=1, cells=good["cells"][:2])))
    assert _atlas(capsys, out) == 0
    assert json.loads(out.read_text())["cells"] == good["cells"]

"""Beyond one machine: picklable errors, the thread default, and (with the ray extra) a two-node loopback
Ray cluster started here: Tune sweeps over ``train`` (both nodes used, a killed trial worker retried from
its checkpoint, an interrupted driver resumed bit-identically), remote errors, RLlib PPO on the native
vector env and the same-step autoreset error. Every Ray process is stopped by its pid, also on failure."""

from __future__ import annotations

import json
import os
import pathlib
import pickle
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest
import yaml

import rhex_gym

ROOT = pathlib.Path(__file__).resolve().parents[1]
BIN = pathlib.Path(sys.executable).parent


# -- no Ray needed ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("cls", [rhex_gym.RhexError, rhex_gym.ConfigError, rhex_gym.ActionError,
                                 rhex_gym.IntegrationError])
def test_exceptions_pickle_round_trip_as_rhex_gym_classes(cls):
    assert cls.__module__ == "rhex_gym._rhex"
    e = cls("robot.mass = 0.01 is outside the allowed range [0.1, 1000]")
    back = pickle.loads(pickle.dumps(e))
    assert type(back) is cls and back.args == e.args
    assert isinstance(back, rhex_gym.RhexError)


def test_a_core_error_pickles_too():
    with pytest.raises(rhex_gym.ConfigError) as info:
        rhex_gym.BatchSim(0)
    back = pickle.loads(pickle.dumps(info.value))
    assert type(back) is rhex_gym.ConfigError and "num_envs = 0" in str(back)


def _threads_in_child(cpus: set[int] | None, omp: str | None) -> int:
    code = ("import os, sys\n"
            "cpus = eval(sys.argv[1])\n"
            "if cpus is not None: os.sched_setaffinity(0, cpus)\n"
            "import rhex_gym\n"
            "print(rhex_gym.BatchSim(4, seed=0).num_threads)\n")
    env = {k: v for k, v in os.environ.items() if k != "OMP_NUM_THREADS"}
    if omp is not None:
        env["OMP_NUM_THREADS"] = omp
    out = subprocess.run([sys.executable, "-c", code, repr(cpus)], env=env, capture_output=True, text=True,
                         check=True, cwd=tempfile.gettempdir())
    return int(out.stdout.strip())


def test_thread_default_follows_affinity_and_omp_num_threads():
    allowed = os.sched_getaffinity(0)
    assert _threads_in_child(None, None) == len(allowed)
    if len(allowed) < 2:
        pytest.skip("one CPU: a restricted affinity cannot be told from the default")
    one = {min(allowed)}
    assert _threads_in_child(one, None) == 1
    assert _threads_in_child(None, "1") == 1
    assert _threads_in_child(None, str(len(allowed) + 7)) == len(allowed)  # a budget never raises it
    assert _threads_in_child(one, "4") == 1


def test_shipped_sweep_config_parses():
    from rhex_gym.ray import sweep

    cfg = sweep.load_sweep_config(ROOT / "configs" / "sweep_ppo.yaml")
    assert cfg.seeds == [0, 1] and cfg.search == {"learning_rate": {"grid": [1e-4, 3e-4]}}
    assert cfg.base["RHexSLIP-v0"]["n_timesteps"] == cfg.timesteps == 4096
    assert cfg.domain is not None and cfg.domain[0] == "domain_default.yaml"


@pytest.mark.parametrize("change, match", [
    ({"search": {"learning_rate": {"grid": "0.1"}}}, "search.learning_rate.grid"),
    ({"search": {"learning_rate": {"normal": [0, 1]}}}, "search.learning_rate"),
    ({"search": {"gamma": {"uniform": [0.99, 0.9]}}}, "lo < hi"),
    ({"search": {"n_envs": {"grid": [0, 4]}}}, "n_envs"),
    ({"seeds": [1, 1]}, "duplicates"),
    ({"resources": {"gpu": 1}}, "resources"),
    ({"metric": "reward"}, "metric"),
    ({"bogus": 1}, "unknown keys"),
])
def test_bad_sweep_configs_name_the_key(tmp_path, change, match):
    from rhex_gym.ray import sweep

    data = {"train": str(ROOT / "configs" / "ppo.yaml"), "seeds": [0], **change}
    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(rhex_gym.ConfigError, match=match):
        sweep.load_sweep_config(p)


def test_same_step_autoreset_is_refused_only_under_rllib():
    from gymnasium.vector import AutoresetMode

    from rhex_gym.ray import rllib

    env = rhex_gym.RHexSLIPVectorEnv(num_envs=2, autoreset_mode=AutoresetMode.SAME_STEP)  # fine outside RLlib
    assert env.autoreset_mode == AutoresetMode.SAME_STEP
    with pytest.raises(rhex_gym.ConfigError, match="autoreset_mode = 'SameStep'"):
        rllib.env_creator({"num_envs": 2, "autoreset_mode": "SameStep"})
    # what the vector env sees when RLlib's env runner builds it: a caller in ray.rllib.*
    glb = {"__name__": "ray.rllib.env.single_agent_env_runner", "rhex_gym": rhex_gym}
    with pytest.raises(rhex_gym.ConfigError, match="NextStep"):
        exec("rhex_gym.RHexSLIPVectorEnv(num_envs=2, autoreset_mode='SameStep')", glb)
    exec("rhex_gym.RHexSLIPVectorEnv(num_envs=2)", glb)


def test_env_creator_returns_a_single_or_a_vector_env_as_asked():
    from rhex_gym.ray import rllib

    single = rllib.env_creator({"target_speed": 0.8})
    assert isinstance(single.unwrapped, rhex_gym.RHexSLIPEnv) and single.spec.max_episode_steps == 200
    vec = rllib.env_creator({"target_speed": 0.8, "num_envs": 3, "max_episode_steps": 20})
    assert isinstance(vec, rhex_gym.RHexSLIPVectorEnv) and vec.num_envs == 3 and vec.max_episode_steps == 20
    obs, _ = vec.reset(seed=1)
    o1, _ = single.reset(seed=1)
    assert np.array_equal(obs[0], o1)


# -- a two-node Ray cluster on loopback --------------------------------------------------------------------


HEAD, SECOND = "127.0.0.2", "127.0.0.3"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind((HEAD, 0))
        return s.getsockname()[1]


def _children(pid: int) -> set[int]:
    """Every descendant of ``pid`` (from /proc)."""
    parents: dict[int, list[int]] = {}
    for d in pathlib.Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            parents.setdefault(ppid, []).append(int(d.name))
    out, todo = set(), [pid]
    while todo:
        for c in parents.get(todo.pop(), []):
            if c not in out:
                out.add(c)
                todo.append(c)
    return out


def _mentioning(text: str) -> set[int]:
    """Processes whose command line contains ``text`` (the cluster's own temp dir)."""
    out = set()
    for d in pathlib.Path("/proc").iterdir():
        if d.name.isdigit() and int(d.name) != os.getpid():
            try:
                if text in (d / "cmdline").read_bytes().decode(errors="replace"):
                    out.add(int(d.name))
            except OSError:
                continue
    return out


class Cluster:
    def __init__(self, address: str, temp: str, procs: list[subprocess.Popen]):
        self.address, self.temp, self.procs = address, temp, procs
        self.env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0", RAY_ADDRESS=address)


def _stop(procs: list[subprocess.Popen], temp: str) -> None:
    """SIGTERM to each ``ray start --block`` (it stops its node), then SIGKILL to every process left
    that descends from them or names the cluster's temp dir: each by its pid."""
    pids = set()
    for p in procs:
        pids |= _children(p.pid)
    pids |= _mentioning(temp)
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + 15
    for p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass
    for pid in sorted(pids | _mentioning(temp)):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    for p in procs:
        if p.poll() is None:
            p.kill()
            p.wait()


@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("ray")
    pytest.importorskip("stable_baselines3")
    import ray

    from rhex_gym.ray.cluster import connect  # from a neutral directory: workers must not import ./rhex_gym

    port = _free_port()
    temp = tempfile.mkdtemp(prefix="rr", dir="/tmp")  # short: Ray's socket paths have a length limit
    # Ray 2.61 starts clusters with token authentication: this cluster's own token, for its nodes and drivers.
    token = secrets.token_hex(32)
    saved = {k: os.environ.get(k) for k in ("RAY_AUTH_TOKEN", "RAY_AUTH_TOKEN_PATH")}
    os.environ["RAY_AUTH_TOKEN"] = token
    os.environ.pop("RAY_AUTH_TOKEN_PATH", None)
    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0")
    env.pop("RAY_ADDRESS", None)
    # Loopback only, and each node on its own loopback address (127.0.0.2, 127.0.0.3): Ray rewrites
    # "127.0.0.1" and "localhost" in an address to this host's network address, other 127.x it keeps.
    common = ["--block", "--num-cpus", "1", "--object-store-memory", str(100 * 2**20), "--disable-usage-stats"]
    procs: list[subprocess.Popen] = []
    log = open(pathlib.Path(temp) / "ray_start.log", "ab")
    try:
        procs.append(subprocess.Popen([str(BIN / "ray"), "start", "--head", "--node-ip-address", HEAD, "--port",
                                       str(port), "--include-dashboard=false", "--temp-dir", temp, *common],
                                      env=env, stdout=log, stderr=subprocess.STDOUT))
        address = f"{HEAD}:{port}"
        _wait_port(HEAD, port, procs[0], temp)
        procs.append(subprocess.Popen([str(BIN / "ray"), "start", "--address", address, "--node-ip-address",
                                       SECOND, *common], env=env, stdout=log, stderr=subprocess.STDOUT))
        _record_pids(procs, temp)
        # Both nodes up, seen by a probe driver that a timeout can stop (ray.init can block in C++).
        probe = ("import ray, sys, time\n"
                 "ray.init(address=sys.argv[1], log_to_driver=False)\n"
                 "while len([n for n in ray.nodes() if n['Alive']]) < 2: time.sleep(0.5)\n")
        try:
            subprocess.run([sys.executable, "-c", probe, address], env=env, cwd=temp, timeout=120, check=True,
                           capture_output=True)
        except (subprocess.TimeoutExpired, subprocess.CalledProcessError) as e:
            pytest.fail(f"the two-node cluster did not come up: {e}\n{_tail(temp)}")
        connect(address)
        _record_pids(procs, temp)
        yield Cluster(address, temp, procs)
    finally:
        try:
            ray.shutdown()
        finally:
            _stop(procs, temp)
            log.close()
            shutil.rmtree(temp, ignore_errors=True)
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v


def _tail(temp: str) -> str:
    p = pathlib.Path(temp) / "ray_start.log"
    return p.read_text(errors="replace")[-3000:] if p.exists() else ""


def _wait_port(host: str, port: int, proc: subprocess.Popen, temp: str) -> None:
    deadline = time.monotonic() + 90
    while True:
        assert proc.poll() is None, "ray start --head exited: " + _tail(temp)
        assert time.monotonic() < deadline, "the head node did not start: " + _tail(temp)
        with socket.socket() as s:
            if s.connect_ex((host, port)) == 0:
                return
        time.sleep(0.3)


def _record_pids(procs: list[subprocess.Popen], temp: str) -> None:
    """The cluster's pids in TEMP/pids, for tests/ray_cleanup.py should pytest itself be killed."""
    pids = {p.pid for p in procs} | _mentioning(temp)
    for p in procs:
        pids |= _children(p.pid)
    (pathlib.Path(temp) / "pids").write_text("\n".join(str(p) for p in sorted(pids)))


@pytest.mark.ray
def test_two_nodes_and_a_worker_thread_per_allotted_cpu(cluster):
    import ray

    @ray.remote(num_cpus=1)
    def where():
        import rhex_gym as rg

        return ray.get_runtime_context().get_node_id(), rg.BatchSim(8, seed=0).num_threads

    got = ray.get([where.remote() for _ in range(6)])
    assert {t for _, t in got} == {1}  # a BatchSim in a 1-CPU worker runs one thread


@pytest.mark.ray
def test_remote_config_error_arrives_as_rhex_gym_config_error(cluster):
    import ray

    @ray.remote(num_cpus=1)
    def bad():
        import rhex_gym as rg

        rg.BatchSim(2, config={"robot": {"mass": 0.01}})

    with pytest.raises(rhex_gym.ConfigError, match="mass"):
        ray.get(bad.remote())


# -- sweeps ------------------------------------------------------------------------------------------------


def test_the_attempt_log_keeps_whole_lines_and_skips_a_torn_last_one(tmp_path):
    from rhex_gym.ray import sweep

    sweep._record_attempt(tmp_path, {"pid": 1, "node_id": "a", "resumed_from": -1})
    sweep._record_attempt(tmp_path, {"pid": 2, "node_id": "b", "resumed_from": 1024})
    with open(tmp_path / sweep.ATTEMPTS, "a") as f:
        f.write('{"pid": 3, "node_')  # a crash mid-write
    assert [(a["pid"], a["resumed_from"]) for a in sweep.attempt_log(tmp_path)] == [(1, -1), (2, 1024)]
    sweep._record_attempt(tmp_path, {"pid": 4, "node_id": "a", "resumed_from": 2048})
    assert [a["pid"] for a in sweep.attempt_log(tmp_path)] == [1, 2, 4]
    assert sweep.attempt_log(tmp_path / "nowhere") == []


def test_attempts_fall_back_on_the_pids_of_the_history():
    from rhex_gym.ray import sweep

    nan = float("nan")
    history = [{"pid": np.int64(7), "node_id": "a", "resumed_from": np.int64(-1)},
               {"pid": np.int64(7), "node_id": "a", "resumed_from": np.int64(-1)},
               {"pid": np.float64(9), "node_id": nan, "resumed_from": np.float64(1024)},
               {"pid": nan, "node_id": "b", "resumed_from": nan}]
    got = sweep._attempts_from_history(history)
    assert got == [{"pid": 7, "node_id": "a", "resumed_from": -1}, {"pid": 9, "node_id": None, "resumed_from": 1024}]
    assert json.loads(json.dumps(got)) == got  # plain Python values, for sweep_results.json

SWEEP = {
    "train": str(ROOT / "configs" / "ppo.yaml"),
    # The kill and interrupt tests inject their fault at the 1024-stride checkpoint (RHEX_GYM_SWEEP_*_AFTER), so
    # the length no longer has to outlast the tests' polling.
    "timesteps": 4096,
    "checkpoint_every": 512,
    "seeds": [0, 1],
    "search": {"learning_rate": {"grid": [1.0e-4, 3.0e-4]}},
    "overrides": {"RHexSLIP-v0": {"n_envs": 8, "n_steps": 64, "batch_size": 256, "n_epochs": 2,
                                  "policy_kwargs": {"net_arch": [32, 32], "log_std_init": -1.0}},
                  "rhex_gym": {"max_episode_steps": 40}},
    "resources": {"cpu": 1},
    "max_failures": 2,
}


def _sweep_cmd(tmp: pathlib.Path, name: str, cluster: Cluster, *extra: str) -> list[str]:
    cfg = tmp / "sweep.yaml"
    if not cfg.exists():
        cfg.write_text(yaml.safe_dump(SWEEP))
    return [str(BIN / "rhex-gym"), "sweep", "--config", str(cfg), "--out", str(tmp / name), "--address",
            cluster.address, "--quiet", *extra]


def _results(exp: pathlib.Path) -> dict:
    return json.loads((exp / "sweep_results.json").read_text())


def _by_point(res: dict) -> dict:
    return {(json.dumps(t["params"], sort_keys=True), t["seed"]): t for t in res["trials"]}


def _result_lines(exp: pathlib.Path) -> list[dict]:
    out = []
    for f in exp.glob("*/result.json"):
        for line in f.read_text().splitlines():
            try:
                out.append(json.loads(line))
            except ValueError:
                pass  # blank, or a last line the driver is still writing
    return out


def _drive(tmp: pathlib.Path, name: str, cluster: Cluster, act, env: dict[str, str]):
    """Runs a sweep driver (with ``env`` added to its environment), calls ``act(result lines, driver)`` until it
    returns True (within 240 s), then waits for the driver to end; returns ``(driver, output)``. The driver is
    killed if the test fails meanwhile."""
    driver = subprocess.Popen(_sweep_cmd(tmp, name, cluster), env=dict(cluster.env, **env), stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, cwd=tmp)
    try:
        deadline = time.monotonic() + 240
        while not act(_result_lines(tmp / name), driver):
            assert driver.poll() is None, "the sweep ended before the test could act"
            assert time.monotonic() < deadline, "no trial reported a checkpoint"
            time.sleep(0.2)
        out, _ = driver.communicate(timeout=420)
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.wait()
    return driver, out


@pytest.fixture(scope="module")
def straight(cluster, tmp_path_factory):
    """An uninterrupted 4-trial sweep (the reference for the others)."""
    tmp = tmp_path_factory.mktemp("sweep")
    out = subprocess.run(_sweep_cmd(tmp, "straight", cluster), env=cluster.env, capture_output=True, text=True,
                         timeout=420, cwd=tmp)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    return tmp, tmp / "straight", out.stdout


@pytest.mark.ray
def test_sweep_runs_every_trial_on_both_nodes(straight, cluster):
    import ray

    _, exp, stdout = straight
    res = _results(exp)
    assert len(res["trials"]) == 4 and all(t["status"] == "done" for t in res["trials"])
    assert all(t["num_timesteps"] == 4096 and t["policy_sha256"] for t in res["trials"])
    assert all(t["attempts"] == 1 and t["resumed_from"] == [-1] for t in res["trials"]), res["trials"]
    nodes = {n for t in res["trials"] for n in t["nodes"]}
    assert nodes == {n["NodeID"] for n in ray.nodes() if n["Alive"]} and len(nodes) == 2
    # different points and seeds train different policies
    assert len({t["policy_sha256"] for t in res["trials"]}) == 4
    assert res["best"]["params"]["learning_rate"] in (1e-4, 3e-4) and res["best"]["seeds"] == [0, 1]
    assert "best (mean_episode_return" in stdout and "learning_rate" in stdout
    assert (exp / "curves.png").stat().st_size > 10_000 and (exp / "sweep_results.csv").exists()
    for c in res["curves"].values():
        assert c["num_timesteps"] == [512 * i for i in range(1, 9)]
        assert all(v is not None and np.isfinite(v) for v in c["mean_episode_return"])  # VecMonitor statistics


@pytest.mark.ray
def test_a_killed_trial_worker_is_retried_from_its_checkpoint(straight, cluster):
    """Every trial's first attempt kills its own Ray worker after its 1024-stride checkpoint (the sweep's fault
    injection, so the failure lands at a known point whatever the machine's speed); each is retried from that
    checkpoint and trains the same policy as the uninterrupted sweep."""
    from rhex_gym.ray import sweep

    tmp, ref, _ = straight
    exp = tmp / "killed"
    env = dict(cluster.env, RHEX_GYM_SWEEP_KILL_AFTER="1024")
    out = subprocess.run(_sweep_cmd(tmp, "killed", cluster), env=env, capture_output=True, text=True,
                         timeout=600, cwd=tmp)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-3000:]
    res = _results(exp)
    # Each attempt records itself in the trial folder (Tune's result.json can lose a killed attempt's lines when
    # Tune restores it from the storage copy on the retry, so it is no record of attempts).
    for t in res["trials"]:
        log = sweep.attempt_log(exp / t["trial"])
        assert [a["resumed_from"] for a in log] == [-1, 1024], (t["trial"], log)
        assert len({a["pid"] for a in log}) == 2, "the retry ran in the killed worker"
        assert t["attempts"] == 2 and t["resumed_from"] == [-1, 1024], t
    a, b = _by_point(_results(ref)), _by_point(res)
    assert a.keys() == b.keys()
    for k in a:
        assert b[k]["status"] == "done"
        assert b[k]["policy_sha256"] == a[k]["policy_sha256"], f"{k}: the retried trial differs"
        assert res["curves"][b[k]["trial"]]["mean_episode_return"] == \
            _results(ref)["curves"][a[k]["trial"]]["mean_episode_return"]


@pytest.mark.ray
def test_an_interrupted_driver_resumes_bit_identical(straight, cluster):
    tmp, ref, _ = straight
    exp = tmp / "interrupted"

    # Each trial's first attempt holds after its 1024-stride checkpoint (the sweep's fault injection), so a held
    # trial cannot finish before the Ctrl-C, however fast the machine.
    def interrupt(lines, driver):
        if any(r.get("resumed_from") == -1 and r["num_timesteps"] >= 1024 for r in lines):
            driver.send_signal(signal.SIGINT)  # Ctrl-C
            return True
        return False

    driver, out = _drive(tmp, "interrupted", cluster, interrupt, env={"RHEX_GYM_SWEEP_HOLD_AFTER": "1024"})
    assert driver.returncode != 0, "the interrupted sweep claims to have finished"
    unfinished = [t for t in _results(exp)["trials"] if t["status"] != "done"]
    assert unfinished, out[-2000:]
    done = subprocess.run(_sweep_cmd(tmp, "interrupted", cluster, "--resume"), env=cluster.env,
                          capture_output=True, text=True, timeout=420, cwd=tmp)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    a, b = _by_point(_results(ref)), _by_point(_results(exp))
    assert a.keys() == b.keys()
    assert all(b[k]["status"] == "done" and b[k]["policy_sha256"] == a[k]["policy_sha256"] for k in a)
    again = subprocess.run(_sweep_cmd(tmp, "interrupted", cluster), env=cluster.env, capture_output=True,
                           text=True, timeout=120, cwd=tmp)
    assert again.returncode == 2 and "use --resume" in again.stderr


# -- RLlib -------------------------------------------------------------------------------------------------

TINY_ENV = {"target_speed": (0.6, 0.9), "max_episode_steps": 20}


@pytest.mark.ray
def test_rllib_ppo_trains_on_the_native_vector_env_and_evaluates(cluster, tmp_path):
    pytest.importorskip("ray.rllib")
    from rhex_gym.cli import main
    from rhex_gym.ray import rllib

    config = rllib.ppo_config(TINY_ENV, num_env_runners=1, num_envs_per_env_runner=4, train_batch_size=256,
                              minibatch_size=128, num_epochs=1)
    algo = config.build_algo()
    try:
        kinds = algo.env_runner_group.foreach_env_runner(lambda er: type(er.env.unwrapped).__name__,
                                                         local_env_runner=False)
        assert kinds == ["RHexSLIPVectorEnv"]
        for _ in range(2):
            r = algo.train()
        er = r["env_runners"]
        assert er["num_env_steps_sampled_lifetime"] >= 512
        assert np.isfinite(er["episode_return_mean"])  # 20-stride episodes ended and were counted
        run = rllib.save_run(algo, tmp_path / "rl", {"num_timesteps": int(er["num_env_steps_sampled_lifetime"]),
                                                     "seed": 0, "task_kwargs": {"target_speed": [0.6, 0.9]}})
    finally:
        algo.stop()
    pol, info = rllib.load_run(run)
    obs, _ = rhex_gym.RHexSLIPVectorEnv(num_envs=3).reset(seed=0)
    a = pol(obs)
    assert a.shape == (3, 6) and np.all(np.abs(a) <= 1) and np.array_equal(a, pol(obs))
    out = tmp_path / "eval"
    assert main(["evaluate", str(run), "--episodes", "2", "--strides", "10", "--conditions", "nominal",
                 "--eigen-targets", "", "--out", str(out), "--no-progress", "--no-plot"]) == 0
    ev = json.loads((out / "evaluate.json").read_text())
    assert "rllib-ppo[rl]" in json.dumps(ev)


@pytest.mark.ray
def test_rllib_register_env_creator_builds_the_vector_env(cluster):
    pytest.importorskip("ray.rllib")
    from ray.tune.registry import register_env

    from rhex_gym.ray import rllib

    register_env("rhex_slip_creator", rllib.env_creator)
    config = rllib.ppo_config(TINY_ENV, num_env_runners=0, num_envs_per_env_runner=3, train_batch_size=120,
                              minibatch_size=60, num_epochs=1).environment("rhex_slip_creator", env_config=TINY_ENV)
    algo = config.build_algo()
    try:
        env = algo.env_runner.env.unwrapped
        assert isinstance(env, rhex_gym.RHexSLIPVectorEnv) and env.num_envs == 3 and env.max_episode_steps == 20
        r = algo.train()
        assert r["env_runners"]["num_env_steps_sampled_lifetime"] >= 120
    finally:
        algo.stop()


@pytest.mark.ray
def test_rllib_same_step_autoreset_is_a_clear_error(cluster):
    pytest.importorskip("ray.rllib")
    from rhex_gym.ray import rllib

    config = rllib.ppo_config({**TINY_ENV, "autoreset_mode": "SameStep"}, num_env_runners=0,
                              num_envs_per_env_runner=2, train_batch_size=64, minibatch_size=32, num_epochs=1)
    with pytest.raises(Exception) as info:
        config.build_algo()
    chain, e = [], info.value
    while e is not None:
        chain.append(e)
        e = e.__cause__ or e.__context__
    assert any(isinstance(x, rhex_gym.ConfigError) and "NextStep" in str(x) for x in chain), chain


# -- atlas --ray -------------------------------------------------------------------------------------------


@pytest.mark.ray
def test_atlas_on_ray_equals_the_local_atlas_and_resumes(cluster, tmp_path):
    from rhex_gym.analysis import Axis
    from rhex_gym.analysis import atlas as run_local
    from rhex_gym.ray.atlas import run as run_ray

    x, y = Axis.parse("t_c:0.45:0.6:3"), Axis.parse("phi_s:0.6:0.8:4")
    local = run_local(x, y, "jogging", None, str(ROOT / "configs" / "default.toml"), 1, None, progress=False)
    out = tmp_path / "atlas.json"
    remote = run_ray(x, y, "jogging", None, str(ROOT / "configs" / "default.toml"), out, address=cluster.address,
                     progress=False)
    assert remote["rows_done"] == 4 and remote["cells"] == local["cells"]
    # a file cut back to two rows is resumed: only the missing rows are computed, the result is the same
    cut = dict(remote, rows_done=2, cells=[c for c in remote["cells"] if c["j"] < 2])
    out.write_text(json.dumps(cut))
    again = run_ray(x, y, "jogging", None, str(ROOT / "configs" / "default.toml"), out, address=cluster.address,
                    progress=False)
    assert again["cells"] == local["cells"] and json.loads(out.read_text())["rows_done"] == 4

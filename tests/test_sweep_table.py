"""The sweep's results table and its end when interrupted, without Ray: the table from rows a Ctrl-C leaves
(trials that never started report nothing), and the ``rhex-gym sweep`` process ending on them (the Ray
suite, tests/test_ray.py, interrupts a real sweep)."""

import json
import subprocess
import sys

from rhex_gym.ray import sweep


def _row(seed, status, steps=None, ret=None, params=True):
    return {"trial": f"t{seed}", "params": {"learning_rate": 3e-4} if params else {}, "seed": seed,
            "status": status, "num_timesteps": steps, "mean_episode_return": ret,
            "mean_episode_length": None if ret is None else 4.5, "episodes": None,
            "attempts": 0 if steps is None else 1,
            "nodes": [], "resumed_from": [], "policy_sha256": None, "error": None}


def interrupted_results():
    """What an interrupted sweep returns: one trial done, one stopped midway, two never started (Tune's
    Result of an unstarted trial has no metrics and no config, so its seed and params are unknown)."""
    return {"config": "sweep.yaml", "metric": "mean_episode_return", "mode": "max", "timesteps": 4096,
            "trials": [_row(0, "done", 4096, -2.9), _row(1, "unfinished", 1024, -3.3),
                       _row(None, "not started", params=False), _row(None, "not started", params=False)],
            "best": None, "curves": {}}


def test_table_marks_trials_that_never_started():
    table = sweep.format_table(interrupted_results())
    lines = table.splitlines()
    assert len(lines) == 2 + 4 + 1, table
    unstarted = [ln for ln in lines if "not started" in ln]
    assert len(unstarted) == 2 and all(ln.split()[:3] == ["-", "-", "not"] for ln in unstarted), table
    assert "unfinished" in table and "4096" in table and "-2.90" in table
    assert lines[-1] == "best: no trial finished"


class _Result:
    """The fields of ray.tune.Result that the summary reads."""

    def __init__(self, path, metrics=None, config=None, error=None):
        self.path, self.metrics, self.error, self.checkpoint, self.metrics_dataframe = path, metrics, error, None, None
        self.config = config


def test_rows_of_unstarted_trials_take_the_trials_config(tmp_path):
    cfg = sweep.SweepConfig(base={}, domain=None, timesteps=4096)
    unstarted = sweep.trial_row(_Result(str(tmp_path / "t2")), cfg, {"learning_rate": 1e-4, "seed": 1})
    assert (unstarted["status"], unstarted["seed"], unstarted["params"]) == ("not started", 1, {"learning_rate": 1e-4})
    assert sweep.trial_row(_Result(str(tmp_path / "t3")), cfg)["seed"] is None  # no config anywhere: unknown
    # Tune's metrics of a trial that has not reported hold its own keys; an attempt logged means it began.
    pending = _Result(str(tmp_path / "t4"), {"trial_id": "t4", "config": {"seed": 2}}, {"seed": 2})
    assert sweep.trial_row(pending, cfg)["status"] == "not started"
    (tmp_path / "t4").mkdir()
    sweep._record_attempt(tmp_path / "t4", {"pid": 1, "node_id": "n", "resumed_from": -1})
    assert sweep.trial_row(pending, cfg)["status"] == "unfinished"
    done = sweep.trial_row(_Result(str(tmp_path / "t0"), {"num_timesteps": 4096, "mean_episode_return": -3.0},
                                   {"learning_rate": 3e-4, "seed": 0}), cfg)
    half = sweep.trial_row(_Result(str(tmp_path / "t1"), {"num_timesteps": 1024}, {"seed": 0}), cfg)
    assert (done["status"], half["status"]) == ("done", "unfinished")
    rows = sorted([unstarted, done, half, sweep.trial_row(_Result(str(tmp_path / "t3")), cfg)], key=sweep._row_order)
    assert len(rows) == 4  # seeds None and ints sort together
    assert sweep.interrupted({"trials": rows}) and not sweep.interrupted({"trials": [done]})


# The `rhex-gym sweep` process with Ray's sweep replaced by what an interrupted one returns (fake `ray` and
# `stable_baselines3` modules satisfy the command's import check; nothing of them is used).
DRIVER = """
import json, sys, types
sys.modules["ray"] = types.ModuleType("ray")
sys.modules["stable_baselines3"] = types.ModuleType("stable_baselines3")
from rhex_gym import cli, sweep
results = json.loads(sys.argv[1])
sweep.load_sweep_config = lambda path: sweep.SweepConfig(base={}, domain=None, out=sys.argv[2])
sweep.run_sweep = lambda cfg, **kw: results
sys.exit(cli.main(["sweep", "--config", "sweep.yaml", "--out", sys.argv[2]]))
"""


def test_interrupted_sweep_prints_the_table_and_exits_130_without_a_traceback(tmp_path):
    out = tmp_path / "exp"
    r = subprocess.run([sys.executable, "-c", DRIVER, json.dumps(interrupted_results()), str(out)],
                       capture_output=True, text=True, timeout=120, cwd="/")
    assert "Traceback" not in r.stdout + r.stderr, r.stderr
    assert r.returncode == 130, (r.returncode, r.stderr)
    assert r.stdout.count("not started") == 2 and "best: no trial finished" in r.stdout, r.stdout
    err = r.stderr.strip().splitlines()
    assert len(err) == 1 and "interrupted with 3 of 4 trials unfinished" in err[0] and "--resume" in err[0], err


def test_a_finished_sweep_exits_0(tmp_path):
    res = interrupted_results()
    res["trials"] = res["trials"][:1]
    r = subprocess.run([sys.executable, "-c", DRIVER, json.dumps(res), str(tmp_path / "exp")], capture_output=True,
                       text=True, timeout=120, cwd="/")
    assert r.returncode == 0 and not r.stderr, r.stderr


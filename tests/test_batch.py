"""The batch API: parity with single runs, determinism across threads and batch sizes, named errors,
isolation of a diverging env, pickling, and agreement with ``rhex-gym gaits``."""

import json
import pickle
import re

import numpy as np
import pytest

from rhex_gym import ActionError, BatchSim, ConfigError, RhexError, analysis, presets

OBS = list(BatchSim.obs_names)

JOG = np.array([0.53, 0.32, 0.70, 0.22, 34.2, 1.19])
LOW = np.array([0.3, 0.25, 0.4, -0.3, 10.0, 0.2])
HIGH = np.array([0.9, 0.7, 1.1, 0.3, 50.0, 2.0])
TASK = {
    "perturbation": {"probability": 0.3},
    "domain": {"c": [12.0, 22.0], "lo_rule": {"vertical_force": 1, "leg_force": 1}},
}


def actions(n, strides, seed=0):
    """Random physical actions near jogging, shape (strides, n, 6)."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(-0.15, 0.15, size=(strides, n, 6))
    return np.clip(JOG + u * (HIGH - LOW), LOW, HIGH)


def rollout(sim, acts):
    out = [sim.reset()[0]]
    for a in acts:
        obs, rew, term, trunc, info = sim.step(a)
        out.append(np.concatenate([obs.astype(np.float64), rew[:, None], info["x_position"][:, None]], axis=1))
    return out


def test_batch_equals_single_runs_bit_for_bit():
    n, acts = 7, actions(7, 6)
    batch = rollout(BatchSim(n, seed=100, task=TASK, num_threads=2), acts)
    for i in range(n):
        single = rollout(BatchSim(1, seed=100 + i, task=TASK, num_threads=1), acts[:, i : i + 1])
        for b, s in zip(batch, single):
            np.testing.assert_array_equal(b[i : i + 1], s)


def test_step_table_is_step_with_the_info_as_one_array():
    n, acts = 3, actions(3, 5)
    a, b = BatchSim(n, seed=7, task=TASK), BatchSim(n, seed=7, task=TASK)
    a.reset(), b.reset()
    assert BatchSim.info_rows == [*BatchSim.reward_names, *BatchSim.info_names]
    for act in acts:
        *head_a, info = a.step(act)
        *head_b, table = b.step_table(act)
        for x, y in zip(head_a, head_b):
            np.testing.assert_array_equal(x, y)
        assert table.shape == (len(BatchSim.info_rows), n) and list(info) == BatchSim.info_rows
        for k, name in enumerate(BatchSim.info_rows):
            np.testing.assert_array_equal(info[name], table[k], err_msg=name)
    with pytest.raises(ActionError, match="t_c"):
        b.step_table(np.full((n, 6), np.nan))


@pytest.mark.parametrize("n", [1, 7, 1024])
def test_same_seed_same_result_for_any_thread_count(n):
    acts = actions(n, 2 if n == 1024 else 5, seed=n)
    runs = [rollout(BatchSim(n, seed=7, task=TASK, num_threads=t), acts) for t in (1, 2, 4)]
    for other in runs[1:]:
        for a, b in zip(runs[0], other):
            np.testing.assert_array_equal(a, b)
    different = rollout(BatchSim(n, seed=8, task=TASK, num_threads=2), acts)
    assert not np.array_equal(runs[0][-1], different[-1])


def test_envs_of_a_batch_differ_from_each_other():
    obs, _ = BatchSim(16, seed=3, task=TASK).reset()
    assert len({row.tobytes() for row in obs}) == 16, "every env must draw its own start"


def test_jogging_through_batchsim_matches_the_gait_table():
    task = {"initial_gait": "jogging", "initial_speed": [0.58, 0.58], "initial_heading": [0.0, 0.0],
            "initial_phase": [0.0, 0.0], "max_strides": 1000}
    sim = BatchSim(1, seed=0, task=task)
    sim.reset()
    for _ in range(80):
        _, _, term, trunc, info = sim.step(JOG[None, :])
        assert not (term[0] or trunc[0])
    row = {r["gait"]: r for r in analysis.gait_table(strides=100)}["jogging"]
    assert abs(info["x_velocity"][0] - row["mean_speed"]) < 1e-6
    assert abs(info["stride_duration"][0] - row["stride_period"]) < 1e-9


@pytest.mark.parametrize(
    "bad, match",
    [
        (np.full((2, 6), np.nan), r"actions\[0\]\.t_c = NaN"),
        (np.tile(JOG, (2, 1)) * np.array([1, 1, 1, 1, np.inf, 1]), r"actions\[0\]\.k_p = inf"),
        (
            np.tile(JOG, (2, 1)) * np.array([1, 4.0, 1, 1, 1, 1]),
            r"actions\[0\]\.duty = 1.28 is outside the allowed range \[0.02, 0.98\]",
        ),
        (np.tile(JOG, (3, 1)), r"shape \(2, 6\)"),
        (np.tile(JOG, (2, 1))[:, :5], r"shape \(2, 6\)"),
        (np.tile(JOG, (2, 1)).astype(np.int64), "float32 or float64"),
        (np.tile(JOG, (2, 1)).astype(object), "float32 or float64"),
        ([[0.5] * 6] * 2, "float32 or float64"),
    ],
)
def test_bad_actions_raise_before_any_env_moves(bad, match):
    sim = BatchSim(2, seed=0)
    sim.reset()
    before = sim.get_state()
    with pytest.raises(ActionError, match=match):
        sim.step(bad)
    after = sim.get_state()
    for k in before:
        np.testing.assert_array_equal(before[k], after[k])


def test_out_of_range_names_the_env_index():
    a = np.tile(JOG, (3, 1))
    a[2, 0] = -0.1
    with pytest.raises(ActionError, match=r"actions\[2\]\.t_c = -0.1 is outside the allowed range \[0.05, 5\]"):
        BatchSim(3, seed=0).step(a)


def test_non_contiguous_and_float32_actions_are_accepted():
    wide = np.zeros((2, 12))
    wide[:, ::2] = JOG
    wide = wide[:, ::2]
    assert not wide.flags["C_CONTIGUOUS"]
    a, b, c = BatchSim(2, seed=1), BatchSim(2, seed=1), BatchSim(2, seed=1)
    ra = a.step(np.ascontiguousarray(wide))[0]
    np.testing.assert_array_equal(ra, b.step(wide)[0])
    assert c.step(wide.astype(np.float32))[0].shape == (2, len(OBS))


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        ({"config": {"robot": {"mas": 7.0}}}, ConfigError, "mas"),
        ({"config": {"robot": {"mass": -1.0}}}, ConfigError, r"robot.mass = -1"),
        ({"config": {"gait": {"t_c": 0.0}}}, ConfigError, r"gait.t_c = 0 is outside the allowed range \[0.05, 5\]"),
        ({"config": {"gait": {"duty": 1.0}}}, ConfigError, r"gait.duty = 1"),
        ({"config": {"gait": {"k_p": -1.0}}}, ConfigError, r"gait.k_p = -1"),
        ({"config": {"robot": {"k": "stiff"}}}, ConfigError, r"config.robot.k: invalid type"),
        ({"config": "/nonexistent.toml"}, ConfigError, "nonexistent"),
        ({"config": 3}, ConfigError, "must be a path, a dict"),
        ({"task": {"target_speed": [1.0, 0.5]}}, ConfigError, "lo > hi"),
        ({"task": {"domain": {"lo_rule": {"sticky": 1.0}}}}, ConfigError, "sticky"),
        ({"task": {"perturbation": {"probability": 2.0}}}, ConfigError, "probability = 2"),
        ({"num_threads": 0}, ConfigError, "num_threads = 0"),
        ({"seed": -1}, ConfigError, "seed"),
        ({"seed": [1, 2]}, ConfigError, "seed"),
    ],
)
def test_bad_configs_raise_named_errors(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        BatchSim(3, **kwargs)


def test_exception_tree():
    assert issubclass(ConfigError, RhexError) and issubclass(ActionError, RhexError)
    with pytest.raises(ConfigError, match="num_envs = 0"):
        BatchSim(0)


def test_a_diverging_env_ends_alone_and_its_neighbours_are_untouched():
    acts = actions(5, 6)
    clean = BatchSim(5, seed=11, task=TASK)
    forced = BatchSim(5, seed=11, task=TASK)
    # A very light, very stiff, unpowered robot: RK4 at 1 kHz is unstable in its stance.
    forced.set_params(2, {"mass": 0.2, "k": 1e6, "supply_voltage": 0.1})
    ref = rollout(clean, acts)
    got = rollout(forced, acts)
    assert got[-1][2, :22].tolist() != ref[-1][2, :22].tolist()
    for a, b in zip(ref, got):
        np.testing.assert_array_equal(np.delete(a, 2, axis=0), np.delete(b, 2, axis=0))
        assert np.isfinite(b).all(), "no NaN leaks into observations or rewards"
    _, _, term, trunc, info = forced.step(acts[0])
    # It ends as a fall, an impossible leg or a non-finite state (terminated), or as an event storm
    # (truncated): never as a NaN.
    assert (term[2] and info["reason"][2] in (1, 2, 3)) or (trunc[2] and info["reason"][2] == 4), info["reason"]


def test_pickle_round_trip_continues_bit_identically():
    acts = actions(4, 8)
    a = BatchSim(4, seed=5, task=TASK)
    a.reset()
    for x in acts[:3]:
        a.step(x)
    b = pickle.loads(pickle.dumps(a))
    for x in acts[3:]:
        ra, rb = a.step(x), b.step(x)
        for u, v in zip(ra[:4], rb[:4]):
            np.testing.assert_array_equal(u, v)
        for k in ra[4]:
            np.testing.assert_array_equal(ra[4][k], rb[4][k])


def test_params_state_and_trajectory_accessors():
    sim = BatchSim(2, seed=0, task={"domain": {"c": [10.0, 20.0]}})
    sim.reset()
    c0 = sim.get_params(0)["c"]
    assert 10.0 <= c0 <= 20.0
    sim.set_params(1, {"c": 5.0, "lo_rule": "leg_force"})
    sim.reset(mask=[False, True])
    assert sim.get_params(1)["c"] == 5.0 and sim.get_params(1)["lo_rule"] == "leg_force"
    assert sim.get_params(0)["c"] == c0, "masked env not reset"
    obs, info = sim.reset(options={"c": 30.0, "target_speed": 1.2})
    assert (info["c"] == 30.0).all() and np.allclose(obs[:, OBS.index("target_speed")], 1.2)
    sim.reset()
    assert sim.get_params(0)["c"] != 30.0, "options apply to one reset only"
    sim.capture([0])
    sim.step(np.tile(JOG, (2, 1)))
    tr = sim.trajectory(0)
    assert len(tr["t"]) > 100 and tr["phi"].shape == (len(tr["t"]), 2)
    assert np.all(np.diff(tr["t"]) > 0)
    with pytest.raises(ConfigError, match="index = 5"):
        sim.get_params(5)
    with pytest.raises(ConfigError, match="not capturing"):
        sim.trajectory(1)
    t_before = sim.get_state()["t"].copy()
    sim.advance(10)
    assert np.allclose(sim.get_state()["t"] - t_before, 0.01)


def test_presets_are_table_3():
    names = {p["name"]: p for p in presets()}
    assert names["running"]["k_p"] == 18.4 and names["jogging_table3"]["t_c"] == 0.23


def test_step_mask_freezes_the_masked_envs_and_their_rng():
    acts = actions(3, 4, seed=2)
    a, b = BatchSim(3, seed=9, task=TASK), BatchSim(3, seed=9, task=TASK)
    a.reset()
    b.reset()
    frozen = b.get_state()
    for x in acts:
        b.step(np.where(np.array([[True], [False], [True]]), x, np.nan), mask=[True, False, True])
    assert b.get_state()["t"][1] == frozen["t"][1], "a masked-out env does not move"
    for x in acts:
        a.step(x)
    # Env 1 then runs exactly as if it had never been masked (its RNG did not advance).
    ra = a.step(acts[0])[0]
    single = BatchSim(1, seed=10, task=TASK)
    single.reset()
    for x in acts[:1]:
        rs = single.step(x[1:2])[0]
    rb = b.step(np.tile(acts[0][1], (3, 1)), mask=[False, True, False])[0]
    np.testing.assert_array_equal(rb[1], rs[0])
    assert ra.shape == rb.shape


def test_overrides_are_per_field_and_leave_the_other_draws_alone():
    task = {"domain": {"c": [10.0, 20.0], "k": [1200.0, 1800.0]}}
    a, b = BatchSim(1, seed=4, task=task), BatchSim(1, seed=4, task=task)
    b.set_params(0, {"c": 15.0})
    oa, _ = a.reset(seed=4)
    ob, _ = b.reset(seed=4)
    pa, pb = a.get_params(0), b.get_params(0)
    assert pb["c"] == 15.0 and pa["c"] != 15.0
    assert pb["k"] == pa["k"], "k is still drawn from the spec, from the same stream"
    b.set_params(0, {"c": None})
    b.reset(seed=4)
    assert b.get_params(0)["c"] == pa["c"]


def test_capture_continues_across_resets():
    sim = BatchSim(1, seed=0)
    sim.capture([0])
    sim.step(JOG[None, :])
    sim.reset()
    sim.step(JOG[None, :])
    tr = sim.trajectory(0)
    assert np.sum(np.diff(tr["t"]) < 0) == 1, "two episodes in one capture, each in time order"
    st = sim.get_state()
    assert st["phi"].shape == (1, 2) and st["zeta"].shape == (1, 2)


class _Forged:
    """Pickles as a BatchSim whose state is the given bytes (as a tampered file would)."""

    def __init__(self, state: bytes):
        self.state = state

    def __reduce__(self):
        return (BatchSim, (1,), self.state)


def _state(sim) -> tuple[list, int]:
    return json.loads(sim.__getstate__())


def _restored(state) -> BatchSim:
    b = BatchSim(1, seed=0)
    b.__setstate__(json.dumps(state).encode())
    return b


@pytest.mark.parametrize(
    "where, value, named",
    [
        (("base", "robot", "mass"), -5.0, "robot.mass = -5"),
        (("base", "robot", "leg_length"), 0.0, "robot.leg_length = 0"),
        (("base", "robot", "gravity"), 1e300, "robot.gravity"),
        (("sim", "robot", "gravity"), 1e300, "sim.robot.gravity"),
        (("sim", "robot", "mass"), 9.0, "sim.robot differs"),
        (("domain", "mass"), -5.0, "domain.mass = -5"),
        (("sim", "clock", "commanded", "t_c"), 100.0, "sim.clock.commanded.t_c = 100"),
        (("sim", "next_sub"), 0, "sim.next_sub = 0"),
        (("sim", "contact", 0), {"Stance": {"foot_y": 1e3, "armed": True}}, "sim.contact[0]"),
    ],
)
def test_an_unpickled_state_is_checked_as_construction_is(where, value, named):
    a = BatchSim(2, seed=3, task=TASK)
    a.step(np.tile(JOG, (2, 1)))
    state = _state(a)
    at = state[0][1]
    for key in where[:-1]:
        at = at[key]
    at[where[-1]] = value
    with pytest.raises(ConfigError, match=re.escape(named)) as e:
        _restored(state)
    assert "BatchSim state: envs[1]." in str(e.value)
    with pytest.raises(ConfigError, match=re.escape(named)):
        pickle.loads(pickle.dumps(_Forged(json.dumps(state).encode())))


def test_the_constructor_names_the_same_field():
    with pytest.raises(ConfigError, match=re.escape("robot.mass = -5")):
        BatchSim(1, config={"robot": {"mass": -5.0}})


def test_truncated_and_type_confused_states_are_refused():
    a = BatchSim(2, seed=3, task=TASK)
    raw = a.__getstate__()
    for cut in (0, 1, len(raw) // 2, len(raw) - 1):
        with pytest.raises(ConfigError, match="BatchSim state"):
            BatchSim(1).__setstate__(raw[:cut])
    for bad in ([], [[], 1], [_state(a)[0], 0], [_state(a)[0], "two"], {"envs": 1}, "x", 3):
        with pytest.raises(ConfigError, match="BatchSim state"):
            BatchSim(1).__setstate__(json.dumps(bad).encode())
    with pytest.raises(TypeError):
        BatchSim(1).__setstate__("not bytes")


def test_a_refused_state_leaves_the_object_as_it_was():
    b = BatchSim(3, seed=4)
    before = b.__getstate__()
    with pytest.raises(ConfigError):
        b.__setstate__(b"{}")
    assert b.__getstate__() == before and b.num_envs == 3


def test_threads_sharing_one_batch_are_serialised():
    # step releases the GIL, so without the core's lock a second thread's call would meet pyo3's
    # borrow flag ("Already borrowed"). Each call is atomic: 4 threads x 5 steps of one action end
    # exactly where 20 steps from one thread end.
    import threading

    acts = np.tile(JOG, (64, 1))
    shared = BatchSim(64, seed=9, num_threads=2, task=TASK)
    errors: list[BaseException] = []

    def work():
        try:
            for _ in range(5):
                shared.step(acts)
                shared.get_state()
                shared.get_params(3)
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    alone = BatchSim(64, seed=9, num_threads=2, task=TASK)
    for _ in range(20):
        alone.step(acts)
    assert shared.__getstate__() == alone.__getstate__()


def test_a_diverging_state_leaves_no_nan_in_the_reward_or_info():
    # Found by the restore fuzz: a finite but absurd speed overflows the stride's energy and distance.
    # (`set_state` refuses it now; a restored state is validated as a state, not against these bounds.)
    state = _state(BatchSim(2, seed=0))
    state[0][1]["sim"]["x"][2] = 1e300
    sim = _restored(state)
    obs, rew, term, trunc, info = sim.step(np.tile(JOG, (2, 1)))
    assert np.isfinite(obs).all() and np.isfinite(rew).all()
    assert all(np.isfinite(v).all() for v in info.values())
    assert term[1] or trunc[1]

"""Property-based robustness of the Python boundary: every generated action, parameter set or config
either runs (with finite observations and rewards) or raises the project's named exception with a
message that names the field and the allowed range. Never a crash, a hang or a NaN.

``HYPOTHESIS_PROFILE=nightly`` (``make fuzz``) runs 25 000 cases per test (10^5 in all); CI runs 150.
"""

import json
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from rhex_gym import ActionError, BatchSim, ConfigError, RhexError

settings.register_profile("ci", max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("nightly", max_examples=25_000, deadline=None, suppress_health_check=list(HealthCheck))
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

N = 3
JOG = [0.53, 0.32, 0.70, 0.22, 34.2, 1.19]
# Mostly plausible values, with the edge cases mixed in.
edgy = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1e300, 5e-324, 0.05, 5.0, 0.02, 0.98, 3.1, 1000.0, 100.0]),
    st.floats(0.0, 2.0),
)


@pytest.fixture(scope="module")
def sim():
    return BatchSim(N, seed=0, num_threads=1, task={"max_strides": 10**6})


def check_outputs(out):
    obs, rew, term, trunc, info = out
    assert obs.dtype == np.float32 and obs.shape == (N, len(BatchSim.obs_names))
    assert np.isfinite(obs).all() and np.isfinite(rew).all()
    for k, v in info.items():
        assert np.isfinite(v).all(), k


def mixed_rows():
    """(N, 6) float64 arrays whose rows are a jogging gait with some fields replaced."""
    return st.lists(st.lists(st.one_of(st.none(), edgy), min_size=6, max_size=6), min_size=N, max_size=N).map(
        lambda rows: np.array([[JOG[j] if v is None else v for j, v in enumerate(r)] for r in rows])
    )


@given(actions=st.one_of(mixed_rows(), hnp.arrays(np.float64, (N, 6), elements=edgy)))
def test_actions_run_or_raise_a_named_error(sim, actions):
    try:
        out = sim.step(actions)
    except ActionError as e:
        msg = str(e)
        assert "actions[" in msg and "allowed range" in msg, msg
        return
    assert np.isfinite(actions).all()
    check_outputs(out)
    if out[2].any() or out[3].any():
        sim.reset(mask=list(out[2] | out[3]))


@given(
    arr=st.one_of(
        hnp.arrays(st.sampled_from([np.int64, np.int8, np.bool_, np.complex128, np.float16]), (N, 6)),
        hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=3, max_side=7)),
        st.lists(st.floats(), max_size=8),
        st.text(max_size=5),
        st.none(),
    )
)
def test_wrong_shapes_and_dtypes_raise_action_errors(sim, arr):
    if isinstance(arr, np.ndarray) and arr.shape == (N, 6) and arr.dtype == np.float64:
        return
    with pytest.raises(ActionError, match=r"shape|float32 or float64"):
        sim.step(arr)


@given(
    params=st.dictionaries(
        st.sampled_from(["c", "k", "mass", "supply_voltage", "clock_jitter", "lo_rule", "kk", "C"]),
        st.one_of(edgy, st.text(max_size=6), st.sampled_from(["leg_force", "sticky"]), st.none()),
        max_size=4,
    )
)
def test_per_env_params_apply_or_raise_a_named_error(params):
    sim = BatchSim(2, seed=1, num_threads=1)
    try:
        sim.set_params(1, params)
    except ConfigError as e:
        msg = str(e)
        assert any(k in msg for k in params), msg
        return
    obs, info = sim.reset()
    assert np.isfinite(obs).all()
    out = sim.step(np.tile(JOG, (2, 1)))
    assert np.isfinite(out[0]).all() and np.isfinite(out[1]).all()


TABLES = {
    "robot": ["gravity", "mass", "leg_length", "k", "c", "legs_per_tripod", "mas"],
    "motor": ["gear_ratio", "efficiency", "supply_voltage", "armature_resistance", "speed_constant", "volts"],
    "plant": ["lo_rule", "torque", "control_rate", "substeps", "min_height", "integrator", "tick"],
    "gait": ["preset", "t_c", "duty", "phi_s", "phi_o", "k_p", "k_d", "period"],
    "initial": ["speed", "heading", "phase", "height"],
    "extra": ["x"],
}
values = st.one_of(
    edgy,
    st.integers(-5, 10**7),
    st.text(max_size=8),
    st.sampled_from(["vertical_force", "rk5", "off", "jogging", "running", "motor"]),
    st.lists(st.floats(), max_size=2),
    st.booleans(),
)
configs = st.dictionaries(
    st.sampled_from(sorted(TABLES)),
    st.dictionaries(st.sampled_from(sum(TABLES.values(), [])), values, max_size=3),
    max_size=3,
)


@given(config=configs)
def test_configs_build_or_raise_a_named_error(config):
    try:
        sim = BatchSim(1, config=config, seed=0, num_threads=1)
    except ConfigError as e:
        msg = str(e)
        named = [k for t in config.values() for k in t] + list(config)
        assert any(k in msg for k in named), msg
        return
    except RhexError as e:  # pragma: no cover - any other core error is a bug here
        pytest.fail(f"unexpected {type(e).__name__}: {e}")
    out = sim.step(np.array([JOG]))
    assert np.isfinite(out[0]).all() and math.isfinite(float(out[1][0]))


def _leaves(x, path=()):
    """Every leaf path of a JSON value."""
    if isinstance(x, dict):
        for k, v in x.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(x, list) and x:
        for i, v in enumerate(x):
            yield from _leaves(v, (*path, i))
    else:
        yield path


def _valid_state() -> bytes:
    b = BatchSim(2, seed=2, num_threads=1, task={"perturbation": {"probability": 0.5}})
    for _ in range(3):
        b.step(np.tile(JOG, (2, 1)))
    return b.__getstate__()


STATE = _valid_state()
STATE_LEAVES = [p for p in _leaves(json.loads(STATE)) if "record" not in p]
state_values = st.one_of(edgy.filter(math.isfinite), st.integers(-(2**70), 2**70), st.text(max_size=4),
                         st.none(), st.booleans(), st.lists(st.floats(allow_nan=False), max_size=3),
                         st.sampled_from([{}, [], {"Stance": {"foot_y": 0.0, "armed": True}}]))


def _restore_and_step(raw: bytes) -> None:
    b = BatchSim(1, seed=0)
    try:
        b.__setstate__(raw)
    except ConfigError as e:
        assert "BatchSim state" in str(e), e
        return
    out = b.step(np.tile(JOG, (b.num_envs, 1)))
    assert np.isfinite(out[0]).all() and np.isfinite(out[1]).all()


@given(edits=st.lists(st.tuples(st.sampled_from(STATE_LEAVES), state_values), min_size=1, max_size=3))
def test_mutated_states_restore_and_run_or_raise_a_named_error(edits):
    state = json.loads(STATE)
    for path, value in edits:
        at = state
        for key in path[:-1]:
            at = at[key]
        at[path[-1]] = value
    _restore_and_step(json.dumps(state).encode())


@given(cut=st.integers(0, len(STATE)), junk=st.binary(max_size=8))
def test_truncated_states_raise_a_named_error(cut, junk):
    _restore_and_step(STATE[:cut] + junk)

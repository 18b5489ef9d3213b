"""rhex_gym.ranges: the one Python range check, written as the core writes its (src/error.rs check_range), and
the fronts that use it (env inputs, CLI flags, the sweep config)."""

from __future__ import annotations

import argparse
import math

import pytest
import yaml

from rhex_gym import BatchSim, ConfigError, ranges
from rhex_gym.commands import flags
from rhex_gym.envs import inputs

# Plain and exponent forms, both sides of the switch at 1e9, shortest digits, the non-finite values.
VALUES = [100.5, 101.0, 100.1, -100.000001, 999999999.5, 1e9, 123456789.25, 1.23456789012e11, 1e12, 1.5e12,
          2.5e15, 1e16, 1e21, 1e22, -1e300, 1.7976931348623157e308, math.nan, math.inf, -math.inf]


@pytest.mark.parametrize("v", VALUES)
def test_a_value_out_of_range_reads_as_the_cores_message(v):
    sim = BatchSim(1, seed=0)
    with pytest.raises(ConfigError) as e:
        sim.set_state(0, {"vy": v})  # the core: state.vy in [-100, 100]
    assert str(e.value) == ranges.outside("state.vy", ranges.readable(v), -100.0, 100.0)


def test_an_open_end_reads_as_the_cores():
    sim = BatchSim(1, seed=0)
    with pytest.raises(ConfigError) as e:
        sim.set_state(0, {"z": 0.0})  # the core: state.z in (0, 1000]
    assert str(e.value) == ranges.outside("state.z", "0", 0.0, 1000.0, lo_open=True)


def test_small_numbers_and_ints():
    # The core's switch to exponent form below 1e-5 (Rust's {:e}: no '+', no zero padding).
    assert [ranges.readable(v) for v in (1e-5, 1.5e-5, 1e-6, 1.5e-14, 0.02, 0.0, -0.0, 3.0)] == \
        ["0.00001", "0.000015", "1e-6", "1.5e-14", "0.02", "0", "-0", "3"]
    assert ranges.readable(2**64 - 1) == "18446744073709551615"  # an int in full
    assert ranges.interval(1, math.inf) == "[1, inf)" and ranges.interval(-math.inf, 0.5, hi_open=True) == "(-inf, 0.5)"
    assert not ranges.inside(2**64, 0, 2**64 - 1)  # exact for ints (as floats the two are equal)
    assert not ranges.inside(math.nan, -math.inf, math.inf)


def test_env_inputs_use_it():
    with pytest.raises(ConfigError) as e:
        inputs.integer("num_envs", 0, 1)
    assert str(e.value) == "num_envs = 0 is outside the allowed range [1, inf)"
    with pytest.raises(ConfigError, match=r"^i = 5 is outside the allowed range \[0, 3\]$"):
        inputs.integer("i", 5, 0, 3)


def test_cli_flags_use_it():
    with pytest.raises(argparse.ArgumentTypeError) as e:
        flags.floats_in(0.0, 10.0)("1,12.5")
    assert str(e.value) == "12.5 is outside the allowed range [0, 10]"
    with pytest.raises(argparse.ArgumentTypeError, match=r"^0 is outside the allowed range \[1, inf\)$"):
        flags.int_in(1)("0")


@pytest.mark.parametrize("extra, match", [
    ({"timesteps": 0}, r"^timesteps = 0 is outside the allowed range \[1, inf\)$"),
    ({"max_failures": -1}, r"^max_failures = -1 is outside the allowed range \[0, inf\)$"),
    ({"resources": {"cpu": 0}}, r"^resources.cpu = 0 is outside the allowed range \(0, 1024\]$"),
    ({"timesteps": math.inf}, r"^timesteps = inf must be an integer$"),  # not an OverflowError from int(inf)
    ({"seeds": [math.nan]}, r"^seeds\[0\] = nan must be an integer$"),
])
def test_the_sweep_config_uses_it(tmp_path, extra, match):
    from rhex_gym.ray.sweep import load_sweep_config

    (tmp_path / "train.yaml").write_text(yaml.safe_dump({"RHexSLIP-v0": {"n_envs": 2}}))
    (tmp_path / "sweep.yaml").write_text(yaml.safe_dump({"train": "train.yaml", **extra}))
    with pytest.raises(ConfigError, match=match):
        load_sweep_config(tmp_path / "sweep.yaml")


def test_unnamed_is_outside_without_the_field():
    assert ranges.unnamed("12.5", 0.0, 10.0) == "12.5 is outside the allowed range [0, 10]"
    assert ranges.outside("x", "1", 0, 1, hi_open=True) == "x = " + ranges.unnamed("1", 0, 1, hi_open=True)


def test_cli_flags_refuse_what_the_interval_excludes():
    # The flags' test is ranges.inside: a 30-digit integer is out of [0, 2**64 - 1] (exactly, not as a float),
    # NaN and inf are out of every interval, the ends are in.
    big = "1" * 30
    with pytest.raises(argparse.ArgumentTypeError) as e:
        flags.int_in(0, flags.MAX_SEED)(big)
    assert str(e.value) == ranges.unnamed(big[:40], 0, flags.MAX_SEED)
    assert flags.int_in(0, flags.MAX_SEED)(str(flags.MAX_SEED)) == flags.MAX_SEED
    for text in ("nan", "inf", "-inf"):
        with pytest.raises(argparse.ArgumentTypeError, match=rf"^{text} is outside the allowed range \[0, 10\]$"):
            flags.floats_in(0.0, 10.0)(text)
    assert flags.floats_in(0.0, 10.0)("0, 10") == [0.0, 10.0]


# The training config's keys: the value as given (repr: a YAML string stays quoted), the interval as ranges writes it.
@pytest.mark.parametrize("key, v, lo, hi, lo_open, hi_open", [
    ("gamma", 1.5, 0, 1, False, False),
    ("gamma", "1.5", 0, 1, False, False),  # YAML reads 1.5e0 without a dot as a string; checked as a number
    ("learning_rate", 0.0, 0, math.inf, True, False),
    ("learning_rate", math.nan, 0, math.inf, True, False),
    ("n_steps", 0, 1, math.inf, False, False),
    ("ent_coef", 10**400, -math.inf, math.inf, False, False),  # too large for a float: out, not OverflowError
])
def test_the_training_config_uses_it(key, v, lo, hi, lo_open, hi_open):
    from rhex_gym.rl.config import parse_hyperparameters

    with pytest.raises(ConfigError) as e:
        parse_hyperparameters("ppo", {key: v}, n_envs=2)
    assert str(e.value) == ranges.outside(f"RHexSLIP-v0.{key}", repr(v), lo, hi, lo_open, hi_open)


def test_the_training_configs_own_checks_use_it():
    from rhex_gym.rl.config import parse_hyperparameters, parse_residual

    with pytest.raises(ConfigError) as e:
        parse_hyperparameters("ppo", {"batch_size": 1}, n_envs=2)
    assert str(e.value).startswith(ranges.outside("RHexSLIP-v0.batch_size", "1", 2, math.inf) + " (advantage")
    for scale in (0, 2.5, math.nan, "big", 10**400):
        with pytest.raises(ConfigError) as e:
            parse_residual({"base": "control:lqr", "scale": scale})
        assert str(e.value) == ranges.outside("rhex_gym.residual.scale", repr(scale), 0, 2, lo_open=True)
    assert parse_residual({"base": "control:lqr", "scale": 2})["scale"] == 2.0  # the closed end


@pytest.mark.parametrize("field, v, lo, hi", [("seed", -1, 0, 2**32 - 1), ("seed", 2**32, 0, 2**32 - 1),
                                              ("num_timesteps", -5, 0, math.inf)])
def test_the_checkpoint_record_uses_it(tmp_path, field, v, lo, hi):
    import json

    from rhex_gym.rl import checkpoint as ck

    rec = {"format": ck.FORMAT, "num_timesteps": 32, "files": {"model": "m.zip", "state": "s.json"},
           "sha256": {"model": "0" * 64, "state": "f" * 64}, "algo": "ppo", "seed": 0, field: v}
    (tmp_path / ck.CHECKPOINT).write_text(json.dumps(rec))
    with pytest.raises(ConfigError) as e:
        ck.read(tmp_path)
    assert str(e.value) == f"{tmp_path / ck.CHECKPOINT}: {ranges.outside(field, repr(v), lo, hi)}"

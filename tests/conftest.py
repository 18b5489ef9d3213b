"""Shared fixtures. The SciPy reference model lives in benchmarks/ (not in the package): load it by path."""

import importlib.util
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def scipy_model():
    pytest.importorskip("scipy")
    spec = importlib.util.spec_from_file_location("scipy_model", ROOT / "benchmarks" / "scipy_model.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod

"""Shared fixtures. The SciPy reference model lives in reference/ (not in the package): load it by path."""

import importlib.util
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope="session")
def scipy_model():
    pytest.importorskip("scipy")
    spec = importlib.util.spec_from_file_location("scipy_model", ROOT / "reference" / "scipy_model.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="session")
def cli():
    """The installed console script, run as a user runs it: ``cli("gaits", "--json")`` returns the
    finished process (its return code, stdout and stderr as text)."""
    exe = pathlib.Path(sys.executable).parent / "rhex-gym"

    def run(*args: str, timeout: float | None = None) -> subprocess.CompletedProcess:
        return subprocess.run([str(exe), *args], capture_output=True, text=True, check=False, timeout=timeout)

    return run

"""The portable wheel of ``make wheel`` (dist/, or RHEX_WHEEL_DIR): one abi3 wheel for CPython >= 3.10 on manylinux2014
(glibc >= 2.17), installed into a fresh venv with no Rust toolchain on PATH, where the smoke tests run.

Skips when no wheel was built (``make test-wheel`` builds it and sets RHEX_REQUIRE_WHEEL=1, so there a
missing wheel fails)."""

from __future__ import annotations

import os
import pathlib
import re
import shutil
import subprocess
import sys
import zipfile

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.wheel
SMOKE_TESTS = ["tests/test_install.py", "tests/test_batch.py", "tests/test_gaits_cli.py"]


@pytest.fixture(scope="module")
def wheel() -> pathlib.Path:
    folder = ROOT / os.environ.get("RHEX_WHEEL_DIR", "dist")
    found = sorted(folder.glob("rhex_gym-*-cp310-abi3-manylinux*.whl"), key=lambda p: p.stat().st_mtime)
    if not found:
        if os.environ.get("RHEX_REQUIRE_WHEEL") == "1":
            pytest.fail(f"no portable wheel in {folder} (make wheel)")
        pytest.skip(f"no portable wheel in {folder} (make wheel builds it)")
    return found[-1]


def test_wheel_is_abi3_and_manylinux2014(wheel):
    with zipfile.ZipFile(wheel) as z:
        meta = next(n for n in z.namelist() if n.endswith(".dist-info/WHEEL"))
        tags = re.findall(r"^Tag: (\S+)$", z.read(meta).decode(), re.M)
        so = [n for n in z.namelist() if n.startswith("rhex_gym/_rhex") and n.endswith(".so")]
        assert len(so) == 1 and ".abi3." in so[0]
        binary = z.read(so[0])
    assert tags and all(t.startswith("cp310-abi3-manylinux") for t in tags), tags
    assert any("manylinux_2_17" in t or "manylinux2014" in t for t in tags), tags
    # the extension asks for no glibc symbol newer than 2.17 (what the tag promises)
    versions = {tuple(int(x) for x in m) for m in re.findall(rb"GLIBC_(\d+)\.(\d+)", binary)}
    assert versions and max(versions) <= (2, 17), sorted(versions)[-3:]


def test_wheel_installs_and_runs_without_rust(wheel, tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    # PATH without cargo, rustc or maturin: only the fresh venv and the system's bin folders
    path = os.pathsep.join([str(venv / "bin"), "/usr/bin", "/bin"])
    for tool in ("cargo", "rustc", "maturin"):
        assert shutil.which(tool, path=path) is None, f"{tool} is on the test PATH"
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CARGO", "RUSTUP", "VIRTUAL_ENV", "PYTHON"))}
    env["PATH"] = path
    pip = [str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    subprocess.run([*pip, str(wheel), "pytest>=7", "hypothesis>=6"], check=True, env=env, cwd=tmp_path,
                   timeout=600)
    smoke = (
        "import pickle, numpy as np, gymnasium as gym, rhex_gym\n"
        "print(rhex_gym._rhex.__file__)\n"
        "sim = rhex_gym.BatchSim(4, seed=0)\n"
        "sim.reset()\n"
        "jog = np.tile([0.53, 0.32, 0.70, 0.22, 34.2, 1.19], (4, 1))\n"
        "obs, r, term, trunc, info = sim.step(jog)\n"
        "assert obs.shape == (4, len(rhex_gym.BatchSim.obs_names)) and np.isfinite(obs).all() and not term.any()\n"
        "env = gym.make('RHexSLIP-v0'); env.reset(seed=0); env.step(env.action_space.sample())\n"
        "e = pickle.loads(pickle.dumps(rhex_gym.ConfigError('x')))\n"
        "assert type(e) is rhex_gym.ConfigError\n"
        "print('smoke ok')\n"
    )
    out = subprocess.run([str(py), "-c", smoke], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "smoke ok" in out.stdout and str(venv) in out.stdout  # the fresh venv's copy, not this checkout's
    gaits = subprocess.run([str(venv / "bin" / "rhex-gym"), "gaits", "--strides", "20"], env=env, cwd=tmp_path,
                           capture_output=True, text=True, timeout=120)
    assert gaits.returncode == 0 and "jogging" in gaits.stdout, gaits.stderr
    # the repository's smoke tests against the installed wheel (importlib mode: not ./rhex_gym)
    # (the pytest script, not python -m pytest, which would put this checkout on sys.path)
    tests = subprocess.run([str(venv / "bin" / "pytest"), "-q", "-p", "no:cacheprovider", *SMOKE_TESTS], env=env,
                           cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert tests.returncode == 0, tests.stdout[-3000:] + tests.stderr[-2000:]
    assert re.search(r"\d+ passed", tests.stdout) and " failed" not in tests.stdout

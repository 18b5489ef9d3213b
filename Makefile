# The few verbs everyone needs. Everything installs into a local venv, so a fresh machine needs
# only the Rust toolchain and Python 3.10+.
VENV ?= .venv
PY := $(VENV)/bin/python
BIN := $(VENV)/bin

.PHONY: setup demo test test-core test-sb3 test-rust test-python lint bench sb3 clean figures fuzz ray test-ray wheel test-wheel

$(BIN)/activate:
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

# Builds the Rust core (release, LTO) into a wheel and installs it with the test tools.
setup: $(BIN)/activate
	$(PY) -m pip install -q maturin
	$(PY) -m pip install -q ".[test,eval,dataset]"

# The `sb3` extra of pyproject.toml, installed by name so the wheel is not built a second time.
sb3: setup
	$(PY) -m pip install -q "stable-baselines3>=2.3" "tensorboard>=2.10"

# Every test again with stable-baselines3 (and torch) installed: the SB3 VecEnv, PPO smoke, training.
test-sb3: sb3
	$(BIN)/pytest -q -m "not ray and not wheel" tests

# The `ray` extra by name (torch came with sb3): Ray Tune and RLlib.
ray: sb3
	$(PY) -m pip install -q "ray[tune,rllib]>=2.60,<3"

# The Ray tests with Ray installed: they start a two-node loopback cluster themselves and stop it by pid;
# tests/ray_cleanup.py then stops whatever a killed run left (by the pids it recorded), whatever the outcome.
test-ray: ray
	timeout 900 $(BIN)/pytest -q tests/test_ray.py tests/test_rllib_registration.py; rc=$$?; $(PY) tests/ray_cleanup.py; exit $$rc

# A portable wheel for cluster nodes without Rust (dist/): abi3 (CPython >= 3.10), manylinux2014
# (glibc >= 2.17), linked by zig (ziglang from PyPI) so that the tag holds. maturin finds zig through
# the venv's python, hence the PATH.
wheel: setup
	$(PY) -m pip install -q "ziglang>=0.13"
	PATH="$(abspath $(BIN)):$$PATH" $(BIN)/maturin build --release --zig --compatibility manylinux2014 --out dist

# The same wheel built without LTO (faster; it is the portability under test, not the speed) into
# target/wheel-test, installed into a fresh venv with no Rust on PATH, where the smoke tests run.
test-wheel: setup
	$(PY) -m pip install -q "ziglang>=0.13"
	rm -rf target/wheel-test
	PATH="$(abspath $(BIN)):$$PATH" CARGO_PROFILE_RELEASE_LTO=false CARGO_PROFILE_RELEASE_CODEGEN_UNITS=16 \
		$(BIN)/maturin build --release --zig --compatibility manylinux2014 --out target/wheel-test
	RHEX_WHEEL_DIR=target/wheel-test RHEX_REQUIRE_WHEEL=1 $(BIN)/pytest -q tests/test_wheel.py

# The main job: the gait table, then the open-loop baselines on RHexSLIP-v0 (about 30 s on 2 cores;
# table, JSON, CSV and plot in results/benchmark).
demo: setup
	$(BIN)/rhex-gym gaits
	$(BIN)/rhex-gym baselines

lint:
	cargo fmt --check
	cargo clippy --all-targets -- -D warnings
	cargo clippy --features python -- -D warnings
	$(BIN)/ruff check rhex_gym tests reference scripts examples
	cd /tmp && $(abspath $(PY)) -m mypy.stubtest rhex_gym._rhex

test-rust:
	cargo test --release

# pytest runs from the repo root with importlib mode, so it imports the installed wheel, not ./rhex_gym.
test-python:
	$(BIN)/pytest -q -m "not ray and not wheel" tests

# Every test: lint, cargo test, pytest without SB3 (its tests skip), then pytest again with SB3 and torch,
# then the Ray tests (two-node loopback cluster) and the portable wheel in a fresh venv.
test: test-core test-sb3 test-ray test-wheel

test-core: setup lint test-rust test-python

bench: setup
	$(BIN)/rhex-gym bench

clean:
	rm -rf $(VENV) target

# The README's figures and result files, regenerated from the code as it is.
figures: setup
	mkdir -p docs/figures
	$(BIN)/rhex-gym gaits --strides 300 > docs/figures/gaits.txt
	for r in leg_force literal_eq14 rest_length; do $(BIN)/rhex-gym gaits --strides 300 --lo-rule $$r; done > docs/figures/gaits_lo_rules.txt
	$(BIN)/rhex-gym analyze --gait all --plot docs/figures > docs/figures/analyze.txt
	$(BIN)/rhex-gym analyze --gait all --json > docs/figures/analyze.json
	$(BIN)/rhex-gym analyze --config configs/slip.toml > docs/figures/analyze_slip.txt
	$(BIN)/rhex-gym attractor --gait jogging --lo-rule leg_force --plot docs/figures > docs/figures/attractor.txt
	$(BIN)/rhex-gym attractor --config configs/nonperiodic_leg_force.toml --lo-rule leg_force --plot docs/figures >> docs/figures/attractor.txt
	$(BIN)/rhex-gym attractor --config configs/nonperiodic_leg_force.toml --lo-rule vertical_force --strides 400 >> docs/figures/attractor.txt
	$(BIN)/rhex-gym claims > docs/figures/claims.txt
	$(BIN)/rhex-gym claims --json > docs/figures/claims.json
	$(BIN)/rhex-gym claims --readings --out docs/figures/readings.json > docs/figures/readings.md
	$(BIN)/rhex-gym library --plot docs/figures > docs/figures/library.txt
	rm -f docs/figures/atlas_jogging.json
	$(BIN)/rhex-gym atlas --out docs/figures/atlas_jogging.json --plot docs/figures
	$(BIN)/rhex-gym terrain --plot docs/figures | grep -v "^wrote" > docs/figures/terrain.txt
	$(BIN)/rhex-gym terrain --json > docs/figures/terrain.json
	$(BIN)/rhex-gym render --gait jogging --out docs/figures/jogging.gif --no-mp4 > docs/figures/jogging.txt
	$(BIN)/rhex-gym render --gait jogging --step -0.03 --out docs/figures/jogging_step.gif --no-mp4 > docs/figures/jogging_step.txt
	$(BIN)/rhex-gym baselines --conditions nominal,rough --policy control:lqr --out docs/figures/rl_rough \
		--no-progress | grep -v -e '^wrote' -e '^(' > docs/figures/rl_rough/baselines.txt

# Nightly-sized robustness run: 10^5 random core cases and 10^5 hypothesis cases through the API.
fuzz: setup
	RHEX_FUZZ_CASES=100000 cargo test --release --test robustness -- --nocapture
	HYPOTHESIS_PROFILE=nightly $(BIN)/pytest -q tests/test_properties.py

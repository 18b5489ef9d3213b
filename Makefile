# The few verbs everyone needs. Everything installs into a local venv, so a fresh machine needs
# only the Rust toolchain and Python 3.10+.
VENV ?= .venv
PY := $(VENV)/bin/python
BIN := $(VENV)/bin

.PHONY: setup demo test test-core test-sb3 test-rust test-python lint bench sb3 clean figures fuzz

$(BIN)/activate:
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip

# Builds the Rust core (release, LTO) into a wheel and installs it with the test tools.
setup: $(BIN)/activate
	$(PY) -m pip install -q maturin
	$(PY) -m pip install -q ".[test]"

# The `sb3` extra of pyproject.toml, installed by name so the wheel is not built a second time.
sb3: setup
	$(PY) -m pip install -q "stable-baselines3>=2.3" "tensorboard>=2.10"

# Every test again with stable-baselines3 (and torch) installed: the SB3 VecEnv, PPO smoke, training.
test-sb3: sb3
	$(BIN)/pytest -q tests

# The main job: the gait table, then the open-loop baselines on RHexSLIP-v0 (about 30 s on 2 cores;
# table, JSON, CSV and plot in results/benchmark).
demo: setup
	$(BIN)/rhex-gym gaits
	$(BIN)/rhex-gym baselines

lint:
	cargo fmt --check
	cargo clippy --all-targets -- -D warnings
	cargo clippy --features python -- -D warnings
	$(BIN)/ruff check rhex_gym tests benchmarks
	cd /tmp && $(abspath $(PY)) -m mypy.stubtest rhex_gym._rhex

test-rust:
	cargo test --release

# pytest runs from the repo root with importlib mode, so it imports the installed wheel, not ./rhex_gym.
test-python:
	$(BIN)/pytest -q tests

# Every test: lint, cargo test, pytest without SB3 (its tests skip), then pytest again with SB3 and torch.
test: test-core test-sb3

test-core: setup lint test-rust test-python

bench: setup
	$(BIN)/rhex-gym bench

clean:
	rm -rf $(VENV) target

# The README's figures and result files, regenerated from the code as it is.
figures: setup
	mkdir -p docs/figures
	$(BIN)/rhex-gym gaits > docs/figures/gaits.txt
	for r in leg_force literal_eq14 rest_length; do $(BIN)/rhex-gym gaits --lo-rule $$r; done > docs/figures/gaits_lo_rules.txt
	$(BIN)/rhex-gym analyze --gait all --plot docs/figures > docs/figures/analyze.txt
	$(BIN)/rhex-gym analyze --gait all --json > docs/figures/analyze.json
	$(BIN)/rhex-gym analyze --config configs/slip.toml > docs/figures/analyze_slip.txt
	$(BIN)/rhex-gym attractor --gait jogging --lo-rule leg_force --plot docs/figures > docs/figures/attractor.txt
	$(BIN)/rhex-gym attractor --config configs/nonperiodic_leg_force.toml --lo-rule leg_force --plot docs/figures >> docs/figures/attractor.txt
	$(BIN)/rhex-gym attractor --config configs/nonperiodic_leg_force.toml --lo-rule vertical_force --strides 100 >> docs/figures/attractor.txt
	rm -f docs/figures/atlas_jogging.json
	$(BIN)/rhex-gym atlas --out docs/figures/atlas_jogging.json --plot docs/figures

# Nightly-sized robustness run: 10^5 random core cases and 10^5 hypothesis cases through the API.
fuzz: setup
	RHEX_FUZZ_CASES=100000 cargo test --release --test robustness -- --nocapture
	HYPOTHESIS_PROFILE=nightly $(BIN)/pytest -q tests/test_properties.py

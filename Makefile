# HalfFold: one command each for the main job and for the whole test suite, on a fresh machine
# with Rust and Python >= 3.10:
#
#   make bench  # the main job: every agent of the paper's Table I on the quick preset of the frozen suite
#   make demo   # creates .venv, installs what it needs, builds the package, folds two cloths
#   make test   # the same set-up, then lint, cargo test --workspace --release, pytest tests/, the stub and type checks
#   make wheel  # the wheel that installs without Rust (abi3, manylinux2014 on Linux) and the sdist, in dist/
#
# Variables: PYTHON (the interpreter that makes .venv, default python3), VENV (default .venv),
# TORCH_PIP_ARGS (extra pip arguments for torch when it must be installed, e.g.
# "--index-url https://download.pytorch.org/whl/cpu" for the small CPU build), WHEEL_ARGS (maturin's
# arguments for `make wheel`), SDIST (empty: the wheel only, no sdist).

PYTHON ?= python3
VENV ?= .venv
TORCH_PIP_ARGS ?=
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
DEPS_STAMP := $(VENV)/.halffold-deps
# What `make wheel` needs (no torch): the release workflow installs only these.
WHEEL_DEPS := maturin ziglang twine
DEPS := numpy gymnasium stable-baselines3 pytest pytest-xdist maturin tqdm imageio pillow mypy ruff h5py safetensors tensorboard matplotlib ray \
	selenium $(WHEEL_DEPS)
WHEEL_STAMP := $(VENV)/.halffold-wheel-deps
# One wheel per platform for every CPython >= 3.10 (the crate builds for the stable ABI, abi3-py310).
# On Linux zig links against glibc 2.17, so the wheel carries the portable manylinux2014 tag.
ifeq ($(shell uname -s),Linux)
WHEEL_ARGS ?= --release --strip --compatibility manylinux2014 --zig
else
WHEEL_ARGS ?= --release --strip
endif
SDIST ?= yes

# pyo3 builds against the venv's interpreter, in `cargo test` and in maturin alike.
export PYO3_PYTHON := $(abspath $(PY))
export VIRTUAL_ENV := $(abspath $(VENV))
# maturin builds the extension's pyo3 with four variables of its own besides PYO3_PYTHON, one of them
# the interpreter config it writes under target/maturin/. `cargo test` runs with the same (AS_MATURIN,
# once maturin has written that file), so that neither build makes the other rebuild pyo3 and all that
# depends on it. The signature is maturin's (e.g. cpython-3.11-64bit).
PYO3_SIGNATURE := $(shell $(PYTHON) -c 'import sys; v = sys.version_info; \
	print(f"{sys.implementation.name}-{v.major}.{v.minor}-{64 if sys.maxsize > 2**32 else 32}bit")')
MATURIN_PYO3_CONFIG = $(firstword $(wildcard $(or $(CARGO_TARGET_DIR),$(CURDIR)/target)/maturin/pyo3-config-*-$(word \
	2,$(subst -, ,$(PYO3_SIGNATURE)))-abi3.txt))
AS_MATURIN = $(if $(MATURIN_PYO3_CONFIG),PYO3_BUILD_EXTENSION_MODULE=1 PYO3_CONFIG_FILE=$(MATURIN_PYO3_CONFIG) \
	PYO3_ENVIRONMENT_SIGNATURE=$(PYO3_SIGNATURE) PYTHON_SYS_EXECUTABLE=$(PYO3_PYTHON))

# What the checks need built first (`make test` runs them with BUILT= once it has built it).
BUILT ?= develop

.PHONY: help demo test prepare extension-prebuild rust-prebuild wheel-prebuild wheel develop cargo-test pytest stubtest typecheck lint fmt bench bench-env clean

help:
	@echo "make demo      set up .venv, build, run 'halffold demo' (GIFs in out/)"
	@echo "make test      set up .venv, build, lint, cargo test --workspace, pytest tests/, stubtest, mypy"
	@echo "make fmt       format the Rust (cargo fmt) and Python (ruff format, ruff check --fix) sources"
	@echo "make bench     the benchmark's quick preset: every agent on 12 folds (out/bench/summary.md, GIFs)"
	@echo "make bench-env the Python env speed benchmark (bench/bench_env.py)"
	@echo "make develop   (re)build the package into .venv (maturin develop --release)"
	@echo "make wheel     the portable abi3 wheel and the sdist in dist/ (no Rust needed to install them)"

$(PY):
	$(PYTHON) -m venv $(VENV)

# torch is big: installed only when it is not importable already (stable-baselines3 needs it).
# After the wheel's tools (a small install): never two pips into one venv at once under make -j.
$(DEPS_STAMP): $(PY) $(WHEEL_STAMP) Makefile pyproject.toml
	@$(PY) -c "import torch" 2>/dev/null || $(PIP) install -q torch $(TORCH_PIP_ARGS)
	$(PIP) install -q $(DEPS)
	@touch $@

# On a fresh machine the Python dependencies (torch: gigabytes to download) take minutes waiting on the
# network, and the release builds minutes on the cores: `make -j2 prepare` (what .ci/run does before
# `make test`) runs them at once. pyo3's build needs only the interpreter. The wheel's build (its own
# target directory: zig links it) follows the workspace's, so that tests/test_wheel.py only repackages.
# The extension is built first, by maturin as `make develop` builds it (develop then only installs it),
# and the test binaries after it with the same pyo3 (AS_MATURIN).
extension-prebuild: $(WHEEL_STAMP)
	$(VENV)/bin/maturin build --release --compatibility linux --out target/prebuilt-wheel -q

rust-prebuild: extension-prebuild
	$(AS_MATURIN) cargo test --workspace --release --no-run --quiet

wheel-prebuild: $(WHEEL_STAMP) rust-prebuild
	@$(MAKE) --no-print-directory -s wheel

prepare: $(DEPS_STAMP) wheel-prebuild

$(WHEEL_STAMP): $(PY) Makefile
	$(PIP) install -q $(WHEEL_DEPS)
	@touch $@

# Replaces dist/'s halffold files; the metadata must pass `twine check --strict`.
wheel: $(WHEEL_STAMP)
	rm -f dist/halffold-*
	PATH="$(abspath $(VENV))/bin:$$PATH" maturin build $(WHEEL_ARGS) --out dist
	$(if $(SDIST),$(VENV)/bin/maturin sdist --out dist)
	$(VENV)/bin/twine check --strict dist/halffold-*

develop: $(DEPS_STAMP)
	$(VENV)/bin/maturin develop --release -q

demo: develop
	$(VENV)/bin/halffold demo

# --release: the libraries `make develop` built are reused (the same features: make lint checks it), so only
# the test binaries are compiled; a debug build of rapier beside it would take longer than the tests.
cargo-test: $(BUILT)
	$(AS_MATURIN) cargo test --workspace --release

# One worker per core, each taking whole files (a file's fixtures are built once); the wheel's build
# (tests/test_wheel.py) then runs beside the rest of the suite instead of before it.
pytest: $(BUILT)
	$(PY) -m pytest tests/ -q -n auto --dist loadfile

stubtest: $(BUILT)
	$(PY) -m mypy.stubtest halffold._core --allowlist .ci/stubtest-allowlist

typecheck: $(BUILT)
	$(PY) -m mypy python/halffold --exclude 'python/halffold/(agents|baselines)/'

# Formatting and lint are checked, not applied, by `make test` (`make fmt` applies them); so is the feature
# unification that lets cargo-test reuse develop's libraries.
lint: $(DEPS_STAMP)
	cargo fmt --all --check
	$(PY) .ci/check-feature-unification.py
	$(VENV)/bin/ruff check python tests bench
	$(VENV)/bin/ruff format --check python tests bench

fmt: $(DEPS_STAMP)
	cargo fmt --all
	$(VENV)/bin/ruff check --fix python tests bench
	$(VENV)/bin/ruff format python tests bench

# cargo test runs one test binary at a time, stubtest and mypy one core each: the three side by
# side, then pytest on every core (BUILT, empty: develop has run).
test: lint develop
	@$(MAKE) --no-print-directory -j3 --output-sync=target BUILT= cargo-test stubtest typecheck
	@$(MAKE) --no-print-directory BUILT= pytest

bench: develop
	$(VENV)/bin/halffold bench --preset quick --out out/bench --gif

bench-env: develop
	$(PY) bench/bench_env.py

clean:
	rm -rf out python/halffold/_core*.so

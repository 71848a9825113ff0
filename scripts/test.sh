#!/usr/bin/env bash
# The whole test suite of naxle: Rust (core, CLI, MCAP), the Python module, and the benchmarks in
# quick mode. Run from anywhere: `bash scripts/test.sh`. Needs cargo and python3 (>= 3.11);
# builds the wheel (scripts/build-wheels.sh) and installs it with the Python test dependencies
# into ./.venv from PyPI.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== cargo fmt / clippy"
cargo fmt --all -- --check
cargo clippy --release --all-targets -- -D warnings

echo "== Rust tests"
cargo test --release

echo "== benchmarks (quick mode: every benchmark runs, few samples)"
NAXLE_BENCH_QUICK=1 cargo bench -p naxle-benches

echo "== Python package: the release wheel, built once, installed into .venv, tested"
# The extension is compiled once, by the release build (abi3, manylinux2014, stripped); the tests
# run against that wheel, and python/tests/test_wheel.py installs it into a fresh venv as well.
bash scripts/build-wheels.sh target/wheels
wheel=$(ls target/wheels/naxle-*.whl)
python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet "$wheel[test]"
# The same version as an earlier run would count as installed: replace it with this build.
.venv/bin/python -m pip install --quiet --force-reinstall --no-deps "$wheel"
# The binary for the CLI examples of the docs and for the console script's comparison tests.
cargo build --release -p naxle-cli
NAXLE_WHEEL="$wheel" .venv/bin/python -m pytest python/tests -q

#!/usr/bin/env bash
# The whole test suite of naxle: Rust (core, CLI, MCAP), the Python module, and the benchmarks in
# quick mode. Run from anywhere: `bash scripts/test.sh`. Needs cargo and python3 (>= 3.11);
# installs the Python test dependencies into ./.venv from PyPI.
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== cargo fmt / clippy"
cargo fmt --all -- --check
cargo clippy --release --all-targets -- -D warnings

echo "== Rust tests"
cargo test --release

echo "== benchmarks (quick mode: every benchmark runs, few samples)"
NAXLE_BENCH_QUICK=1 cargo bench -p naxle-benches

echo "== Python module"
python3 -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet "./[test]"
cargo build --release -p naxle-cli
.venv/bin/python -m pytest python/tests -q

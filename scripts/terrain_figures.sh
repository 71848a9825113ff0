#!/usr/bin/env bash
# Figures and numbers of docs/terrain.md: runs the four terrain presets and the `ridge` scenario with
# the paper's own (soft) springs, exports them to CSV and plots z, pitch and normal loads.
#
#   scripts/terrain_figures.sh                          # runs into out/terrain/, figures there
#   FIG_DIR=docs/terrain scripts/terrain_figures.sh     # the same, and rewrites the doc's figures
#
# Environment: OUT (run folder, default out/terrain), FIG_DIR (default $OUT/figures),
# CARGO_TARGET_DIR (default ./target), NAXLE (the binary, default
# $CARGO_TARGET_DIR/release/naxle), SKIP_BUILD=1 to skip `cargo build`. numpy and matplotlib are
# installed into ./.venv with pip when missing. Takes a few seconds after the build.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
OUT="${OUT:-out/terrain}"
FIG_DIR="${FIG_DIR:-$OUT/figures}"
TARGET="${CARGO_TARGET_DIR:-$ROOT/target}"
NAXLE="${NAXLE:-$TARGET/release/naxle}"

if [ -z "${SKIP_BUILD:-}" ]; then
    echo "== building naxle-cli (release)" >&2
    cargo build --release -p naxle-cli >&2
fi

mkdir -p "$OUT"
run() {  # run NAME ARGS...: record $OUT/NAME.mcap and export it to $OUT/NAME/
    local name="$1"; shift
    echo "== naxle run $* -o $OUT/$name.mcap" >&2
    "$NAXLE" run "$@" -o "$OUT/$name.mcap" --quiet
    rm -rf "$OUT/$name"
    "$NAXLE" export "$OUT/$name.mcap" --csv "$OUT/$name" >/dev/null
    rm -f "$OUT/$name/scene.csv" "$OUT/$name/tf.csv" "$OUT/$name/terrain.csv"   # not needed
}

for p in ridge grade washboard uneven-turn; do run "$p" --preset "$p"; done
# The ridge preset with the paper's robot (180/185 N/m springs) instead of paper_stiff.
run ridge_paper docs/terrain/ridge_paper.toml

PY="$ROOT/.venv/bin/python"
if [ ! -x "$PY" ]; then
    echo "== creating .venv" >&2
    python3 -m venv "$ROOT/.venv"
fi
if ! "$PY" -c "import numpy, matplotlib" 2>/dev/null; then
    echo "== installing numpy and matplotlib into .venv" >&2
    "$PY" -m pip install --quiet numpy matplotlib >&2
fi

echo "== python scripts/terrain_figures.py $OUT $FIG_DIR" >&2
"$PY" scripts/terrain_figures.py "$OUT" "$FIG_DIR" ridge grade washboard uneven-turn ridge_paper

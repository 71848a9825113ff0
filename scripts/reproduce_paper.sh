#!/usr/bin/env bash
# Reproduce the seed paper's Section 4 with naxle (docs/paper-reproduction.md).
#
#   scripts/reproduce_paper.sh            # runs everything, writes out/paper/, prints the numbers
#   FIG_DIR=docs/paper scripts/reproduce_paper.sh   # the same, and (re)writes the doc's figures
#
# Builds the CLI in release mode, runs the four cases of the paper's Table 2 under both readings of
# the model -- v2, the traction at a contact point below each wheel (the presets paper-case1..4,
# traction_point = "contact") and v1, the paper's literal reading with the traction at the
# suspension mount (examples/paper_v1/case1..3.toml, traction_point = "mount"; the rigid case 4 is
# the same under both) -- and the extra runs (a tighter-tolerance check, a motor-stiffness and a
# lateral-traction sweep, the v1 mounts-below-G study) into out/paper/ (git-ignored), exports every
# recording to CSV, and runs scripts/paper_figures.py, which prints every number quoted in
# docs/paper-reproduction.md and draws the figures. numpy and matplotlib are installed into
# ./.venv with pip when missing.
#
# Environment: OUT (run folder, default out/paper), FIG_DIR (figures, default $OUT/figures),
# CARGO_TARGET_DIR (cargo's target folder, default ./target) and NAXLE (the binary, default
# $CARGO_TARGET_DIR/release/naxle; set NAXLE=... SKIP_BUILD=1 to use a binary built elsewhere).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
OUT="${OUT:-out/paper}"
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
    rm -f "$OUT/$name/scene.csv" "$OUT/$name/tf.csv"   # large and not needed
}

# The paper's Table 2, at the presets' settings (RK45, rtol 1e-6, atol 1e-9, output every 1 ms):
# v2 (the presets, traction_point = "contact") ...
for c in 1 2 3 4; do run "case$c" --preset "paper-case$c"; done
# ... and v1, the paper's literal reading (traction_point = "mount"; case 4 is rigid, the same).
for c in 1 2 3; do run "v1_case$c" "examples/paper_v1/case$c.toml"; done
# Solver check: case 1 (v2) at a 100x tighter tolerance.
run case1_rtol1e-8 --preset paper-case1 --rtol 1e-8 --atol 1e-11
# Motor stiffness K_t = 250, 1000, 4000 N·m/rad, output every 0.1 ms to resolve the joint mode.
run kt250 examples/paper_sensitivity/kt250.toml
run kt1000 --preset paper-case1 --dt-out 0.0001
run kt4000 examples/paper_sensitivity/kt4000.toml
# Solver check of the joint oscillation: K_t = 1000 at rtol 1e-8.
run kt1000_rtol1e-8 --preset paper-case1 --dt-out 0.0001 --rtol 1e-8 --atol 1e-11
# The joint oscillation under v1 (K_t = 1000, traction at the mounts), for the side-by-side.
run v1_kt1000 examples/paper_v1/case1.toml --dt-out 0.0001
run v1_kt1000_rtol1e-8 examples/paper_v1/case1.toml --dt-out 0.0001 --rtol 1e-8 --atol 1e-11
# Lateral traction peak F_lat = 4 (case 1), 16, 56 N on loose gravel.
run lat16 examples/paper_sensitivity/lat16.toml
run lat56 examples/paper_sensitivity/lat56.toml
# v1 study: cases 1-3 with the suspension mounts 0.05 m below G and the traction at the mounts, so
# that the v1 traction gets a lever arm (examples/paper_sensitivity/mz_case*.toml).
for c in 1 2 3; do run "mz_case$c" "examples/paper_sensitivity/mz_case$c.toml"; done

# The CLI's own figures of case 1, for comparison with ours.
"$NAXLE" plot "$OUT/case1.mcap" -o "$OUT/naxle_plot_case1" >/dev/null

PY="$ROOT/.venv/bin/python"
if [ ! -x "$PY" ]; then
    echo "== creating .venv" >&2
    python3 -m venv "$ROOT/.venv"
fi
if ! "$PY" -c "import numpy, matplotlib" 2>/dev/null; then
    echo "== installing numpy and matplotlib into .venv" >&2
    "$PY" -m pip install --quiet numpy matplotlib >&2
fi

echo "== python scripts/paper_figures.py $OUT $FIG_DIR" >&2
"$PY" scripts/paper_figures.py "$OUT" "$FIG_DIR"

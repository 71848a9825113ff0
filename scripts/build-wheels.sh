#!/usr/bin/env bash
# Builds what a package index gets: one abi3 wheel of naxle (every CPython >= 3.11, manylinux2014
# = glibc >= 2.17, the extension stripped, the `naxle` command inside) and the sdist.
#
#   bash scripts/build-wheels.sh [OUT]        # OUT defaults to target/wheels
#
# No container: maturin links against zig's glibc 2.17 stubs (`--zig`, zig from the `ziglang`
# package on PyPI), and auditwheel checks the result. The build tools go into their own venv,
# target/build-tools. Needs cargo and python3 (>= 3.11). Prints the path of the wheel last.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-target/wheels}"
tools=target/build-tools

if [ ! -x "$tools/bin/maturin" ] || [ ! -x "$tools/bin/auditwheel" ] \
    || ! "$tools/bin/python" -c "import ziglang" 2>/dev/null; then
    python3 -m venv "$tools"
    "$tools/bin/python" -m pip install --quiet --upgrade pip
    # The versions this script was checked with; pyproject.toml's range for maturin.
    "$tools/bin/python" -m pip install --quiet "maturin>=1.16,<2.0" "ziglang==0.17.1" \
        "auditwheel==6.8.2"
fi

mkdir -p "$out"
rm -f "$out"/naxle-*.whl "$out"/naxle-*.tar.gz
PATH="$PWD/$tools/bin:$PATH" maturin build --release --zig --compatibility manylinux2014 \
    --out "$out"
PATH="$PWD/$tools/bin:$PATH" maturin sdist --out "$out"

wheel=$(ls "$out"/naxle-*.whl)
report=$("$tools/bin/auditwheel" show "$wheel")
echo "$report"
if ! grep -q "\"manylinux_2_17_$(uname -m)\"" <<<"$report"; then
    echo "error: $wheel is not manylinux2014 (manylinux_2_17_$(uname -m))" >&2
    exit 1
fi
ls -l "$out"/naxle-*
echo "$wheel"

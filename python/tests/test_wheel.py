"""The release wheel (scripts/build-wheels.sh) installs on its own and works.

`scripts/test.sh` builds the wheel once, installs it into the test venv and points
`NAXLE_WHEEL` at it. These tests check its tag, size and metadata, then install it into a fresh
venv (no compiler, nothing else from the checkout) and run a scenario from Python and from the
`naxle` command. Without `NAXLE_WHEEL` they are skipped.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
import tomllib
import zipfile
from email.parser import Parser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MAX_WHEEL_BYTES = 10 * 1024 * 1024


@pytest.fixture(scope="module")
def wheel() -> Path:
    path = os.environ.get("NAXLE_WHEEL")
    if not path:
        pytest.skip("NAXLE_WHEEL is not set: scripts/test.sh builds the wheel and sets it")
    return Path(path).resolve()


def cargo_version() -> str:
    with open(ROOT / "Cargo.toml", "rb") as f:
        return str(tomllib.load(f)["workspace"]["package"]["version"])


def test_one_abi3_manylinux2014_wheel_under_10_mb(wheel: Path) -> None:
    name, version, python, abi, platform = wheel.stem.split("-")
    assert (name, version) == ("naxle", cargo_version())
    assert (python, abi) == ("cp311", "abi3"), "one wheel for every CPython >= 3.11"
    assert any(t.startswith("manylinux_2_17_") for t in platform.split(".")), platform
    assert wheel.stat().st_size <= MAX_WHEEL_BYTES, wheel.stat().st_size
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        info = f"naxle-{version}.dist-info"
        meta = Parser().parsestr(z.read(f"{info}/METADATA").decode())
        entry_points = z.read(f"{info}/entry_points.txt").decode()
        so = next(n for n in names if n.startswith("naxle/_naxle") and n.endswith(".so"))
        assert so == "naxle/_naxle.abi3.so"
        assert z.getinfo(so).file_size <= 2 * MAX_WHEEL_BYTES, "the extension is stripped"
    assert {f"{info}/licenses/LICENSE-MIT", f"{info}/licenses/LICENSE-APACHE"} <= set(names)
    assert {"naxle/py.typed", "naxle/_naxle.pyi", "naxle/_cli.py"} <= set(names)
    assert "[console_scripts]\nnaxle=naxle._cli:main" in entry_points.replace(" ", "")
    assert meta["License-Expression"] == "MIT OR Apache-2.0"
    assert meta["Requires-Python"] == ">=3.11"
    assert any(r.startswith("numpy>=") for r in meta.get_all("Requires-Dist")), meta
    assert {"dask", "pandas", "plot"} <= set(meta.get_all("Provides-Extra"))


def test_sdist_is_built_beside_the_wheel(wheel: Path) -> None:
    import tarfile

    sdist = wheel.parent / f"naxle-{cargo_version()}.tar.gz"
    assert sdist.exists(), "scripts/build-wheels.sh builds the sdist too"
    with tarfile.open(sdist) as t:
        names = set(t.getnames())
    top = f"naxle-{cargo_version()}"
    for rel in ["pyproject.toml", "Cargo.lock", "LICENSE-MIT", "LICENSE-APACHE",
                "crates/naxle-cli/src/lib.rs", "crates/naxle-py/src/cli.rs",
                "python/naxle/_cli.py"]:
        assert f"{top}/{rel}" in names, rel


def test_fresh_venv_installs_the_wheel_and_runs_it(wheel: Path, tmp_path: Path) -> None:
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    bin_dir = venv / "bin"
    # Nothing from the checkout but the wheel; NumPy from the index (pip's cache, usually).
    # Wheels only: nothing is compiled.
    env = {k: v for k, v in os.environ.items() if not k.startswith(("VIRTUAL_ENV", "PYTHON"))}
    env.update(PIP_DISABLE_PIP_VERSION_CHECK="1", PIP_ONLY_BINARY=":all:")
    start = time.monotonic()
    subprocess.run([str(bin_dir / "python"), "-m", "pip", "install", "--quiet", str(wheel)],
                   check=True, timeout=600, env=env, cwd=tmp_path)
    seconds = time.monotonic() - start
    print(f"pip install of the wheel (and NumPy) into a fresh venv: {seconds:.1f} s")

    work = tmp_path / "work"
    work.mkdir()
    code = (
        "import naxle, pathlib\n"
        "assert pathlib.Path(naxle.__file__).is_relative_to(pathlib.Path(r'%s'))\n"
        "robot, surface, torque, t_end = naxle.scenario('paper-case1')\n"
        "traj = naxle.simulate(robot, surface, torque, 0.5)\n"
        "print(naxle.__version__, traj.q.shape)\n"
    ) % venv
    p = subprocess.run([str(bin_dir / "python"), "-c", code], cwd=work, capture_output=True,
                       text=True, timeout=300, env=env)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == [cargo_version(), "(501,", "26)"], p.stdout

    p = subprocess.run([str(bin_dir / "naxle"), "run", "--preset", "paper-case1", "-o", "x.mcap"],
                       cwd=work, capture_output=True, text=True, timeout=300, env=env)
    assert p.returncode == 0, p.stderr
    assert "simulated 4.000 s (4001 samples) → x.mcap" in p.stderr, p.stderr
    p = subprocess.run([str(bin_dir / "naxle"), "info", "x.mcap"], cwd=work, capture_output=True,
                       text=True, timeout=300, env=env)
    assert p.returncode == 0 and "status     ok" in p.stdout, p.stdout + p.stderr
    p = subprocess.run([str(bin_dir / "naxle"), "--version"], capture_output=True, text=True,
                       timeout=60, env=env)
    assert p.stdout.strip() == f"naxle {cargo_version()}"
    p = subprocess.run([str(bin_dir / "naxle"), "run", "--preset", "nope"], cwd=work,
                       capture_output=True, text=True, timeout=60, env=env)
    assert p.returncode == 2 and p.stderr.startswith("error: "), p.stderr

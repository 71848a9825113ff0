"""Every example in the README and docs/*.md runs: Python blocks are executed (one namespace per
file, in order, in a temporary directory), and `naxle …` command lines of ```sh blocks are run with
the release binary. A block preceded by `<!-- no-test -->` is skipped (the quick start's test
command, which is this suite)."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"(<!-- no-test -->\s*)?```(\w+)\n(.*?)```", re.S)


def blocks(path: Path, lang: str) -> list[str]:
    text = path.read_text(encoding="utf-8")
    return [m.group(3) for m in FENCE.finditer(text) if m.group(2) == lang and not m.group(1)]


def naxle_binary() -> Path:
    for profile in ("release", "debug"):
        exe = ROOT / "target" / profile / "naxle"
        if exe.exists():
            return exe
    pytest.skip("build the CLI first: cargo build --release -p naxle-cli")


@pytest.mark.parametrize("path", [p for p in DOCS if blocks(p, "python")], ids=lambda p: p.name)
def test_python_examples_run(path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # The examples run from a scratch folder holding a copy of `examples/` (as the CLI ones do).
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {"__name__": "__docs__"}
    for i, code in enumerate(blocks(path, "python")):
        try:
            exec(compile(code, f"{path.name}[python block {i}]", "exec"), namespace)
        except Exception as e:  # pragma: no cover - the message is the point
            raise AssertionError(f"{path.name}: python block {i} failed: {e!r}\n{code}") from e


def command_lines(path: Path) -> list[str]:
    lines = []
    for block in blocks(path, "sh"):
        for line in block.splitlines():
            line = line.strip()
            if line.startswith("naxle ") or line.startswith("cargo run --release -p naxle-cli --"):
                lines.append(line)
    return lines


@pytest.mark.parametrize("path", [p for p in DOCS if command_lines(p)], ids=lambda p: p.name)
def test_cli_examples_run(path: Path, tmp_path: Path) -> None:
    exe = naxle_binary()
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    for line in command_lines(path):
        line = line.replace("cargo run --release -p naxle-cli --", "naxle", 1)
        args = shlex.split(line, comments=True)[1:]
        proc = subprocess.run([str(exe), *args], cwd=tmp_path, capture_output=True, text=True,
                              timeout=300, env={**os.environ, "NO_COLOR": "1"})
        assert proc.returncode == 0, f"{path.name}: `{line}` exited {proc.returncode}\n{proc.stderr}"


def test_docs_have_examples() -> None:
    assert blocks(ROOT / "docs" / "python.md", "python"), "docs/python.md has Python examples"


def test_sweep_files_in_docs_run(tmp_path: Path) -> None:
    """TOML sweep files shown in docs/sweeps.md are valid and run with `naxle sweep`."""
    exe = naxle_binary()
    files = [b for b in blocks(ROOT / "docs" / "sweeps.md", "toml") if "[grid]" in b]
    assert files, "docs/sweeps.md shows a sweep file"
    for i, text in enumerate(files):
        path = tmp_path / f"sweep{i}.toml"
        path.write_text(text, encoding="utf-8")
        out = tmp_path / f"sweep{i}.csv"
        proc = subprocess.run([str(exe), "sweep", str(path), "-o", str(out), "--quiet"],
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        rows = out.read_text(encoding="utf-8").strip().splitlines()
        assert len(rows) >= 2, "a header and at least one run"

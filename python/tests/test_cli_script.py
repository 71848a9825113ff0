"""The `naxle` console script of the pip package is the cargo-built binary's twin.

The same commands, good and bad, run through both `target/release/naxle` (cargo) and the `naxle`
script beside this interpreter (installed from the wheel: `naxle._cli:main`, which calls the CLI
compiled into the extension), each in its own copy of one working directory. Exit codes, stdout,
stderr (up to wall-clock times) and the files they write must be the same. Ctrl-C too: `naxle run`
stops cleanly with 130, any other command dies by SIGINT, as the binary does.
"""

from __future__ import annotations

import csv
import io
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BINARY = ROOT / "target" / "release" / "naxle"
SCRIPT = Path(sys.executable).parent / "naxle"
ENV = {**os.environ, "NO_COLOR": "1"}

# Run in order in one working directory per tool: later commands read what earlier ones wrote.
COMMANDS: list[list[str]] = [
    [],
    ["--help"],
    ["--version"],
    ["run", "--help"],
    ["bogus"],
    ["presets"],
    ["check", "examples/ice_turn.toml"],
    ["check", "syntax.toml"],
    ["check", "unknown_key.toml"],
    ["check", "missing.toml"],
    ["run", "examples/ice_turn.toml", "-o", "ice.mcap", "--t-end", "0.3"],
    ["run", "--preset", "paper-case1", "--t-end", "0.2", "-o", "p.mcap", "--quiet"],
    ["run", "--preset", "paper-case1", "--t-end", "1", "--max-steps", "100", "-o", "f.mcap"],
    ["run", "syntax.toml", "-o", "never.mcap"],
    ["run", "--preset", "paper-case9"],
    ["run", "--preset", "paper-case1", "--surface", "glass"],
    ["run", "--t-end", "abc", "--preset", "paper-case1"],
    ["run", "--preset", "paper-case1", "-o", "no/such/dir/x.mcap"],
    ["info", "ice.mcap"],
    ["info", "f.mcap"],
    ["info", "missing.mcap"],
    ["export", "ice.mcap", "--csv", "csv"],
    ["export", "missing.mcap", "--csv", "csv2"],
    ["plot", "p.mcap", "-o", "figures"],
    ["sweep", "examples/sweep_surfaces.toml", "-o", "sweep.csv"],
    ["sweep", "missing.toml"],
]

# The only things that differ from one run to the next: wall-clock times.
TIMES = [
    (re.compile(r"wall time .*"), "wall time <T>"),
    (re.compile(r" in [0-9.]+ s;"), " in <T> s;"),
]


def tools() -> dict[str, Path]:
    if not BINARY.exists():
        pytest.skip("build the CLI first: cargo build --release -p naxle-cli")
    if not SCRIPT.exists():
        pytest.skip(f"no `naxle` console script beside {sys.executable}: pip install the package")
    return {"binary": BINARY, "script": SCRIPT}


def workdir(path: Path) -> Path:
    path.mkdir()
    shutil.copytree(ROOT / "examples", path / "examples")
    (path / "syntax.toml").write_text('robot = "paper"\nsurface = \nt_end = 1\n')
    (path / "unknown_key.toml").write_text(
        'robot = "paper"\nsurface = "ice"\ntorque = "paper"\nt_end = 1\ncolour = 3\n')
    return path


def normalized(text: str) -> str:
    for pattern, replacement in TIMES:
        text = pattern.sub(replacement, text)
    return text


def files(directory: Path) -> dict[str, bytes]:
    """Every file a tool wrote, by relative path; the sweep table without its wall_time column."""
    out = {}
    for p in sorted(directory.rglob("*")):
        rel = p.relative_to(directory).as_posix()
        if not p.is_file() or rel.startswith("examples/") or p.suffix == ".mcap":
            continue
        data = p.read_bytes()
        if rel == "sweep.csv":
            rows = list(csv.reader(io.StringIO(data.decode())))
            col = rows[0].index("wall_time")
            data = "\n".join(",".join(r[:col] + r[col + 1:]) for r in rows).encode()
        out[rel] = data
    return out


def test_the_script_is_the_python_console_script() -> None:
    script = tools()["script"]
    first = script.read_bytes().split(b"\n", 1)[0]
    assert first.startswith(b"#!") and b"python" in first, first
    assert b"naxle._cli" in script.read_bytes()


def test_same_exit_codes_output_and_files(tmp_path: Path) -> None:
    results: dict[str, list[tuple[int, str, str]]] = {}
    dirs = {}
    for name, exe in tools().items():
        d = dirs[name] = workdir(tmp_path / name)
        results[name] = []
        for args in COMMANDS:
            p = subprocess.run([str(exe), *args], cwd=d, capture_output=True, text=True,
                               timeout=300, env=ENV)
            results[name].append((p.returncode, p.stdout, normalized(p.stderr)))
    codes = [r[0] for r in results["binary"]]
    # The suite covers every exit code but 130 (below): success, a failed run, bad input.
    assert {0, 1, 2} <= set(codes), codes
    for args, b, s in zip(COMMANDS, results["binary"], results["script"]):
        assert s == b, f"`naxle {' '.join(args)}`: script {s!r} != binary {b!r}"
    written = files(dirs["binary"])
    assert {"csv/naxle_trajectory.csv", "sweep.csv"} <= set(written)
    assert any(k.startswith("figures/") and k.endswith(".png") for k in written), sorted(written)
    script_written = files(dirs["script"])
    assert sorted(script_written) == sorted(written)
    for rel, data in written.items():
        assert script_written[rel] == data, rel
    mcaps = sorted(p.name for p in dirs["binary"].glob("*.mcap*"))
    assert mcaps == ["f.mcap", "ice.mcap", "p.mcap"]
    assert sorted(p.name for p in dirs["script"].glob("*.mcap*")) == mcaps


def interrupt(exe: Path, args: list[str], cwd: Path, ready: str | None) -> tuple[int, str]:
    """Runs `exe args` in `cwd`, sends SIGINT once a file whose name contains `ready` is there
    (`.tmp`: the recording, under its temporary name), or after 2 s; returns (exit code,
    stderr)."""
    # SIGINT at its default, even where this test runs with it ignored (a background job).
    p = subprocess.Popen([str(exe), *args], cwd=cwd, stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, env=ENV,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + (60 if ready else 2)
    while time.monotonic() < deadline and p.poll() is None:
        if ready is not None and any(ready in p.name for p in cwd.iterdir()):
            time.sleep(0.2)
            break
        time.sleep(0.05)
    assert p.poll() is None, "the command ended before it could be interrupted"
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    return p.returncode, err


def test_ctrl_c_behaves_like_the_binary(tmp_path: Path) -> None:
    long_sweep = (ROOT / "examples" / "sweep_surfaces.toml").read_text().replace(
        "t_end = 2.0", "t_end = 3000.0")
    assert "t_end = 3000.0" in long_sweep
    for name, exe in tools().items():
        d = tmp_path / name
        d.mkdir()
        # `naxle run` catches Ctrl-C: the recording is finalized and the exit code is 130.
        code, err = interrupt(exe, ["run", "--preset", "paper-case1", "--t-end", "10000", "-o",
                                    "long.mcap", "--quiet"], d, ".tmp")
        assert code == 130, f"{name}: {code} {err}"
        assert err.startswith("interrupted at t = ") and "Traceback" not in err, f"{name}: {err}"
        info = subprocess.run([str(BINARY), "info", "long.mcap"], cwd=d, capture_output=True,
                              text=True, timeout=60)
        assert info.returncode == 0 and "status     interrupted" in info.stdout, info
        # `naxle sweep` too: the runs under way end as interrupted rows, the CSV is renamed into
        # place with the rows that ran, and the exit code is 130. No Python traceback.
        (d / "long_sweep.toml").write_text(long_sweep)
        code, err = interrupt(exe, ["sweep", "long_sweep.toml", "--quiet"], d, None)
        assert code == 130, f"{name}: {code} {err}"
        assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
        lines = (d / "long_sweep.csv").read_text().splitlines()
        assert lines and "error" in lines[0], lines
        assert all("interrupted at t = " in row for row in lines[1:]), lines
        assert not [p.name for p in d.iterdir() if p.name.endswith(".tmp")]


@pytest.mark.parametrize(("inherited", "expected"), [
    (signal.default_int_handler, signal.SIG_DFL),  # started with SIG_DFL: Python's handler goes
    (signal.SIG_IGN, signal.SIG_IGN),  # started with SIGINT ignored: it stays ignored
])
def test_the_script_runs_with_the_sigint_disposition_the_binary_would_have(
        inherited: object, expected: object, monkeypatch: pytest.MonkeyPatch) -> None:
    from naxle import _cli

    seen = []

    def fake_run(argv: list[str]) -> int:
        seen.append((argv, signal.getsignal(signal.SIGINT)))
        return 7

    previous = signal.signal(signal.SIGINT, inherited)  # type: ignore[arg-type]
    try:
        monkeypatch.setattr(_cli, "run", fake_run)
        monkeypatch.setattr(sys, "argv", ["/some/bin/naxle", "presets"])
        with pytest.raises(SystemExit) as exit_info:
            _cli.main()
    finally:
        signal.signal(signal.SIGINT, previous)
    assert exit_info.value.code == 7
    assert seen == [(["naxle", "presets"], expected)]

"""The hand-written stubs match the compiled module (mypy.stubtest)."""

import subprocess
import sys

import pytest


def test_stubtest(tmp_path) -> None:
    pytest.importorskip("mypy")
    result = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "naxle"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_all_is_complete() -> None:
    import naxle
    import naxle._naxle as ext

    assert sorted(naxle.__all__) == sorted(ext.__all__)
    for name in naxle.__all__:
        assert getattr(naxle, name) is getattr(ext, name)

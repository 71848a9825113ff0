"""Shared fixtures of the naxle test suite."""

import json
from pathlib import Path
from typing import Any

import pytest

import naxle

REPO = Path(__file__).resolve().parents[2]


def vectors_path() -> Path:
    """`../shared/vectors/paper_robot.json` beside the checkout, else the core's copy."""
    shared = Path(__file__).resolve().parents[3] / "shared/vectors/paper_robot.json"
    if shared.exists():
        return shared
    return REPO / "crates/naxle-core/tests/data/paper_robot.json"


@pytest.fixture(scope="session")
def records() -> list[dict[str, Any]]:
    """The v1 records, with ``traction_point = "mount"`` added to their robots: MODEL.md v2 is
    v1 with the traction at the mounts, on flat ground."""
    with open(vectors_path()) as f:
        records: list[dict[str, Any]] = json.load(f)
    for r in records:
        r["robot"]["traction_point"] = "mount"
    return records


@pytest.fixture(scope="session")
def robot() -> naxle.Robot:
    return naxle.Robot()


@pytest.fixture(scope="session")
def gravel() -> naxle.Surface:
    return naxle.Surface("loose_gravel")

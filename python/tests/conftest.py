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
    with open(vectors_path()) as f:
        return json.load(f)


@pytest.fixture(scope="session")
def robot() -> naxle.Robot:
    return naxle.Robot()


@pytest.fixture(scope="session")
def gravel() -> naxle.Surface:
    return naxle.Surface("loose_gravel")

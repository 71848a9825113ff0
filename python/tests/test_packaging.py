"""Package metadata is single-sourced and consistent: the version and license come from Cargo,
the README's documentation links are absolute (they also work on a package index) and point at
files that exist, and the installed package is the one the checkout describes."""

from __future__ import annotations

import importlib.metadata
import re
import tomllib
from pathlib import Path
from typing import Any

import naxle

ROOT = Path(__file__).resolve().parents[2]


def toml(path: Path) -> dict[str, Any]:
    with open(path, "rb") as f:
        return tomllib.load(f)


CARGO = toml(ROOT / "Cargo.toml")["workspace"]["package"]
PROJECT = toml(ROOT / "pyproject.toml")["project"]


def test_version_comes_from_cargo() -> None:
    assert "version" not in PROJECT and PROJECT["dynamic"] == ["version"]
    assert naxle.__version__ == CARGO["version"]
    assert importlib.metadata.version("naxle") == CARGO["version"]


def test_license_and_urls_match_cargo() -> None:
    assert PROJECT["license"] == CARGO["license"] == "MIT OR Apache-2.0"
    for name in PROJECT["license-files"]:
        assert (ROOT / name).read_text().strip(), name
    assert sorted(PROJECT["license-files"]) == ["LICENSE-APACHE", "LICENSE-MIT"]
    assert PROJECT["urls"]["Repository"] == CARGO["repository"]
    assert all(u.startswith(CARGO["repository"]) for u in PROJECT["urls"].values())


def test_metadata_declares_bounds_extras_and_the_command() -> None:
    (numpy,) = [d for d in PROJECT["dependencies"] if d.startswith("numpy")]
    assert re.fullmatch(r"numpy>=\d+\.\d+(\.\d+)?", numpy), numpy
    assert {"dask", "pandas", "plot", "test"} <= set(PROJECT["optional-dependencies"])
    assert PROJECT["scripts"] == {"naxle": "naxle._cli:main"}
    classifiers = set(PROJECT["classifiers"])
    assert {"Programming Language :: Python :: 3.11", "Typing :: Typed",
            "Operating System :: POSIX :: Linux"} <= classifiers
    assert any(c.startswith("Topic :: ") for c in classifiers)
    # PEP 639: a license expression and no license classifier.
    assert not any(c.startswith("License :: ") for c in classifiers)


def test_readme_links_are_absolute_and_point_at_files() -> None:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    inline = re.findall(r"\]\(([^)]+)\)", text)
    refs = re.findall(r"^\[[^\]]+\]: (\S+)$", text, re.M)
    links = inline + refs
    assert refs, "the README has reference links to the docs"
    base = CARGO["repository"] + "/blob/main/"
    for link in links:
        assert link.startswith(("https://", "http://", "#")), f"relative link: {link}"
        if link.startswith(base):
            assert (ROOT / link.removeprefix(base)).exists(), link
    linked = {link.removeprefix(base) for link in links}
    for doc in ["docs/install.md", "docs/model.md", "docs/python.md"]:
        assert doc in linked, doc
    # Every reference used in the text is defined.
    used = set(re.findall(r"\[(docs/[^\]]+)\](?![(:])", text))
    defined = set(re.findall(r"^\[(docs/[^\]]+)\]:", text, re.M))
    assert used <= defined, used - defined

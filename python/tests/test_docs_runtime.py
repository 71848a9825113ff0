"""The compiled module documents itself at runtime (``help(naxle.Robot.forward_dynamics)``), and
its docstrings agree with the hand-written stubs ``python/naxle/_naxle.pyi``.

The runtime docstrings are the Rust ``///`` comments of ``crates/naxle-py/src`` (pyo3 turns them
into ``__doc__``; the exception classes take theirs from ``errors.rs``). The text need not be the
same on both sides, but the summary (first paragraph) must be: a docstring changed on one side
only fails here.
"""

from __future__ import annotations

import ast
import inspect
import re
import types
from pathlib import Path

import pytest

import naxle._naxle as ext

STUB = Path(__file__).resolve().parents[2] / "python/naxle/_naxle.pyi"


def summary(doc: str) -> str:
    """The first paragraph of a docstring, whitespace collapsed; a reST literal-block marker
    ``::`` at its end reads as ``:`` (the Rust side fences its examples in Markdown instead)."""
    first = re.split(r"\n\s*\n", inspect.cleandoc(doc).strip(), maxsplit=1)[0]
    first = " ".join(first.split())
    return first[:-1] if first.endswith("::") else first


def stub_docs() -> dict[str, str | None]:
    """Qualified name -> docstring (``None`` if it has none) of the stub's classes, functions,
    methods, properties and class attributes."""
    out: dict[str, str | None] = {}

    def walk(body: list[ast.stmt], prefix: str) -> None:
        for i, node in enumerate(body):
            if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
                out[prefix + node.name] = ast.get_docstring(node)
                if isinstance(node, ast.ClassDef):
                    walk(node.body, prefix + node.name + ".")
            elif prefix and isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                # An attribute docstring is the string statement after the annotation.
                nxt = body[i + 1] if i + 1 < len(body) else None
                doc = None
                if (isinstance(nxt, ast.Expr) and isinstance(nxt.value, ast.Constant)
                        and isinstance(nxt.value.value, str)):
                    doc = inspect.cleandoc(nxt.value.value)
                out[prefix + node.target.id] = doc

    walk(ast.parse(STUB.read_text(encoding="utf-8")).body, "")
    return out


STUBS = stub_docs()


def is_public(name: str) -> bool:
    return not name.startswith("_")


def runtime_items() -> dict[str, str | None]:
    """Qualified name -> ``__doc__`` of what the compiled module defines: every public class and
    function (and every private function the stub declares), and in each class every public
    method, property, staticmethod and classmethod, and ``__reduce__`` (the one dunder that is
    a plain method, not a slot)."""
    items: dict[str, str | None] = {}
    for name, obj in vars(ext).items():
        if name.startswith("__"):
            continue
        if inspect.isclass(obj):
            if not is_public(name):
                continue
            items[name] = obj.__doc__
            for attr, raw in vars(obj).items():
                member = getattr(obj, attr)
                wanted = (
                    (is_public(attr) and (callable(member) or inspect.isgetsetdescriptor(raw)
                                          or isinstance(raw, property)))
                    or (attr == "__reduce__" and inspect.ismethoddescriptor(raw))
                )
                if wanted:
                    items[f"{name}.{attr}"] = member.__doc__
        elif isinstance(obj, (types.BuiltinFunctionType, types.FunctionType)):
            if is_public(name) or name in STUBS:
                items[name] = obj.__doc__
    return items


ITEMS = runtime_items()


def test_walk_finds_the_api() -> None:
    """The walk sees what it should (a guard against a walk that finds nothing to check)."""
    for name in ["Robot", "Robot.forward_dynamics", "Robot.nq", "Robot.presets", "Terrain.grid",
                 "Trajectory.q", "Recording.metadata", "Scenario.run", "simulate", "sweep",
                 "_sweep_run", "ConfigError", "Surface.__reduce__"]:
        assert name in ITEMS, name
    assert len(ITEMS) > 90


@pytest.mark.parametrize("name", sorted(ITEMS))
def test_runtime_doc_matches_stub(name: str) -> None:
    runtime = ITEMS[name]
    assert runtime and runtime.strip(), f"`naxle._naxle.{name}` has no __doc__ (a `///` comment)"
    assert name in STUBS, f"`{name}` is not in _naxle.pyi"
    stub = STUBS[name]
    assert stub and stub.strip(), f"`{name}` has no docstring in _naxle.pyi"
    assert summary(runtime) == summary(stub), (
        f"the first paragraphs of `{name}`'s docstrings differ:\n"
        f"  runtime: {summary(runtime)}\n  stub:    {summary(stub)}"
    )


def test_stub_entries_exist_at_runtime() -> None:
    """Every public stub class, function, method and property is in the compiled module."""
    missing = []
    for name in STUBS:
        if not all(is_public(part) for part in name.split(".")):
            continue  # private names, and stub-only helpers such as ``_Energy``
        obj: object = ext
        for part in name.split("."):
            if not hasattr(obj, part):
                missing.append(name)
                break
            obj = getattr(obj, part)
    assert not missing, f"in _naxle.pyi but not in naxle._naxle: {missing}"


def test_help_shows_the_docs() -> None:
    import pydoc

    import naxle

    text = pydoc.plain(pydoc.render_doc(naxle.Robot.forward_dynamics))
    assert "acceleration" in text and "surface" in text

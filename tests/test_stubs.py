"""python/deltaest/_core.pyi against the extension module it describes: the same classes with the
same bases, the same public members, read-only properties where the runtime has no setter, the
same functions; and mypy's stubtest, where mypy is installed."""

from __future__ import annotations

import ast
import importlib.util
import inspect
import subprocess
import sys
from pathlib import Path

import pytest

from deltaest import _core

ALLOWLIST = Path(__file__).with_name("stubtest_allowlist.txt")
STUB = Path(_core.__file__).with_name("_core.pyi")
if not STUB.exists():  # an installed wheel without the stub next to the module
    STUB = Path(__file__).resolve().parents[1] / "python" / "deltaest" / "_core.pyi"


def _stub_tree() -> ast.Module:
    return ast.parse(STUB.read_text())


def _stub_classes() -> dict[str, ast.ClassDef]:
    return {n.name: n for n in _stub_tree().body if isinstance(n, ast.ClassDef)}


def _members(node: ast.ClassDef) -> dict[str, str]:
    """Public name -> "property" (read-only), "attribute" (read-write) or "method"."""
    out: dict[str, str] = {}
    for item in node.body:
        if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
            out[item.target.id] = "attribute"
        elif isinstance(item, ast.Assign):
            out.update({t.id: "attribute" for t in item.targets if isinstance(t, ast.Name)})
        elif isinstance(item, ast.FunctionDef):
            decorators = {d.id for d in item.decorator_list if isinstance(d, ast.Name)}
            out[item.name] = "property" if "property" in decorators else "method"
    return {k: v for k, v in out.items() if not k.startswith("_")}


def _runtime_members(cls: type) -> dict[str, str]:
    out: dict[str, str] = {}
    for name, value in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(value, property):
            out[name] = "attribute" if value.fset is not None else "property"
        elif callable(value) or isinstance(value, staticmethod):
            out[name] = "method"
        else:
            out[name] = "attribute"
    return out


def test_the_stub_declares_every_class_with_its_runtime_bases() -> None:
    stub = _stub_classes()
    runtime = {n for n, v in vars(_core).items() if inspect.isclass(v) and not n.startswith("_")}
    assert set(stub) == runtime
    for name, node in stub.items():
        bases = {b.id for b in node.bases if isinstance(b, ast.Name)} - {"IntEnum"}
        real = {b.__name__ for b in getattr(_core, name).__bases__} - {
            "pybind11_object",
            "object",
            "IntEnum",
        }
        assert bases == real, name


@pytest.mark.parametrize("name", sorted(_stub_classes()))
def test_the_stub_declares_every_member_as_the_runtime_has_it(name: str) -> None:
    cls = getattr(_core, name)
    if issubclass(cls, int):  # the Status enum: its values
        stub = set(_members(_stub_classes()[name]))
        assert stub == {m.name for m in cls}
        return
    assert _members(_stub_classes()[name]) == _runtime_members(cls)


def test_the_stub_declares_every_function() -> None:
    stub = {n.name for n in _stub_tree().body if isinstance(n, ast.FunctionDef)}
    runtime = {
        n
        for n, v in vars(_core).items()
        if callable(v) and not inspect.isclass(v) and not n.startswith("__")
    }
    assert stub == runtime


@pytest.mark.skipif(importlib.util.find_spec("mypy") is None, reason="mypy is not installed")
def test_mypy_stubtest_finds_no_difference() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "deltaest._core", "--allowlist", str(ALLOWLIST)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert out.returncode == 0, out.stdout + out.stderr

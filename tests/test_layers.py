"""The layers of docs/architecture.md, checked on the sources: what may include or import what.

The core (`deltaest::deltaest`: model, estimation, control) runs inside a controller and must not
reach into the simulator; the NumPy reference is the oracle and must not use the code it checks;
the Python library must not depend on the paper reproduction or the command line.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
INCLUDE = REPO / "cpp" / "include" / "deltaest"
PACKAGE = REPO / "python" / "deltaest"
_INCLUDE_RE = re.compile(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]', re.MULTILINE)

CORE_FILES = sorted(
    [
        *(INCLUDE / d / f.name for d in ("model", "estimation", "control") for f in (INCLUDE / d).glob("*.hpp")),
        *(INCLUDE / f for f in ("status.hpp", "types.hpp", "config_error.hpp", "deltaest.hpp")),
        *(REPO / "cpp" / "src" / f for f in ("model.cpp", "estimation.cpp", "observers.cpp", "control.cpp")),
    ]
)


def _includes(path: Path) -> list[str]:
    return _INCLUDE_RE.findall(path.read_text(encoding="utf-8"))


def test_core_files_exist() -> None:
    # The check below must not pass by looking at nothing.
    assert len(CORE_FILES) >= 15
    assert all(p.is_file() for p in CORE_FILES), [p for p in CORE_FILES if not p.is_file()]


@pytest.mark.parametrize("path", CORE_FILES, ids=lambda p: str(p.relative_to(REPO)))
def test_core_does_not_include_the_simulator(path: Path) -> None:
    bad = [h for h in _includes(path) if h.startswith("deltaest/simulation/") or h == "deltaest/sim.hpp"]
    assert not bad, f"{path.relative_to(REPO)} (core) includes {bad}"


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:  # relative: resolve against the file's package
                parts = path.relative_to(PACKAGE.parent).with_suffix("").parts[: -node.level]
                module = ".".join([*parts, module] if module else parts)
            names.add(module)
            names.update(f"{module}.{a.name}" for a in node.names)
    return names


def test_reference_is_independent() -> None:
    files = sorted((PACKAGE / "reference").glob("*.py"))
    assert files
    for path in files:
        bad = {m for m in _imports(path) if m.startswith("deltaest") and not m.startswith("deltaest.reference")}
        assert not bad, f"{path.relative_to(REPO)} (reference) imports {sorted(bad)}"


# `python -m deltaest` is the command line; `de.sweep` reports the paper's metrics over their
# windows (deltaest.paper.metrics), as the sweep table of docs/results.md does.
ALLOWED = {"__main__.py": "deltaest.cli", "sweeps.py": "deltaest.paper.metrics"}


def test_library_does_not_import_paper_or_cli() -> None:
    files = sorted(p for p in PACKAGE.glob("*.py"))
    assert len(files) >= 3
    for path in files:
        bad = {
            m
            for m in _imports(path)
            if m.startswith(("deltaest.paper", "deltaest.cli")) and path.name not in ALLOWED
        }
        assert not bad, f"{path.relative_to(REPO)} (library) imports {sorted(bad)}"
        if path.name in ALLOWED:  # and nothing beyond what it is allowed
            extra = {
                m
                for m in _imports(path)
                if m.startswith(("deltaest.paper", "deltaest.cli"))
                and not m.startswith(ALLOWED[path.name])
            }
            assert not extra, f"{path.relative_to(REPO)} imports {sorted(extra)}"

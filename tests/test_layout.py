"""The package layout: dependencies run one way, and the library does not import matplotlib.

``faults`` is the lower layer (numpy and numba only); ``triplex`` imports it, never the reverse.
Each package and each system module is imported first in a fresh interpreter, so an import cycle
that only bites in one import order shows here.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _imports(path: Path) -> set[str]:
    """Absolute modules a file imports (relative imports resolved to their package)."""
    tree = ast.parse(path.read_text())
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    pkg = parts if path.name == "__init__.py" else parts[:-1]
    out: set[str] = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.Import):
            out.update(a.name for a in n.names)
        elif isinstance(n, ast.ImportFrom):
            if n.level:
                base = pkg[: len(pkg) - (n.level - 1)]
                out.add(".".join([*base, n.module] if n.module else base))
            elif n.module:
                out.add(n.module)
    return out


def _modules(package: str) -> dict[str, set[str]]:
    out = {}
    for f in sorted((ROOT / package).rglob("*.py")):
        rel = f.relative_to(ROOT).with_suffix("")
        name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
        out[name] = _imports(f)
    return out


def test_faults_imports_nothing_from_triplex() -> None:
    for name, deps in _modules("faults").items():
        assert not any(d == "triplex" or d.startswith("triplex.") for d in deps), name


def test_no_module_imports_its_own_package() -> None:
    # A package's __init__ imports its modules; a module that imports the package back (e.g.
    # ``from triplex import Quantizer`` inside triplex/) closes a cycle through the __init__.
    mods = {**_modules("triplex"), **_modules("faults")}
    for m, deps in mods.items():
        for d in deps:
            assert not (m.startswith(d + ".") and d in mods), f"{m} imports its package {d}"


def test_no_module_import_cycle() -> None:
    mods = {**_modules("triplex"), **_modules("faults")}
    graph = {m: {d for d in deps if d in mods and d != m} for m, deps in mods.items()}
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(m: str, path: tuple[str, ...]) -> None:
        if state.get(m) == 1:
            pytest.fail("import cycle: " + " -> ".join((*path[path.index(m) :], m)))
        if state.get(m) == 2:
            return
        state[m] = 1
        for d in sorted(graph[m]):
            visit(d, (*path, m))
        state[m] = 2

    for m in sorted(graph):
        visit(m, ())


@pytest.mark.parametrize(
    "first",
    [
        "faults",
        "faults.inject",
        "triplex",
        "triplex.system",
        "triplex.system.words",
        "triplex.system.channel",
        "triplex.system.processes",
        "triplex.sensors.monitor",
        "triplex.apps.cli",
    ],
)
def test_each_package_imports_first_in_a_fresh_interpreter(first: str) -> None:
    code = f"import {first}, sys\nimport triplex, faults\nprint('matplotlib' in sys.modules)\n"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT
    )
    assert out.stdout.strip() == "False", "the library imported matplotlib"


def test_importing_faults_alone_does_not_load_triplex() -> None:
    code = "import faults, sys; print(any(m.split('.')[0] == 'triplex' for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"

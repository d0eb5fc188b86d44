"""The mutation check's list (``tools/mutants.py``) stays applicable: no mutant is run here,
but each one's snippet must occur exactly once in its file of the current tree and its tests
must exist, so an edit elsewhere cannot turn a mutant silently into an ``error``."""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path
from types import ModuleType

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _mutants() -> ModuleType:
    name = "_triplex_tools_mutants"  # registered: dataclasses look their module up
    spec = importlib.util.spec_from_file_location(name, ROOT / "tools" / "mutants.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


MUTANTS = _mutants().MUTANTS


def test_the_list_has_unique_ids_and_the_kinds_the_issue_asks_for() -> None:
    ids = [m.id for m in MUTANTS]
    assert len(ids) == len(set(ids)) and len(ids) >= 40
    files = {m.file for m in MUTANTS}
    assert sum(f.endswith("_kernels.py") for f in files) >= 4  # numba kernels included
    for m in MUTANTS:
        assert m.original != m.replacement and m.description and m.tests, m.id


@pytest.mark.parametrize("m", MUTANTS, ids=lambda m: m.id)
def test_each_snippet_occurs_exactly_once_and_its_tests_exist(m) -> None:  # type: ignore[no-untyped-def]
    text = (ROOT / m.file).read_text()
    assert text.count(m.original) == 1, f"{m.id}: snippet found {text.count(m.original)} times"
    for t in m.tests:
        path, _, name = t.partition("::")
        source = (ROOT / path).read_text()
        if name:
            func = name.split("[")[0]
            assert re.search(rf"^def {re.escape(func)}\(", source, re.M), f"{m.id}: no {t}"

"""``tools/bits.py``: a column's digest is its 64-bit patterns (so ``-0.0`` is not ``0.0``, a
null is not a zero), and ``compare`` names the scenario and the column whose bits differ."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pyarrow as pa
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import bits  # noqa: E402


def test_a_digest_sees_every_bit_and_every_null() -> None:
    d = bits.column_digest
    one = pa.chunked_array([pa.array([0.0, 1.5, None])])
    assert d(one) == d(pa.chunked_array([pa.array([0.0, 1.5, None])]))
    assert d(one) != d(pa.chunked_array([pa.array([-0.0, 1.5, None])]))
    assert d(one) != d(pa.chunked_array([pa.array([0.0, 1.5, 0.0])]))
    assert d(one) != d(pa.chunked_array([pa.array([0.0, 1.5 + 2**-52, None])]))
    flags = pa.chunked_array([pa.array([True, False])])
    assert d(flags) != d(pa.chunked_array([pa.array([False, True])]))
    assert d(pa.chunked_array([pa.array([1, 2], pa.int64())])) != d(
        pa.chunked_array([pa.array([1, 3], pa.int64())])
    )
    assert d(pa.chunked_array([pa.array(["a"])])) != d(pa.chunked_array([pa.array(["b"])]))


def test_compare_names_what_differs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rec = {"s": {"exit": 0, "runs": 2, "columns": {"a": "1", "b": "2"}, "wall_s": 1.0}}
    before, after = tmp_path / "before.json", tmp_path / "after.json"
    before.write_text(json.dumps(rec))
    after.write_text(json.dumps(rec))
    assert bits.compare(before, after) == 0
    assert "s: the same bits (2 runs, 2 columns)" in capsys.readouterr().out
    rec["s"]["columns"]["b"] = "3"
    after.write_text(json.dumps(rec))
    assert bits.compare(before, after) == 1
    assert "columns differing: b" in capsys.readouterr().out
    after.write_text("{")
    assert bits.compare(before, after) == 2

"""``tools/merge_claims.py``: the parts of one ``triplex claims`` command, each run with
``--only``, put back together as the whole command's ``claims.json``."""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))
import merge_claims  # noqa: E402

EVIDENCE = json.loads((ROOT / "docs" / "evidence" / "claims.json").read_text())


def _part(doc: dict[str, Any], claims: list[str], matrices: list[str]) -> dict[str, Any]:
    """``doc`` as a run of ``--only`` each of ``claims`` and ``matrices`` would write it."""
    part = copy.deepcopy(doc)
    part["claims"] = [c for c in part["claims"] if c["claim"] in claims]
    part["matrices"] = [m for m in part["matrices"] if m["claim"] in matrices]
    part["command"] = doc["command"] + "".join(f" --only {n}" for n in claims + matrices)
    part["seconds"] = 10.0 * (len(claims) + len(matrices))
    return part


def _split() -> list[tuple[str, dict[str, Any]]]:
    names = [c["claim"] for c in EVIDENCE["claims"]]
    mats = [m["claim"] for m in EVIDENCE["matrices"]]
    # out of order on purpose: the merge puts them back in the claims' order
    return [
        ("a", _part(EVIDENCE, names[5:], mats[2:])),
        ("b", _part(EVIDENCE, names[:5], [])),
        ("c", _part(EVIDENCE, [], mats[:2])),
    ]


def test_the_parts_merge_back_into_the_whole_run() -> None:
    doc = merge_claims.merge(_split())
    assert doc["claims"] == EVIDENCE["claims"]
    assert doc["matrices"] == EVIDENCE["matrices"]
    assert doc["command"] == EVIDENCE["command"]
    assert doc["seconds"] == 10.0 * (len(EVIDENCE["claims"]) + len(EVIDENCE["matrices"]))
    assert len(doc["parts"]) == 3 and all("--only" in p for p in doc["parts"])
    for k in merge_claims.SAME:
        assert doc[k] == EVIDENCE[k]


@pytest.mark.parametrize("field", merge_claims.SAME)
def test_parts_of_different_runs_are_refused_naming_the_field(field: str) -> None:
    parts = _split()
    parts[2][1][field] = "other"
    with pytest.raises(merge_claims.MergeError, match=f"^c: {field}: expected"):
        merge_claims.merge(parts)


def test_a_claim_in_two_parts_or_another_command_is_refused() -> None:
    parts = _split()
    parts.append(("d", _part(EVIDENCE, [EVIDENCE["claims"][0]["claim"]], [])))
    with pytest.raises(merge_claims.MergeError, match=r"^d: claims: .* is in two parts"):
        merge_claims.merge(parts)
    parts = _split()
    parts[1][1]["command"] = "triplex claims --seed 7 --only fault-free"
    with pytest.raises(merge_claims.MergeError, match=r"^b: command: expected"):
        merge_claims.merge(parts)


def test_whole_command_drops_only_options_of_either_spelling() -> None:
    got = merge_claims.whole_command("triplex claims --thorough --only a --seed 3 --only=b")
    assert got == "triplex claims --thorough --seed 3"


def test_the_tool_writes_the_merge_and_refuses_a_missing_part(tmp_path: Path) -> None:
    dirs = []
    for name, doc in _split():
        d = tmp_path / name
        d.mkdir()
        (d / "claims.json").write_text(json.dumps(doc))
        dirs.append(str(d))
    out = tmp_path / "out"
    assert merge_claims.main([str(out), *dirs]) == 0
    assert json.loads((out / "claims.json").read_text())["claims"] == EVIDENCE["claims"]
    assert (out / "claims.md").is_file()
    bad = tmp_path / "bad"
    assert merge_claims.main([str(bad), dirs[0], str(tmp_path / "missing")]) == 2
    assert not bad.exists()


def test_a_part_can_give_only_some_of_its_claims(tmp_path: Path) -> None:
    """``DIR:NAME,NAME`` keeps the named claims of a part (the others measured again
    elsewhere): its seconds are theirs, its command their ``--only`` options; a name the part
    does not have is one line, exit 2."""
    names = [c["claim"] for c in EVIDENCE["claims"]]
    whole = _part(EVIDENCE, names, [])
    for i, c in enumerate(whole["claims"]):
        c["seconds"] = float(i + 1)
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "claims.json").write_text(json.dumps(whole))
    again = _part(EVIDENCE, names[2:], [])
    (tmp_path / "new").mkdir()
    (tmp_path / "new" / "claims.json").write_text(json.dumps(again))
    keep = ",".join(names[:2])
    out = tmp_path / "out"
    rc = merge_claims.main([str(out), f"{tmp_path / 'old'}:{keep}", str(tmp_path / "new")])
    assert rc == 0
    doc = json.loads((out / "claims.json").read_text())
    assert [c["claim"] for c in doc["claims"]] == names
    assert doc["seconds"] == 1.0 + 2.0 + again["seconds"]
    assert doc["parts"][0] == EVIDENCE["command"] + "".join(f" --only {n}" for n in names[:2])
    rc = merge_claims.main([str(out), f"{tmp_path / 'old'}:nope", str(tmp_path / "new")])
    assert rc == 2

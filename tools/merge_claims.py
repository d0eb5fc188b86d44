"""Merge the ``claims.json`` of parts of one ``triplex claims`` command, each run with ``--only``,
into the ``claims.json`` the whole command writes.

    python tools/merge_claims.py OUT PART [PART ...]

A ``PART`` is a results folder, or ``DIR:NAME,NAME`` to take only the named claims or matrices
of it (the others were measured again in another part: the part's ``seconds`` then counts only
the named claims' own seconds, and its ``command`` only their ``--only`` options).

Every claim's search draws from ``SeedSequence(seed, spawn_key=(claim index,))`` and every
matrix from ``SeedSequence(seed, spawn_key=(100 + matrix index,))``
(:mod:`triplex.claims.search`, :func:`triplex.claims.search.draw_matrix`), so a claim or a matrix
measured alone is the same as in the whole run: the parts can run one after another (or on two
machines) and be put together. The parts must agree on the triplex version, the seed, the
examples per claim, the group, the shrink rounds and the runs per cell, and no claim or matrix
may be in two parts; otherwise one line names the part and the field and the exit status is 2,
nothing written. ``OUT/claims.json`` lists the claims and matrices in the order of
:data:`triplex.claims.claims.CLAIMS` and :data:`triplex.claims.matrix.MATRIX_CLAIMS`; its
``command`` is the whole command's (the parts' commands without ``--only``), ``parts`` the
parts' own commands, ``seconds`` their sum; each part's replay YAMLs are copied to
``OUT/replay`` (their paths in the file are relative to ``OUT``, as before), and ``OUT/claims.md``
is rewritten. Then ``python tools/readme_tables.py OUT/claims.json`` regenerates the tables.
"""

from __future__ import annotations

import json
import shlex
import shutil
import sys
from pathlib import Path
from typing import Any

from triplex._io import atomic_write
from triplex.claims.claims import CLAIMS
from triplex.claims.matrix import MATRIX_CLAIMS
from triplex.claims.tables import matrices_markdown

SAME = ("triplex", "seed", "examples_per_claim", "group", "shrink_rounds", "runs_per_cell")


class MergeError(Exception):
    """A part that cannot be merged (its message is the one line printed)."""


def whole_command(command: str) -> str:
    """``command`` without its ``--only NAME`` options."""
    words, out = shlex.split(command), []
    skip = False
    for w in words:
        if skip:
            skip = False
        elif w == "--only":
            skip = True
        elif not w.startswith("--only="):
            out.append(w)
    return shlex.join(out)


def select(name: str, doc: dict[str, Any], names: list[str]) -> dict[str, Any]:
    """``doc`` restricted to the claims and matrices ``names`` (``DIR:NAME,NAME``), as a run
    of ``--only`` each of them would write it."""
    have = [c["claim"] for c in doc.get("claims", [])] + [
        m["claim"] for m in doc.get("matrices", [])
    ]
    missing = [n for n in names if n not in have]
    if missing:
        raise MergeError(f"{name}: {missing[0]!r} is not in this part (it has {', '.join(have)})")
    out = dict(doc)
    out["claims"] = [c for c in doc.get("claims", []) if c["claim"] in names]
    out["matrices"] = [m for m in doc.get("matrices", []) if m["claim"] in names]
    kept = out["claims"] + out["matrices"]
    out["command"] = whole_command(doc["command"]) + "".join(f" --only {n}" for n in names)
    out["seconds"] = round(sum(float(item["seconds"]) for item in kept), 2)
    return out


def merge(parts: list[tuple[str, dict[str, Any]]]) -> dict[str, Any]:
    """The whole run's document from ``(name, claims.json document)`` parts."""
    if not parts:
        raise MergeError("expected at least one part")
    first_name, first = parts[0]
    claims: dict[str, dict[str, Any]] = {}
    matrices: dict[str, dict[str, Any]] = {}
    for name, doc in parts:
        for field in SAME:
            if doc.get(field) != first.get(field):
                raise MergeError(
                    f"{name}: {field}: expected {first.get(field)!r} (as in {first_name}), "
                    f"got {doc.get(field)!r}"
                )
        if whole_command(doc["command"]) != whole_command(first["command"]):
            raise MergeError(
                f"{name}: command: expected {whole_command(first['command'])!r} with --only "
                f"options, got {doc['command']!r}"
            )
        for key, into in (("claims", claims), ("matrices", matrices)):
            for item in doc.get(key, []):
                if item["claim"] in into:
                    raise MergeError(f"{name}: {key}: {item['claim']!r} is in two parts")
                into[item["claim"]] = item
    order = [c.name for c in CLAIMS]
    m_order = [m.name for m in MATRIX_CLAIMS]
    unknown = [n for n in claims if n not in order] + [n for n in matrices if n not in m_order]
    if unknown:
        raise MergeError(f"claims: {unknown[0]!r} is no claim of this triplex")
    out = {k: v for k, v in first.items() if k not in ("claims", "matrices")}
    out["command"] = whole_command(first["command"])
    out["parts"] = [doc["command"] for _, doc in parts]
    out["seconds"] = round(sum(float(doc["seconds"]) for _, doc in parts), 1)
    out["claims"] = [claims[n] for n in order if n in claims]
    out["matrices"] = [matrices[n] for n in m_order if n in matrices]
    return out


def main(argv: list[str]) -> int:
    if len(argv) < 2:
        print("usage: python tools/merge_claims.py OUT PART [PART ...]", file=sys.stderr)
        return 2
    out, dirs = Path(argv[0]), [Path(a) for a in argv[1:]]
    try:
        parts = []
        for i, d in enumerate(dirs):
            folder, _, names = str(d).partition(":")
            dirs[i] = Path(folder)
            f = dirs[i] / "claims.json"
            try:
                doc = json.loads(f.read_text())
            except (OSError, ValueError) as e:
                raise MergeError(f"{f}: expected a claims.json of triplex claims ({e})") from e
            if names:
                doc = select(str(f), doc, [n for n in names.split(",") if n])
            parts.append((str(f), doc))
        doc = merge(parts)
    except MergeError as e:
        print(f"merge_claims: {e}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    for d in dirs:
        if (d / "replay").is_dir():
            shutil.copytree(d / "replay", out / "replay", dirs_exist_ok=True)
    atomic_write(out / "claims.json", (json.dumps(doc, indent=2) + "\n").encode())
    if doc["matrices"]:
        atomic_write(out / "claims.md", (matrices_markdown(doc) + "\n").encode())
    print(f"merged {len(parts)} parts into {out / 'claims.json'}: {len(doc['claims'])} claims, "
          f"{len(doc['matrices'])} matrices, {doc['seconds']:.0f} s")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

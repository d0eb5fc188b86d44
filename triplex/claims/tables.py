"""The claims table and the two-fail-operative matrices as Markdown, from ``claims.json`` alone
(so the README's and the documentation's tables are regenerated from the command's output,
never typed: ``tools/readme_tables.py``).

One table per plane: a row per first fault's kind, a column per second fault's kind, each cell
the runs operative per gap class (the same sample / 0-50 ms / 50-500 ms) of the runs per cell;
a cell in italics is not claimed (a kind declared not locatable as a second fault), ``!`` marks a
gap class with a silent run, ``*`` a claimed gap class refuted (below the bound at the upper end
of its interval), ``?`` one still open (too few runs to say).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["claims_markdown", "matrices_markdown", "matrix_markdown"]

_GAPS = ("same sample", "0-50 ms", "50-500 ms")


def _kinds(cells: Sequence[Mapping[str, Any]]) -> list[str]:
    out: list[str] = []
    for c in cells:
        if c["first"] not in out:
            out.append(c["first"])
    return out


_MARKS = {"silent": "!", "refuted": "*", "open": "?", "unclaimed": "", "shown": ""}


def _mark(c: Mapping[str, Any]) -> str:
    return _MARKS[c["state"]]


def matrix_markdown(m: Mapping[str, Any]) -> str:
    """One matrix of ``claims.json``'s ``matrices`` as a Markdown table with its summary line."""
    cells = m["cells"]
    kinds = _kinds(cells)
    by = {(c["first"], c["second"], c["gap"]): c for c in cells}
    n = m["runs_per_cell"]
    lo = m["min_claimed_p_operative_lower"]
    low = "no claimed cell" if lo is None or lo != lo else f"P(operative) >= {lo:.3f}"
    lines = [
        f"**`{m['claim']}`**: {m['verdict']}; of {m['claimed_cells']} claimed cells "
        f"{m['claimed_cells_shown']} shown, {m['claimed_cells_open']} open, "
        f"{m['claimed_cells_refuted']} refuted, {low} (95 % lower bound, the smallest over the "
        f"claimed cells); {m['silent']} silent of {m['examples']} runs, {n} per cell.",
        "",
        "| first \\ second | " + " | ".join(kinds) + " |",
        "| --- |" + " --- |" * len(kinds),
    ]
    for a in kinds:
        row = []
        for b in kinds:
            parts = [by[(a, b, g)] for g in _GAPS]
            text = "/".join(f"{c['operative']}{_mark(c)}" for c in parts)
            row.append(text if parts[0]["claimed"] else f"_{text}_")
        lines.append(f"| {a} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def matrices_markdown(doc: Mapping[str, Any]) -> str:
    """Every matrix of a ``claims.json`` document, with the command that measured them."""
    ms = doc.get("matrices", [])
    head = (
        f"`{doc['command']}`: {sum(m['examples'] for m in ms)} runs; each cell: runs operative "
        f"of {doc.get('runs_per_cell', '?')} (same sample / 0-50 ms / 50-500 ms); italics: not "
        "claimed; `!` a silent run; `*` a claimed cell refuted; `?` one still open."
    )
    return "\n\n".join([head, *(matrix_markdown(m) for m in ms)])


def _counterexample(c: Mapping[str, Any]) -> str:
    ce = c.get("counterexample")
    if not ce:
        return ""
    replay = f" (`{c['replay']}`)" if c.get("replay") else ""
    return f"`{ce['text']}`: {ce['failure']}{replay}"


def claims_markdown(doc: Mapping[str, Any]) -> str:
    """The claims of a ``claims.json`` document (not the matrices) as the Markdown table the
    claims page shows: what each says, its examples (disturbances), verdict, the exact 95 %
    interval of its failure rate and its shrunk counterexample; then the run's size, time and
    command."""
    lines = [
        "| claim | what it says | examples (disturbances) | verdict | P(fail), 95 % | shrunk "
        "counterexample |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for c in doc.get("claims", []):
        lo, hi = c["failure_rate_95"]
        verdict = "limit (below)" if c.get("limit") and c["verdict"] != "held" else c["verdict"]
        lines.append(
            f"| `{c['claim']}` | {c['statement']} | {c['examples']} ({c['disturbances']}) | "
            f"{verdict} | [{lo:.3f}, {hi:.3f}] | {_counterexample(c)} |"
        )
    n = sum(int(c["examples"]) for c in doc.get("claims", []))
    lines += ["", f"{n} examples of {len(lines) - 2} claims; `{doc['command']}`"]
    return "\n".join(lines)

"""Re-run, on the code checked out, the first failing run of every cell of a two-fail-operative
matrix in a ``claims.json`` (its first silent run, and a claimed cell's first run that was not
operative), and print each one's old and new verdict.

    python tools/replay_cells.py docs/evidence/claims.json two-fail-operative-sensor

A run is rebuilt from what ``claims.json`` keeps of it (its faults, its disturbance as the
campaign's list, its entropy): the same run but for the rotor speed, recomputed as
``omega / omega_b`` (it can differ from the drawn one in its last bit). Exit status 0, or 2 for
a bad argument (a missing matrix). Writes nothing.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from triplex.claims.matrix import classify, get_matrix_claim
from triplex.claims.search import run_examples
from triplex.claims.space import OMEGA_B, DisturbanceCase, Example, FaultCase
from triplex.system import reference_system


def example(run: dict[str, Any]) -> Example:
    """The :class:`Example` of a cell's ``first_failure`` or ``first_silent`` entry."""
    faults = []
    for f in run["faults"]:
        p = {k: v for k, v in f.items() if k not in ("plane", "channel", "kind", "at")}
        faults.append(
            FaultCase(f["plane"], f["channel"], f["kind"], at=f["at"], params=tuple(p.items()))
        )
    kw: dict[str, float] = {}
    hs = [x for x in run["disturbance"] if x["kind"] == "harmonic"]
    kw.update(amplitude=hs[0]["amplitude"], speed=hs[0]["omega"] / OMEGA_B, phase=hs[0]["phase"])
    if len(hs) > 1:
        kw["second"] = hs[1]["amplitude"]
    for x in run["disturbance"]:
        if x["kind"] == "manoeuvre":
            kw.update(g=x["g"], ramp=x["ramp"], start=x["start"])
    return Example(tuple(faults), DisturbanceCase(**kw), int(run["entropy"]))


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[3].strip(), file=sys.stderr)
        return 2
    doc = json.loads(Path(argv[0]).read_text())
    found = [m for m in doc.get("matrices", []) if m["claim"] == argv[1]]
    if not found:
        print(f"{argv[0]}: no matrix {argv[1]!r}", file=sys.stderr)
        return 2
    plane = get_matrix_claim(argv[1]).plane
    names, exs = [], []
    for c in found[0]["cells"]:
        silent, failure = c.get("first_silent"), c.get("first_failure")
        runs = [("silent", silent)] if silent else []
        if failure and c["claimed"] and not (silent and silent["text"] == failure["text"]):
            runs.append(("failure", failure))
        for key, run in runs:
            names.append(f"{c['first']} -> {c['second']} {c['gap']} ({key}: {run['failure']})")
            exs.append(example(run))
    out = run_examples(exs, reference_system(), 3.0)
    for name, ex, (m, violation) in zip(names, exs, out, strict=True):
        verdict, why = classify(m, violation, ex, plane, 3.0)
        print(f"{name}: now {verdict}{': ' + why if why else ''}")
    print(f"{len(exs)} runs re-run")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

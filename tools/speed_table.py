"""Regenerate the README's speed table from a ``benchmarks.json`` written by
``python -m benchmarks`` (never by hand).

    python tools/speed_table.py triplex-out/benchmarks.json

copies the file to ``docs/evidence/benchmarks.json`` (the evidence the table is read from;
``tests/test_readme.py`` checks that the README shows exactly what it renders) and rewrites the
block between ``<!-- speed:begin -->`` and ``<!-- speed:end -->`` with
:func:`benchmarks.tables.speed_markdown`. A ``--quick`` run is refused: its sizes show that the
suite works, not how fast anything is.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.tables import speed_markdown  # noqa: E402

EVIDENCE = ROOT / "docs" / "evidence" / "benchmarks.json"
README = ROOT / "README.md"
BEGIN, END = "<!-- speed:begin -->", "<!-- speed:end -->"


def block(doc: dict[str, object]) -> str:
    """The table's text between its markers (markers included)."""
    return f"{BEGIN}\n\n{speed_markdown(doc)}\n\n{END}"


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(__doc__.strip().splitlines()[3].strip(), file=sys.stderr)
        return 2
    src = Path(argv[0])
    try:
        doc = json.loads(src.read_text())
        quick = doc.get("quick", True)
    except (OSError, ValueError, AttributeError) as e:
        print(f"{src}: expected the JSON of python -m benchmarks ({e})", file=sys.stderr)
        return 2
    if quick:
        print(f"{src}: a --quick run (or not a benchmarks file): run python -m benchmarks",
              file=sys.stderr)  # fmt: skip
        return 2
    text = README.read_text()
    i, j = text.find(BEGIN), text.find(END)
    if i < 0 or j < i:
        print(f"{README}: no {BEGIN} ... {END} block", file=sys.stderr)
        return 2
    try:
        new = text[:i] + block(doc) + text[j + len(END) :]  # rendered before anything is written
    except (KeyError, TypeError, ValueError, IndexError) as e:
        print(f"{src}: field {e} missing or malformed (expected python -m benchmarks' JSON)",
              file=sys.stderr)  # fmt: skip
        return 2
    EVIDENCE.parent.mkdir(parents=True, exist_ok=True)
    if src.resolve() != EVIDENCE.resolve():
        shutil.copyfile(src, EVIDENCE)
    README.write_text(new)
    print(f"wrote {README.name} from {EVIDENCE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

"""Regenerate the two-fail-operative matrices in README.md and docs/explanation/claims.md from a
``claims.json`` written by ``triplex claims`` (never by hand).

    python tools/readme_tables.py triplex-out/claims/claims.json

copies the file to ``docs/evidence/claims.json`` (the evidence the tables are read from;
``tests/test_readme.py`` checks that both pages show exactly what it renders) and rewrites the
block between ``<!-- two-fail-operative:begin -->`` and ``<!-- two-fail-operative:end -->`` in
each page with :func:`triplex.claims.tables.matrices_markdown`.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from triplex.claims.tables import matrices_markdown

ROOT = Path(__file__).resolve().parents[1]
EVIDENCE = ROOT / "docs" / "evidence" / "claims.json"
PAGES = (ROOT / "README.md", ROOT / "docs" / "explanation" / "claims.md")
BEGIN, END = "<!-- two-fail-operative:begin -->", "<!-- two-fail-operative:end -->"


def block(doc: dict[str, object]) -> str:
    """The text between the markers (markers included)."""
    return f"{BEGIN}\n\n{matrices_markdown(doc)}\n\n{END}"


def rewrite(page: Path, doc: dict[str, object]) -> None:
    text = page.read_text()
    i, j = text.find(BEGIN), text.find(END)
    if i < 0 or j < i:
        raise SystemExit(f"{page}: no {BEGIN} ... {END} block")
    page.write_text(text[:i] + block(doc) + text[j + len(END) :])


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    src = Path(argv[0])
    doc = json.loads(src.read_text())
    if not doc.get("matrices"):
        print(f"{src}: no matrices (run triplex claims without --only, or with a matrix)")
        return 2
    EVIDENCE.parent.mkdir(parents=True, exist_ok=True)
    if src.resolve() != EVIDENCE.resolve():
        shutil.copyfile(src, EVIDENCE)
    for page in PAGES:
        rewrite(page, doc)
        print(f"rewrote {page.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

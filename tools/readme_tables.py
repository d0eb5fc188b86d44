"""Regenerate the two-fail-operative matrices in README.md and docs/explanation/claims.md, and
the claims table in docs/explanation/claims.md, from a ``claims.json`` written by
``triplex claims`` (never by hand).

    python tools/readme_tables.py triplex-out/claims/claims.json

copies the file to ``docs/evidence/claims.json`` (the evidence the tables are read from;
``tests/test_readme.py`` checks that both pages show exactly what it renders) and rewrites the
block between ``<!-- two-fail-operative:begin -->`` and ``<!-- two-fail-operative:end -->`` in
each page with :func:`triplex.claims.tables.matrices_markdown`, and the block between
``<!-- claims:begin -->`` and ``<!-- claims:end -->`` of the claims page with
:func:`triplex.claims.tables.claims_markdown`.
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

from triplex.claims.tables import claims_markdown, matrices_markdown

ROOT = Path(__file__).resolve().parents[1]
EVIDENCE = ROOT / "docs" / "evidence" / "claims.json"
PAGES = (ROOT / "README.md", ROOT / "docs" / "explanation" / "claims.md")
BEGIN, END = "<!-- two-fail-operative:begin -->", "<!-- two-fail-operative:end -->"
CLAIMS_PAGE = ROOT / "docs" / "explanation" / "claims.md"
CLAIMS_BEGIN, CLAIMS_END = "<!-- claims:begin -->", "<!-- claims:end -->"


def block(doc: dict[str, object]) -> str:
    """The matrices' text between their markers (markers included)."""
    return f"{BEGIN}\n\n{matrices_markdown(doc)}\n\n{END}"


def claims_block(doc: dict[str, object]) -> str:
    """The claims table's text between its markers (markers included)."""
    return f"{CLAIMS_BEGIN}\n\n{claims_markdown(doc)}\n\n{CLAIMS_END}"


def rewrite(page: Path, doc: dict[str, object], begin: str = BEGIN, end: str = END) -> None:
    text = page.read_text()
    i, j = text.find(begin), text.find(end)
    if i < 0 or j < i:
        raise SystemExit(f"{page}: no {begin} ... {end} block")
    new = block(doc) if begin == BEGIN else claims_block(doc)
    page.write_text(text[:i] + new + text[j + len(end) :])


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
    if doc.get("claims"):
        rewrite(CLAIMS_PAGE, doc, CLAIMS_BEGIN, CLAIMS_END)
        print(f"rewrote the claims table of {CLAIMS_PAGE.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

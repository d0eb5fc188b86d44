"""The README's library example runs and prints what the README says it prints."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def _python_block() -> str:
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert len(blocks) == 1
    return blocks[0]


def test_readme_example_prints_what_it_says() -> None:
    code = _python_block()
    expected = []
    lines = code.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("print(") and i + 1 < len(lines) and lines[i + 1].startswith("# "):
            expected.append(lines[i + 1][2:])
    assert len(expected) == 3
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, str(README), "exec"), {})
    assert out.getvalue().splitlines() == expected


def test_readme_opens_with_the_two_commands() -> None:
    blocks = re.findall(r"```[a-z]*\n(.*?)```", README.read_text(), re.S)
    assert blocks[0].strip() == "pip install . && triplex run scenarios/quickstart.yaml"
    assert blocks[1].strip() == "pip install '.[test]' && python -m pytest"
    ci = (README.parent / ".ci" / "run").read_text()
    assert blocks[1].strip() in ci


def test_readme_campaign_example_is_a_valid_campaign(tmp_path: Path) -> None:
    from triplex.campaign.plan import load_plan

    blocks = re.findall(r"```yaml\n(.*?)```", README.read_text(), re.S)
    assert len(blocks) == 1
    f = tmp_path / "example.yaml"
    f.write_text(blocks[0])
    plan = load_plan(f)
    assert (len(plan.cases), plan.seeds, plan.runs) == (3, 200, 600)


def test_the_two_fail_operative_matrices_are_those_of_the_evidence() -> None:
    """The README's and the claims page's matrices are exactly what
    ``tools/readme_tables.py docs/evidence/claims.json`` writes: regenerated, never typed."""
    import json
    import sys

    sys.path.insert(0, str(README.parent / "tools"))
    try:
        import readme_tables
    finally:
        sys.path.pop(0)
    doc = json.loads(readme_tables.EVIDENCE.read_text())
    assert len(doc["matrices"]) == 4
    want = readme_tables.block(doc)
    for page in readme_tables.PAGES:
        assert want in page.read_text(), f"{page}: run tools/readme_tables.py"
    # the claims page's claims table too, from the same run
    assert len(doc["claims"]) >= 12
    table = readme_tables.claims_block(doc)
    assert table in readme_tables.CLAIMS_PAGE.read_text(), "run tools/readme_tables.py"


def test_the_speed_table_is_that_of_the_evidence() -> None:
    """The README's speed table is exactly what ``tools/speed_table.py
    docs/evidence/benchmarks.json`` writes from a full ``python -m benchmarks`` run."""
    import json
    import sys

    sys.path.insert(0, str(README.parent / "tools"))
    try:
        import speed_table
    finally:
        sys.path.pop(0)
    doc = json.loads(speed_table.EVIDENCE.read_text())
    assert doc["quick"] is False
    assert {r["batch"] for r in doc["system"]} >= {1, 10_000}
    assert speed_table.block(doc) in README.read_text(), "run tools/speed_table.py"

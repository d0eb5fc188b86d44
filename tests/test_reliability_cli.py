"""``triplex reliability``: the shipped example, its figures against the closed form, and every
class of bad input as one line, exit 2, nothing written.

The expected figures are computed here independently of :mod:`triplex.reliability.analysis`:
the Bouricius closed form (:mod:`triplex.reliability.closed_form`) at the coverage's interval
ends, recomputed from the summary's own counts and its own Clopper-Pearson intervals, and the
series product in exact rational arithmetic. Tolerance 1e-10 relative: the chain and the closed
form agree to 1.8e-14 (``tests/test_reliability.py``).
"""

from __future__ import annotations

import json
import math
import re
import shutil
from fractions import Fraction
from pathlib import Path

import pytest

from triplex.apps.cli import EXIT_CODES, main
from triplex.reliability.closed_form import loss_probability, silent_loss_probability

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "reliability.yaml"
SUMMARY = ROOT / "examples" / "quickstart-summary.json"


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def shipped() -> dict[str, object]:
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["reliability", str(EXAMPLE), "--json"]) == 0
    return dict(json.loads(buf.getvalue()))


def test_the_shipped_example_equals_the_closed_form_at_its_bounds(shipped: dict) -> None:
    summary = json.loads(SUMMARY.read_text())
    t = shipped["mission_hours"]
    assert shipped["summary"]["campaign_hash"] == summary["campaign_hash"]
    losses = {}
    for plane in shipped["planes"]:
        name = plane["plane"]
        (fault,) = [f for f in summary["cases"][0]["faults"] if f["fault"].startswith(name)]
        # the quickstart isolates every fault and no healthy unit: covered = isolated, whose
        # interval is the summary's own isolation_ci95
        assert summary["cases"][0]["wrong_isolation"]["per_plane"][name]["runs"] == 0
        cov = plane["coverage"]
        assert cov["counts"]["covered"] == fault["isolated"]
        assert cov["counts"]["trials"] == fault["happened"]
        assert cov["covered_bounds"] == pytest.approx(fault["isolation_ci95"], rel=1e-12)
        lam = plane["failure_rate_per_hour"]
        c_lo, c_hi = cov["covered_bounds"]
        s_lo, s_hi = cov["silent_bounds"]
        loss = plane["loss_per_hour"]
        for key, c in (("estimate", cov["covered"]), ("lower", c_hi), ("upper", c_lo)):
            want = float(loss_probability(lam, c, t)) / t
            assert loss[key] == pytest.approx(want, rel=1e-10), (name, key)
        silent = plane["silent_loss_per_hour"]
        want_s = {
            "estimate": silent_loss_probability(lam, cov["covered"], cov["silent"], t),
            "lower": silent_loss_probability(lam, 0.0, s_lo, t),
            "upper": silent_loss_probability(lam, 1.0, s_hi, t),
        }
        for key, w in want_s.items():
            assert silent[key] == pytest.approx(float(w) / t, rel=1e-10, abs=1e-300), (name, key)
        assert loss["lower"] <= loss["estimate"] <= loss["upper"]
        losses[name] = loss["estimate"] * t
    exact = 1 - math.prod(1 - Fraction(p) for p in losses.values())
    assert shipped["system"]["loss_per_hour"]["estimate"] == pytest.approx(
        float(exact) / t, rel=1e-12
    )
    assert shipped["met"] is True


def test_the_shipped_example_prints_a_table_and_writes_its_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], shipped: dict
) -> None:
    out = tmp_path / "r.json"
    code, text, err = _run(["reliability", str(EXAMPLE), "--out", str(out)], capsys)
    assert code == 0 and err == ""
    rows = {line.split()[0]: line for line in text.splitlines() if line.split()}
    assert {"sensor", "controller", "actuator", "system"} <= set(rows)
    assert "3 -> lost (a fault not covered)" in rows["controller"]
    assert json.loads(out.read_text()) == shipped
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]  # no temporary file left


def test_a_target_not_met_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = _copy(tmp_path, EXAMPLE.read_text().replace("loss_per_hour: 1.0e-5", "loss_per_hour: 1e-9"))
    code, text, _ = _run(["reliability", str(f)], capsys)
    assert code == 1 and "target P(loss)/FH <= 1.0e-09: NOT MET" in text
    assert [c for c, _ in EXIT_CODES][1] == 1


def test_the_help_lists_the_exit_codes_and_its_examples(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as e:
        main(["reliability", "--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for code, what in EXIT_CODES:
        assert re.search(rf"^  {code} +{re.escape(what)}$", out, re.M), code
    examples = out.split("examples:\n", 1)[1].split("\n\n", 1)[0].splitlines()
    assert 2 <= len(examples) <= 3 and all(x.startswith("  triplex reliability") for x in examples)


# --- bad input: one line naming the file, its line and field; exit 2; nothing written ----------


def _copy(tmp: Path, text: str, summary: str | None = None) -> Path:
    """The example in ``tmp`` (its summary and campaign beside it, as it names them)."""
    (tmp / "scenarios").mkdir(exist_ok=True)
    shutil.copy(ROOT / "scenarios" / "quickstart.yaml", tmp / "scenarios" / "quickstart.yaml")
    (tmp / "examples").mkdir(exist_ok=True)
    (tmp / "examples" / "quickstart-summary.json").write_text(summary or SUMMARY.read_text())
    f = tmp / "examples" / "r.yaml"
    f.write_text(text)
    return f


def _line(text: str, needle: str) -> int:
    """The 1-based line of the (single) line of ``text`` that contains ``needle``."""
    (n,) = [i + 1 for i, line in enumerate(text.splitlines()) if needle in line]
    return n


def _bad(f: Path, capsys: pytest.CaptureFixture[str], tmp: Path) -> str:
    out = tmp / "out.json"
    code, text, err = _run(["reliability", str(f), "--out", str(out)], capsys)
    assert code == 2 and text == "" and not out.exists()
    assert err.count("\n") == 1 and err.startswith("triplex: error: ") and "Traceback" not in err
    return err.removeprefix("triplex: error: ").rstrip("\n")


def test_a_negative_rate_names_its_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = EXAMPLE.read_text().replace("failure_rate: 2.0e-5", "failure_rate: -2.0e-5")
    f = _copy(tmp_path, text)
    n = _line(text, "failure_rate: -2.0e-5")
    assert _bad(f, capsys, tmp_path) == (
        f"{f}:{n}: sensor.failure_rate: expected a rate per hour >= 0, got -2e-05"
    )


def test_a_coverage_above_one_names_its_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = EXAMPLE.read_text().replace(
        "  failure_rate: 1.0e-5", "  failure_rate: 1.0e-5\n  coverage: 1.2\n  silent: 0.0"
    )
    f = _copy(tmp_path, text)
    n = _line(text, "coverage: 1.2")
    assert _bad(f, capsys, tmp_path) == (
        f"{f}:{n}: actuator.coverage: expected a probability in [0, 1], got 1.2"
    )
    ok = text.replace("coverage: 1.2", "coverage: 1.0")  # at the boundary: accepted
    assert main(["reliability", str(_copy(tmp_path, ok)), "--json"]) == 0
    capsys.readouterr()


def test_coverage_and_silent_summing_above_one_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = EXAMPLE.read_text().replace(
        "  failure_rate: 1.0e-5", "  failure_rate: 1.0e-5\n  coverage: 0.75\n  silent: 0.5"
    )
    f = _copy(tmp_path, text)
    n = _line(text, "coverage: 0.75")
    assert _bad(f, capsys, tmp_path) == (
        f"{f}:{n}: actuator.coverage: coverage + silent: expected at most 1, got 1.25"
    )


def test_a_summary_of_another_system_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from triplex.campaign.plan import load_plan

    f = _copy(tmp_path, EXAMPLE.read_text())
    campaign = tmp_path / "scenarios" / "quickstart.yaml"
    (tmp_path / "scenarios" / "wide.yaml").write_text("voter_threshold: 32\n")
    campaign.write_text(campaign.read_text().replace("system: paper", "system: wide.yaml"))
    other = load_plan(campaign).campaign_hash
    summary = json.loads(SUMMARY.read_text())
    assert other != summary["campaign_hash"]
    s_path = tmp_path / "examples" / "quickstart-summary.json"
    n_hash = _line(s_path.read_text(), '"campaign_hash"')
    n_campaign = _line(f.read_text(), "campaign: ")
    shown = tmp_path / "scenarios" / "quickstart.yaml"
    assert _bad(f, capsys, tmp_path) == (
        f"{s_path}:{n_hash}: campaign_hash: {summary['campaign_hash'][:12]} (campaign "
        f"'quickstart') is not the hash of {shown} ({other[:12]}, named at {f}:{n_campaign}): "
        f"a summary of another campaign or system; run triplex run {shown} for its summary"
    )


def test_a_missing_summary_names_the_line_that_names_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = EXAMPLE.read_text().replace("summary: quickstart-summary.json", "summary: gone.json")
    f = _copy(tmp_path, text)
    n = _line(text, "summary: gone.json")
    assert _bad(f, capsys, tmp_path) == (
        f"{f}:{n}: summary: {f.parent / 'gone.json'}: no such file (run the campaign first: "
        f"triplex run {tmp_path / 'scenarios' / 'quickstart.yaml'})"
    )


def test_a_file_that_is_not_a_summary_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = _copy(tmp_path, EXAMPLE.read_text(), summary='{\n  "name": "x",\n  "runs": 3\n}\n')
    s_path = tmp_path / "examples" / "quickstart-summary.json"
    assert _bad(f, capsys, tmp_path) == (
        f"{s_path}:1: campaign_hash: required field is missing: not a triplex campaign summary"
    )


def test_counts_out_of_range_in_a_summary_name_their_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = json.loads(SUMMARY.read_text())
    data["cases"][0]["faults"][1]["isolated"] = 301  # of 300 runs
    text = json.dumps(data, indent=2)
    f = _copy(tmp_path, EXAMPLE.read_text(), summary=text)
    s_path = tmp_path / "examples" / "quickstart-summary.json"
    n = _line(text, '"isolated": 301')
    assert _bad(f, capsys, tmp_path) == (
        f"{s_path}:{n}: cases.0.faults.1.isolated: expected a whole number 0..300 (the runs in "
        "which it happened), got 301"
    )


def test_a_summary_under_importance_sampling_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Its counts are of tilted runs: not a coverage."""
    data = json.loads(SUMMARY.read_text())
    data["cases"][0]["false_alarms"]["importance"] = {"method": "importance"}
    text = json.dumps(data, indent=2)
    f = _copy(tmp_path, EXAMPLE.read_text(), summary=text)
    s_path = tmp_path / "examples" / "quickstart-summary.json"
    n = _line(text, '"importance": {')
    assert _bad(f, capsys, tmp_path) == (
        f"{s_path}:{n}: cases.0.false_alarms.importance: a campaign under importance sampling: "
        "its counts are of tilted runs, not the coverage; measure coverage with the campaign "
        "without its sampling: block"
    )


def test_an_unknown_key_and_a_bad_mission_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = EXAMPLE.read_text().replace("mission_hours: 1.0", "mission_hour: 1.0")
    f = _copy(tmp_path, text)
    err = _bad(f, capsys, tmp_path)
    assert err.startswith(f"{f}:{_line(text, 'mission_hour:')}: mission_hour: unknown key")
    text = EXAMPLE.read_text().replace("mission_hours: 1.0", "mission_hours: 0.0")
    f = _copy(tmp_path, text)
    assert _bad(f, capsys, tmp_path) == (
        f"{f}:{_line(text, 'mission_hours: 0.0')}: mission_hours: expected hours > 0, got 0.0"
    )

"""Campaigns under importance sampling (``sampling:``): each run's ``log_weight`` in
``runs.parquet``, the summary's weighted false-alarm estimates computed from those columns,
replay bit for bit, and bad blocks refused in one line with the file's line."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from triplex.apps.cli import main
from triplex.campaign.plan import case_miss, case_tilt, load_plan, pilot_entropy, run_seed
from triplex.campaign.results import read_runs
from triplex.campaign.summary import format_summary
from triplex.rare import SignatureTilt, Tilt, estimate_event, run_log_weights, weighted_estimate
from triplex.rare.missed import MISSED_LEVEL, miss_score, missed_detection_tilt

SYSTEM = "system: paper\nmonitor:\n  false_alarm: 0.1\n"
CAMPAIGN = """\
name: sampled
system: raised.yaml
duration: 0.2
sweep:
  seeds: 40
sampling:
  method: importance
  sensors: [1]
  shift: 0.3
  window: 0.03
  defensive: 0.2
"""


@pytest.fixture(scope="module")
def sampled(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("sampled")
    (tmp / "raised.yaml").write_text(SYSTEM)
    (tmp / "c.yaml").write_text(CAMPAIGN)
    out = tmp / "out"
    assert main(["run", str(tmp / "c.yaml"), "--out", str(out), "--workers", "1"]) == 0
    return out


def test_each_run_carries_its_exact_log_weight(sampled: Path) -> None:
    plan = load_plan(sampled.parent / "c.yaml")
    table = read_runs(sampled)
    tilt = case_tilt(plan, 0)
    assert tilt is not None and tilt.components == 3  # both signs and the untilted runs
    seeds = [run_seed(plan.entropy, 0, r) for r in range(plan.seeds)]
    want = run_log_weights(seeds, plan.steps(0), tilt)
    got = table.column("log_weight").to_numpy()
    assert np.array_equal(got.view(np.int64), want.view(np.int64))
    assert (got < 0).any() and (got > 0).any()  # runs more and less likely than untilted


def test_the_summary_weighs_the_false_alarms_by_each_run(sampled: Path) -> None:
    summary = json.loads((sampled / "summary.json").read_text())
    imp = summary["cases"][0]["false_alarms"]["importance"]
    table = read_runs(sampled)
    lw = table.column("log_weight").to_numpy()
    units = [f"{p}.{c}.false_alarms" for p in ("sensor", "controller", "actuator")
             for c in (1, 2, 3)]  # fmt: skip
    hit = np.any([table.column(u).to_numpy() > 0 for u in units], axis=0)
    assert 0 < hit.sum() < hit.size  # some runs alarmed at this rate, not all
    e = weighted_estimate(lw, hit, run_seconds=0.2, weight_bound=5.0)
    assert imp["any"]["probability"] == e.p
    assert imp["any"]["probability_ci"] == list(e.interval)
    assert imp["any"]["per_hour"] == e.rate_per_hour
    assert imp["any"]["event_runs"] == int(hit.sum())
    assert imp["tilt"] == {"kind": "shift", "sensors": [1], "shift": 0.3, "window_s": 0.03,
                           "start_s": None, "mirrored": True, "defensive": 0.2}  # fmt: skip
    assert set(imp["per_plane"]) == {"sensor", "controller", "actuator"}
    report = (sampled / "report.html").read_text()
    assert "Importance sampling (sensors [1] shifted 0.3 sigma over the last 0.03 s" in report


def test_a_sampled_run_replays_bit_for_bit(
    sampled: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["replay", str(sampled), "7"]) == 0
    assert "identical to the stored run, bit for bit" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("block", "line", "message"),
    [
        ("  method: importance\n  window: 0.5\n", 7,
         "sampling.window: expected at most the run's 0.2 s, got 0.5 s"),
        ("  method: brute\n", 6, "sampling.method"),
        ("  method: importance\n  shift: 0.0\n", 7,
         "sampling.shift: expected a non-zero number of standard deviations, got 0.0"),
        ("  method: importance\n  start: 0.18\n", 7,
         "sampling.start: expected the 0.03 s window to end within the run's 0.2 s, got a "
         "start at 0.18 s"),
        ("  method: importance\n  sensors: [4]\n", 7, "sampling.sensors"),
        ("  method: importance\n  tilt: signature\n  defensive: 0.0\n", 8,
         "sampling.defensive: expected a fraction in (0, 1) with tilt signature, got 0.0"),
        ("  method: importance\n  tilt: scale\n", 7, "sampling.tilt"),
        ("  method: importance\n  tilt: signature\n  shift: 0.5\n", 8,
         "sampling.shift: does not apply with tilt signature (it reads defensive)"),
        ("  method: importance\n  pilot_runs: 500\n", 7,
         "sampling.pilot_runs: applies only with tilt cross-entropy"),
    ],
)  # fmt: skip
def test_a_bad_sampling_block_is_one_line_naming_its_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], block: str, line: int, message: str
) -> None:
    text = "name: bad\nduration: 0.2\nsweep:\n  seeds: 2\nsampling:\n" + block
    (tmp_path / "c.yaml").write_text(text)
    assert main(["run", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"c.yaml:{line}" in err and message in err, err
    assert not (tmp_path / "o").exists()


def test_sampling_is_part_of_the_campaign_hash_and_its_absence_changes_nothing(
    tmp_path: Path,
) -> None:
    """A sampled campaign is another campaign (its results do not mix with the brute-force
    ones); a campaign without the block hashes as before the block existed (the shipped
    example summary's hash still matches scenarios/quickstart.yaml)."""
    plain = "name: h\nduration: 0.2\nsweep:\n  seeds: 2\n"
    (tmp_path / "a.yaml").write_text(plain)
    (tmp_path / "b.yaml").write_text(plain + "sampling:\n  method: importance\n")
    a, b = load_plan(tmp_path / "a.yaml"), load_plan(tmp_path / "b.yaml")
    assert a.campaign_hash != b.campaign_hash and a.sampling is None and b.sampling is not None
    # ``tilt: shift`` written out is the campaign without the key; the signature tilt another
    (tmp_path / "c.yaml").write_text(plain + "sampling:\n  method: importance\n  tilt: shift\n")
    (tmp_path / "d.yaml").write_text(plain + "sampling:\n  method: importance\n  tilt: signature\n")
    c, d = load_plan(tmp_path / "c.yaml"), load_plan(tmp_path / "d.yaml")
    assert c.campaign_hash == b.campaign_hash != d.campaign_hash
    root = Path(__file__).resolve().parents[1]
    shipped = json.loads((root / "examples" / "quickstart-summary.json").read_text())
    assert (
        load_plan(root / "scenarios" / "quickstart.yaml").campaign_hash == shipped["campaign_hash"]
    )


MISSED = """\
name: missed
duration: 0.2
faults:
  - {plane: sensor, channel: 1, kind: bias, at: 0.1, size: 5.0e-6}
sweep:
  seeds: SEEDS
summary:
  max_delay: 0.05
"""


def test_a_weighted_missed_detection_is_inside_the_brute_force_interval(tmp_path: Path) -> None:
    """A sensor bias of one noise standard deviation, missed within 50 ms in about a third of
    the runs: 600 runs by brute force; 300 with sensor 1's noise shifted 0.3 sigma against the
    bias over the 50 ms from its onset (by hand), and 300 under the cross-entropy tilt. Each
    weighted estimate inside brute force's 95 % interval and brute force's inside each of
    theirs; more of the hand-tilted runs miss, and the fitted tilt's estimate rests on more
    effective event runs (136.5 against 32.9: at a third the event is not rare, and the fit
    stays near the untilted noise)."""
    brute = MISSED.replace("SEEDS", "600")
    tilted = MISSED.replace("SEEDS", "300").replace("name: missed", "name: missed-tilted") + (
        "sampling:\n  method: importance\n  sensors: [1]\n  shift: -0.3\n  start: 0.1\n"
        "  window: 0.05\n  mirrored: false\n"
    )
    fitted = MISSED.replace("SEEDS", "300").replace("name: missed", "name: missed-fitted") + (
        "sampling:\n  method: importance\n  tilt: cross-entropy\n"
    )
    out = {}
    for name, text in (("brute", brute), ("tilted", tilted), ("fitted", fitted)):
        (tmp_path / f"{name}.yaml").write_text(text)
        report = [] if name == "tilted" else ["--no-report"]
        assert main(["run", str(tmp_path / f"{name}.yaml"), "--out", str(tmp_path / name),
                     "--workers", "1", "--quiet", *report]) in (0, 1)  # fmt: skip
        out[name] = json.loads((tmp_path / name / "summary.json").read_text())
    bf = out["brute"]["cases"][0]["faults"][0]
    k, m = bf["happened"] - bf["detected_in_time"], bf["happened"]
    assert 0.2 < k / m < 0.5, (k, m)
    f = out["tilted"]["cases"][0]["faults"][0]
    miss = f["importance"]["missed"]
    lo, hi = bf["detection_in_time_ci"]
    assert 1 - hi <= miss["probability"] <= 1 - lo, (miss, bf)
    assert miss["probability_ci"][0] <= k / m <= miss["probability_ci"][1], (miss, k, m)
    assert 1 - f["detection_in_time_probability"] > k / m  # the tilt makes misses commoner
    assert f["importance"]["within_s"] == 0.05
    html = (tmp_path / "tilted" / "report.html").read_text()
    assert "Weighted misses: sensor.1.bias not detected within 0.05 s" in html
    assert "shifted -0.3 sigma over 0.05 s from 0.1 s" in html
    fit = out["fitted"]["cases"][0]["faults"][0]["importance"]["missed"]
    assert 1 - hi <= fit["probability"] <= 1 - lo, (fit, bf)
    assert fit["probability_ci"][0] <= k / m <= fit["probability_ci"][1], (fit, k, m)
    assert fit["effective_event_runs"] > 4 * miss["effective_event_runs"]


def test_a_rare_missed_detection_under_the_cross_entropy_tilt(tmp_path: Path) -> None:
    """A sensor bias of two noise standard deviations, missed within 50 ms: too rare for brute
    force (about 3e-14). 500 runs under the cross-entropy tilt (fitted on the monitor alone in
    6 stages of 2000 pilot runs: sensor 1 against its fault, sensor 3 with it, and the image
    with sensors 2 and 3 exchanged). Each run's ``log_weight`` is the tilt's; the summary and
    the report say what was fitted; the campaign's estimate (3.9e-14 [2.0e-14, 6.9e-14], 11.3
    effective event runs of 175) agrees with the monitor alone's under the same tilt (4000
    runs, other seeds: 2.9e-14) within 3 combined standard errors."""
    text = MISSED.replace("SEEDS", "500").replace("5.0e-6", "1.0e-5") + (
        "sampling:\n  method: importance\n  tilt: cross-entropy\n"
    )
    (tmp_path / "c.yaml").write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "c.yaml"), "--out", str(out), "--workers", "1",
                 "--quiet"]) in (0, 1)  # fmt: skip
    plan = load_plan(tmp_path / "c.yaml")
    miss = case_miss(plan, 0)
    assert (miss.onset, miss.stop) == (200, 301)  # 0.1 s to 0.15 s at 2 kHz, both ends in
    fit = missed_detection_tilt(plan.system.monitor, miss, entropy=pilot_entropy(plan))
    tilt = case_tilt(plan, 0)
    assert isinstance(tilt, Tilt) and tilt.components == 3 and tilt.max_weight == 5.0
    assert fit.reached and len(fit.levels) == 6 and fit.runs == 12000
    v = fit.shift
    assert v[0] < -0.4 and v[2] > 0.4 and abs(v[1]) < 0.1, v  # quiets the pair (3, 1)
    assert np.array_equal(tilt.shift[1], v[[0, 2, 1]])  # and its image quiets (1, 2)
    seeds = [run_seed(plan.entropy, 0, r) for r in range(plan.seeds)]
    got = read_runs(out).column("log_weight").to_numpy()
    want = tilt.run_log_weights(seeds, plan.steps(0))
    assert np.array_equal(got.view(np.int64), want.view(np.int64))
    case = json.loads((out / "summary.json").read_text())["cases"][0]
    how = case["false_alarms"]["importance"]["tilt"]
    assert how == {"kind": "cross-entropy", "fault": "sensor.1.bias", "window_s": [0.1, 0.15],
                   "shift_s": [0.1, 0.15], "shift_sigma": [float(x) for x in v],
                   "exchanged": True, "levels": list(fit.levels), "reached": True,
                   "pilot_runs": 2000, "pilot_runs_total": 12000, "defensive": 0.2}  # fmt: skip
    m = case["faults"][0]["importance"]["missed"]
    alone = estimate_event(miss_score(plan.system.monitor, miss), MISSED_LEVEL, tilt, miss.stop,
                           4000, entropy=77)  # fmt: skip
    assert 1e-15 < alone.p < 1e-12 and m["effective_event_runs"] > 10
    assert abs(m["probability"] - alone.p) <= 3 * math.hypot(m["standard_error"], alone.se)
    html = (out / "report.html").read_text()
    assert "the cross-entropy tilt toward sensor.1.bias missed" in html
    assert "0.1-0.15 s, 6 stages of 2000 pilot runs" in html
    text = format_summary(json.loads((out / "summary.json").read_text()))
    (line,) = [x for x in text.splitlines() if "P(sensor.1.bias not detected within 0.05 s)" in x]
    assert line.endswith(
        f"{m['effective_event_runs']:.1f} effective of {m['event_runs']} event runs"
    )
    assert m["effective_event_runs"] >= 10  # so not flagged (the false alarms' line is)


def test_each_case_of_a_grid_runs_under_its_own_fitted_tilt(tmp_path: Path) -> None:
    """A grid over the bias: each case is its own group (a batch never mixes two cases' tilts),
    each run's ``log_weight`` is its own case's tilt's, and a run of the second case replays
    bit for bit."""
    text = MISSED.replace("SEEDS", "40\n  grid:\n    faults.0.size: [5.0e-6, 7.5e-6]") + (
        "sampling:\n  method: importance\n  tilt: cross-entropy\n  pilot_runs: 500\n"
    )
    (tmp_path / "c.yaml").write_text(text)
    plan = load_plan(tmp_path / "c.yaml")
    assert plan.groups == ((0,), (1,))
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "c.yaml"), "--out", str(out), "--workers", "1", "--quiet",
                 "--no-report"]) in (0, 1)  # fmt: skip
    got = read_runs(out).column("log_weight").to_numpy()
    tilts = [case_tilt(plan, c) for c in (0, 1)]
    assert tilts[0] is not None and tilts[1] is not None
    assert not np.array_equal(tilts[0].shift, tilts[1].shift)
    for c, tilt in enumerate(tilts):
        seeds = [run_seed(plan.entropy, c, r) for r in range(plan.seeds)]
        want = tilt.run_log_weights(seeds, plan.steps(c))
        assert np.array_equal(got[c * 40 : (c + 1) * 40].view(np.int64), want.view(np.int64))
    assert main(["replay", str(out), "57", "--out", str(tmp_path / "replay")]) == 0


def test_the_delay_is_in_the_hash_of_the_cross_entropy_tilt_alone(tmp_path: Path) -> None:
    """``summary.max_delay`` is the window the cross-entropy tilt is fitted to, so another
    delay is another campaign (stored runs are never reused under another tilt); for the other
    tilts it only says how the figures are stated."""
    hashes = {}
    for tilt in ("shift", "cross-entropy"):
        for delay in ("0.05", "0.03"):
            path = tmp_path / f"{tilt}{delay}.yaml"
            path.write_text(MISSED.replace("SEEDS", "2").replace("0.05", delay)
                            + f"sampling:\n  method: importance\n  tilt: {tilt}\n")  # fmt: skip
            hashes[tilt, delay] = load_plan(path).campaign_hash
    assert hashes["shift", "0.05"] == hashes["shift", "0.03"]
    assert hashes["cross-entropy", "0.05"] != hashes["cross-entropy", "0.03"]


@pytest.mark.parametrize(
    ("fault", "extra", "line", "message"),
    [
        ("{plane: sensor, channel: 1, kind: stuck, at: 0.1}", "", 9,
         "sampling.tilt: cross-entropy expected one sensor bias or drift fault in each case, "
         "case 'all' has ['sensor.1.stuck']"),
        ("{plane: actuator, channel: 1, kind: open_coil, at: 0.1}", "", 9,
         "case 'all' has none"),
        ("{plane: sensor, channel: 2, kind: bias, at: 0.1, size: 1.0e-5, every: 0.05, "
         "width: 0.01}", "", 9,
         "sampling.tilt: cross-entropy expected a fault without bursts, faults[0] has every/width"),
        ("{plane: sensor, channel: 2, kind: bias, at: 0.1, size: 1.0e-5}",
         "  pilot_runs: 99\n", 10, "sampling.pilot_runs"),
        ("{plane: sensor, channel: 2, kind: bias, at: 0.1, size: 1.0e-5}",
         "  window: 0.02\n", 10,
         "sampling.window: does not apply with tilt cross-entropy (it reads defensive and "
         "pilot_runs)"),
        ("{plane: sensor, channel: 2, kind: bias, at: 0.1999, size: 1.0e-5}", "", 9,
         "sampling.tilt: cross-entropy expected faults[0] on a frame: at: expected an onset at "
         "or before the run's last frame (0.1995 s at 2000 Hz), got 0.1999 s"),
    ],
)  # fmt: skip
def test_a_bad_cross_entropy_block_is_one_line_naming_its_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], fault: str, extra: str, line: int,
    message: str,
) -> None:  # fmt: skip
    text = (f"name: bad\nduration: 0.2\nfaults:\n  - {fault}\nsweep:\n  seeds: 2\nsampling:\n"
            f"  method: importance\n  tilt: cross-entropy\n{extra}")  # fmt: skip
    (tmp_path / "c.yaml").write_text(text)
    assert main(["run", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"c.yaml:{line}" in err and message in err, err
    assert not (tmp_path / "o").exists()


def test_pilot_runs_is_in_the_hash_of_the_cross_entropy_tilt(tmp_path: Path) -> None:
    """``pilot_runs`` changes what a cross-entropy campaign runs, so its hash (the other tilts
    refuse the field, and hash as before it existed: ``skip`` in the plan)."""
    fault = "faults:\n  - {plane: sensor, channel: 1, kind: bias, at: 0.1, size: 1.0e-5}\n"
    plain = f"name: h\nduration: 0.2\n{fault}sweep:\n  seeds: 2\nsampling:\n  method: importance\n"
    hashes = []
    for extra in ("  tilt: cross-entropy\n", "  tilt: cross-entropy\n  pilot_runs: 500\n",
                  "  tilt: shift\n", "  tilt: signature\n"):  # fmt: skip
        (tmp_path / "c.yaml").write_text(plain + extra)
        hashes.append(load_plan(tmp_path / "c.yaml").campaign_hash)
    assert len(set(hashes)) == 4


def test_a_drawn_fault_field_is_refused_under_the_cross_entropy_tilt(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = (
        "name: bad\nduration: 0.2\nfaults:\n  - {plane: sensor, channel: 2, kind: bias, "
        "at: 0.1, size: 1.0e-5}\nsweep:\n  seeds: 2\n  random:\n    faults.0.at: "
        "{uniform: [0.05, 0.1]}\nsampling:\n  method: importance\n  tilt: cross-entropy\n"
    )
    (tmp_path / "c.yaml").write_text(text)
    assert main(["run", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "c.yaml:11" in err, err
    assert "faults[0].at is drawn at random" in err, err


def test_a_campaign_under_the_signature_tilt_weighs_every_run(tmp_path: Path) -> None:
    """``tilt: signature`` on the raised-rate system: each run's ``log_weight`` is the
    signature tilt's, the summary says which tilt, and the weighted false alarms come from
    those columns."""
    (tmp_path / "raised.yaml").write_text(SYSTEM)
    text = CAMPAIGN.split("sampling:")[0] + "sampling:\n  method: importance\n  tilt: signature\n"
    (tmp_path / "c.yaml").write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(tmp_path / "c.yaml"), "--out", str(out), "--workers", "1"]) == 0
    plan = load_plan(tmp_path / "c.yaml")
    tilt = case_tilt(plan, 0)
    assert isinstance(tilt, SignatureTilt) and tilt.steps == plan.steps(0) == 400
    seeds = [run_seed(plan.entropy, 0, r) for r in range(plan.seeds)]
    got = read_runs(out).column("log_weight").to_numpy()
    assert np.array_equal(got.view(np.int64), tilt.run_log_weights(seeds, 400).view(np.int64))
    imp = json.loads((out / "summary.json").read_text())["cases"][0]["false_alarms"]["importance"]
    assert imp["tilt"] == {"kind": "signature", "radius_sigma": tilt.radius,
                           "components": tilt.components, "defensive": 0.2}  # fmt: skip
    assert "the signature tilt: every GLR candidate of plane 1" in (out / "report.html").read_text()

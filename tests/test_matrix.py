"""The two-fail-operative matrix (triplex.claims.matrix): its draws, the classification of a run
and the bound a claimed cell must reach, pinned at their boundaries on synthetic metrics (the
runs themselves are measured by ``triplex claims``; one small search runs them here)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from faults import PLANES
from triplex.apps.cli import main
from triplex.campaign.summary import clopper_pearson
from triplex.claims.claims import (
    MANOEUVRE_DB,
    MANOEUVRE_SETTLE,
    MIN_ISOLATION_DB,
    failed_code,
    isolation_bound,
)
from triplex.claims.matrix import (
    GAPS,
    GROUP,
    MATRIX_CLAIMS,
    MIN_P_OPERATIVE,
    ONSETS,
    Cell,
    CellResult,
    MatrixResult,
    classify,
    draw_cell_example,
    draw_matrix,
    get_matrix_claim,
    search_matrix,
)
from triplex.claims.space import DETECTION, LOCATABLE, DisturbanceCase, Example, FaultCase
from triplex.claims.tables import matrices_markdown, matrix_markdown
from triplex.errors import ConfigError
from triplex.loop.closed_loop import closed_loop_poles
from triplex.loop.config import LoopConfig
from triplex.loop.control import solve_hdc_gains
from triplex.loop.plant import passive_transmissibility

DT = 5e-4


def _metrics(**over: float) -> dict[str, float]:
    """The metrics of an operative run: sensor 1 isolated at 1.0 s, 60 dB everywhere."""
    m: dict[str, float] = {"system.failsafe_at": math.nan}
    for p in PLANES:
        m[f"{p}.status"] = 0.0
        m[f"{p}.failed_at"] = math.nan
        for c in (1, 2, 3):
            m[f"{p}.{c}.isolated"] = 0.0
            m[f"{p}.{c}.isolated_at"] = math.nan
    for c in (1, 2, 3):
        m[f"channel.{c}.failsafe_at"] = math.nan
    m["sensor.1.isolated"] = 1.0
    m["sensor.1.isolated_at"] = 1.0
    m["isolation_db"] = 60.0
    m["isolation_db_recovered"] = 60.0
    m.update(over)
    return m


def _example(g: float = 0.0) -> Example:
    a = FaultCase("sensor", 1, "zero", at=0.5)
    b = FaultCase("sensor", 2, "zero", at=0.6)
    return Example((a, b), DisturbanceCase(g=g, ramp=0.5, start=1.5), 0)


def test_an_operative_run_is_operative() -> None:
    assert classify(_metrics(), None, _example(), "sensor", 3.0) == ("operative", "")


@pytest.mark.parametrize("key", ["isolation_db", "isolation_db_recovered"])
def test_the_40_db_bound_at_just_below_and_above(key: str) -> None:
    at = classify(_metrics(**{key: MIN_ISOLATION_DB}), None, _example(), "sensor", 3.0)
    below = np.nextafter(MIN_ISOLATION_DB, 0.0)
    under = classify(_metrics(**{key: below}), None, _example(), "sensor", 3.0)
    above = np.nextafter(MIN_ISOLATION_DB, 100.0)
    over = classify(_metrics(**{key: above}), None, _example(), "sensor", 3.0)
    assert at[0] == "operative" and over[0] == "operative"
    assert under[0] == "silent"  # degraded with no status says nothing: silent
    nan = classify(_metrics(**{key: math.nan}), None, _example(), "sensor", 3.0)
    assert nan[0] == "silent"


def test_the_recovery_window_is_not_judged_when_nothing_was_isolated() -> None:
    m = _metrics(**{"sensor.1.isolated": 0.0, "sensor.1.isolated_at": math.nan})
    m["isolation_db_recovered"] = math.nan
    assert classify(m, None, _example(), "sensor", 3.0)[0] == "operative"


def test_a_recovery_window_ending_after_the_run_is_not_judged_to_the_sample() -> None:
    """The last isolation at ``duration - 1 s`` leaves the window inside the run (judged: a
    NaN recovery, nothing measured, is silent); one frame later it ends after the run: only the
    end-of-run isolation judges it."""
    for at, verdict in ((2.0, "silent"), (2.0 + DT, "operative")):
        m = _metrics(**{"sensor.1.isolated_at": at, "isolation_db_recovered": math.nan})
        assert classify(m, None, _example(), "sensor", 3.0)[0] == verdict


def test_a_ramping_manoeuvre_in_the_recovery_window_uses_its_own_bound() -> None:
    # the ramp runs 1.5-2.0 s; the window is 1.75-2.0 s after the isolation at 1.0 s
    m = _metrics(isolation_db_recovered=MANOEUVRE_DB)
    assert classify(m, None, _example(g=3.0), "sensor", 3.0)[0] == "operative"
    m = _metrics(isolation_db_recovered=np.nextafter(MANOEUVRE_DB, 0.0))
    assert classify(m, None, _example(g=3.0), "sensor", 3.0)[0] == "silent"
    # a ramp that ended more than MANOEUVRE_SETTLE before the window: its bound is 40 dB
    early = Example(_example().faults, DisturbanceCase(g=3.0, ramp=0.2, start=1.1), 0)
    m = _metrics(isolation_db_recovered=MANOEUVRE_DB)
    assert classify(m, None, early, "sensor", 3.0)[0] == "silent"
    # ... and less than that: the manoeuvre's bound
    late = Example(_example().faults, DisturbanceCase(g=3.0, ramp=0.2, start=1.2), 0)
    assert classify(m, None, late, "sensor", 3.0)[0] == "operative"


def test_the_manoeuvre_bound_is_the_passive_isolation_rounded_up() -> None:
    """MANOEUVRE_DB is the passive mount's isolation at omega_b (13.599 dB) rounded up to
    0.1 dB: at least passive, and not 0.1 dB more."""
    cfg = LoopConfig()
    passive = -20.0 * math.log10(abs(passive_transmissibility(cfg.plant, cfg.controller.omega_b)))
    assert passive <= MANOEUVRE_DB < passive + 0.1
    assert math.ceil(passive * 10.0) / 10.0 == MANOEUVRE_DB


def test_the_manoeuvre_bound_lasts_manoeuvre_settle_after_the_ramp_to_the_bit() -> None:
    d = DisturbanceCase(g=3.0, ramp=0.5, start=1.0)
    end = d.start + d.ramp + MANOEUVRE_SETTLE
    assert isolation_bound(d, end, end + 0.25) == MIN_ISOLATION_DB
    assert isolation_bound(d, np.nextafter(end, 0.0), end + 0.25) == MANOEUVRE_DB
    assert isolation_bound(d, np.nextafter(end, 9.0), end + 0.25) == MIN_ISOLATION_DB
    # a window ending at the ramp's start is not in it; one a bit later is
    assert isolation_bound(d, 0.5, d.start) == MIN_ISOLATION_DB
    assert isolation_bound(d, 0.5, np.nextafter(d.start, 9.0)) == MANOEUVRE_DB
    # no manoeuvre (g = 0): 40 dB whatever the ramp's numbers
    flat = DisturbanceCase(g=0.0, ramp=0.5, start=1.0)
    assert isolation_bound(flat, 1.0, 1.25) == MIN_ISOLATION_DB


def test_manoeuvre_settle_is_the_slowest_closed_loop_mode_taking_26_db_off() -> None:
    """ln(10 ** (26.4 / 20)) / sigma of the slowest pole of the loop with the design gains
    (7.17 /s: 0.424 s), rounded up to 10 ms."""
    cfg = LoopConfig()
    g = solve_hdc_gains(cfg)
    s = closed_loop_poles(cfg, np.stack([g.k_op, g.c_op], axis=1)).s
    sigma = float(-np.max(np.real(s)))
    need = math.log(10.0 ** ((MIN_ISOLATION_DB - MANOEUVRE_DB) / 20.0)) / sigma
    assert need <= MANOEUVRE_SETTLE < need + 0.01


def test_a_failed_plane_is_explicit_and_a_healthy_isolation_is_not_operative() -> None:
    m = _metrics(**{"sensor.status": float(failed_code("sensor")), "sensor.failed_at": 1.2})
    assert classify(m, None, _example(), "sensor", 3.0)[0] == "explicit"
    m = _metrics(**{"sensor.3.isolated": 1.0, "sensor.3.isolated_at": 1.1})
    verdict, why = classify(m, None, _example(), "sensor", 3.0)
    assert verdict == "silent" and "healthy sensor 3" in why
    # channel 3 fail-passive says so, but not while sensor 2's fault stays in use unseen
    m = _metrics(**{"channel.3.failsafe_at": 1.3})
    verdict, why = classify(m, None, _example(), "sensor", 3.0)
    assert verdict == "silent" and "sensor.2.zero in use and silent" in why
    m.update({"sensor.2.isolated": 1.0, "sensor.2.isolated_at": 0.62})
    assert classify(m, None, _example(), "sensor", 3.0)[0] == "explicit"
    assert classify(_metrics(), "an invariant", _example(), "sensor", 3.0)[0] == "silent"


def test_a_dead_channel_is_not_fail_passive() -> None:
    ex = Example((FaultCase("channel", 3, "kill", at=0.5),), DisturbanceCase(), 0)
    m = _metrics(**{"channel.3.failsafe_at": 0.6, "sensor.1.isolated": 0.0})
    m.update({"sensor.1.isolated_at": math.nan, "sensor.3.isolated": 1.0})
    m["sensor.3.isolated_at"] = 0.51
    assert classify(m, None, ex, "channel", 3.0)[0] == "operative"
    m["channel.2.failsafe_at"] = 0.6
    assert classify(m, None, ex, "channel", 3.0)[0] == "explicit"


@pytest.mark.parametrize(
    ("runs", "operative", "state"),
    [(72, 72, "shown"), (71, 71, "open"), (73, 72, "open"), (8, 8, "open"), (8, 0, "refuted")],
)
def test_a_claimed_cell_is_shown_from_72_of_72(runs: int, operative: int, state: str) -> None:
    c = CellResult(Cell("zero", "zero", 0), claimed=True)
    for i in range(runs):
        c.add("operative" if i < operative else "explicit", "why", _example())
    assert c.state == state
    assert c.held is (state == "shown")
    assert (c.interval()[0] >= MIN_P_OPERATIVE) is (state == "shown")


def test_refuted_is_the_upper_bound_below_095_to_the_run() -> None:
    n = 75
    states = []
    for k in range(n + 1):
        c = CellResult(Cell("zero", "zero", 0), claimed=True)
        for i in range(n):
            c.add("operative" if i < k else "explicit", "why", _example())
        states.append(c.state)
        assert (c.state == "refuted") is (clopper_pearson(k, n)[1] < MIN_P_OPERATIVE)
    # the three states in order, each boundary one run wide
    first_open, first_shown = states.index("open"), states.index("shown")
    assert set(states[:first_open]) == {"refuted"} and set(states[first_shown:]) == {"shown"}
    assert first_shown == n  # only 75 of 75 reaches 0.95 at 75 runs


def test_the_verdict_of_a_matrix() -> None:
    claim = get_matrix_claim("two-fail-operative-actuator")
    res = MatrixResult(claim, 1, [CellResult(c, claim.claimed(c)) for c in claim.cells()])
    for c in res.cells:
        for _ in range(72):
            c.add("operative", "", _example())
    assert res.verdict == "held" and res.held
    res.cells[0].add("explicit", "one more", _example())
    assert res.verdict == "open" and not res.held
    res.cells[1].add("silent", "quiet", _example())
    assert res.verdict == "FAILED"


def test_one_silent_run_breaks_any_cell_and_an_unclaimed_cell_holds_otherwise() -> None:
    c = CellResult(Cell("bias", "bias", 0), claimed=False)
    c.add("explicit", "FAILED", _example())
    assert c.held and c.explicit == 1 and c.first_failure is not None
    c.add("silent", "quiet", _example())
    assert not c.held and c.silent == 1 and c.first_silent == (_example(), "quiet")


def test_the_draws_keep_the_gap_class_the_channels_and_the_sizes() -> None:
    rng = np.random.default_rng(5)
    d = DisturbanceCase()
    for g, gap in enumerate(GAPS):
        for _ in range(200):
            ex = draw_cell_example(rng, "sensor", Cell("bias", "drift", g), d)
            a, b = ex.faults
            frames = round((b.at - a.at) / DT)
            assert gap.lo <= frames <= gap.hi
            assert ONSETS[0] <= a.at <= ONSETS[1]
            assert a.channel != b.channel and a.until is None and b.until is None
            det_b, det_d = DETECTION[("sensor", "bias")], DETECTION[("sensor", "drift")]
            assert det_b is not None and det_d is not None
            loc_b, loc_d = LOCATABLE[("sensor", "bias")], LOCATABLE[("sensor", "drift")]
            assert loc_b is not None and loc_d is not None
            assert abs(a.param("size")) >= max(det_b.min_size, loc_b.min_size)
            assert abs(b.param("rate")) >= max(det_d.min_size, loc_d.min_size)


def test_the_gap_classes_reach_their_ends() -> None:
    rng = np.random.default_rng(0)
    seen = {
        round((e.faults[1].at - e.faults[0].at) / DT)
        for e in (draw_cell_example(rng, "actuator", Cell("hardover", "hardover", 1),
                                    DisturbanceCase()) for _ in range(3000))
    }  # fmt: skip
    assert min(seen) == 1 and max(seen) == 100


def test_the_draw_is_deterministic_and_cells_share_each_disturbance() -> None:
    claim = get_matrix_claim("two-fail-operative-actuator")
    n = GROUP + 1
    one, two = draw_matrix(claim, n, seed=3), draw_matrix(claim, n, seed=3)
    assert one == two
    assert len(one) == n and len(one[0]) == len(claim.cells())
    # example i of every cell flies disturbance i; every example index its own
    for row in one:
        assert len({ex.disturbance for ex in row}) == 1
    assert len({row[0].disturbance for row in one}) == n
    assert one[0][0] != one[1][0]


def test_claimed_cells_follow_the_declarations() -> None:
    for m in MATRIX_CLAIMS:
        for cell in m.cells():
            locs = [LOCATABLE[(m.plane, k)] for k in (cell.first, cell.second)]
            want = all(loc is not None for loc in locs)
            if cell.gap == 0:
                want = want and all(loc is not None and loc.same_sample for loc in locs)
            assert m.claimed(cell) is want
    channel = get_matrix_claim("two-fail-operative-channel")
    assert not channel.claimed(Cell("kill", "hang", 0)) and channel.claimed(Cell("kill", "hang", 1))
    with pytest.raises(ConfigError, match="two-fail-operative-sensor"):
        get_matrix_claim("two-fail")


def test_triplex_claims_measures_a_matrix_and_writes_it(tmp_path: Path) -> None:
    """One run per cell of the channel matrix through the command: the matrix printed, kept in
    claims.json, rendered in claims.md from the JSON alone, a replay per silent cell."""
    claim = get_matrix_claim("two-fail-operative-channel")
    args = ["claims", "--only", claim.name, "--per-cell", "1", "--quiet", "--out", str(tmp_path)]
    rc = main(args)
    doc = json.loads((tmp_path / "claims.json").read_text())
    (m,) = doc["matrices"]
    assert doc["claims"] == [] and doc["runs_per_cell"] == 1
    assert m["examples"] == len(claim.cells()) == len(m["cells"]) == 27
    assert sum(c["operative"] + c["explicit"] + c["silent"] for c in m["cells"]) == 27
    assert rc == (1 if m["verdict"] == "FAILED" else 0)  # open at 1 per cell is no failure
    assert (tmp_path / "claims.md").read_text() == matrices_markdown(doc) + "\n"
    for c in m["cells"]:
        assert ("replay_silent" in c) is (c["silent"] > 0)
        if c["silent"]:
            assert (tmp_path / c["replay_silent"]).is_file()
    table = matrix_markdown(m).splitlines()
    assert len(table) == 4 + len(claim.kinds)


def test_a_pool_gives_the_same_cells(tmp_path: Path) -> None:
    """The matrix measured in two spawned processes equals the matrix measured in this one
    (runs of 20 ms: the equality is what is tested, not the verdicts)."""
    import concurrent.futures as cf
    import multiprocessing

    claim = get_matrix_claim("two-fail-operative-channel")
    here = search_matrix(claim, GROUP + 1, seed=4, duration=0.02)
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=2, mp_context=ctx) as pool:
        there = search_matrix(claim, GROUP + 1, seed=4, duration=0.02, pool=pool)
    assert [c.as_dict() for c in here.cells] == [c.as_dict() for c in there.cells]
    assert here.tried == (GROUP + 1) * 27


def test_two_channels_lost_at_once_outvoting_sensor_1_is_explicit_when_said() -> None:
    """Channels 2 and 3 killed at one sample: their missing sensor words agree and outvote
    healthy sensor 1; plane 1 FAILED and the system fail-passive say so: explicit, not silent
    (each plane judged by its own rule); the same isolation unsaid is silent."""
    ex = Example(
        (FaultCase("channel", 2, "kill", at=0.98), FaultCase("channel", 3, "kill", at=0.98)),
        DisturbanceCase(),
        0,
    )
    m = _metrics(**{"sensor.1.isolated_at": 0.981, "isolation_db": 13.6})
    for c in (2, 3):
        for p in PLANES:
            m[f"{p}.{c}.isolated"], m[f"{p}.{c}.isolated_at"] = 1.0, 0.99
    said = dict(m, **{"sensor.status": float(failed_code("sensor")), "sensor.failed_at": 0.9955})
    said["system.failsafe_at"] = 0.9955
    assert classify(said, None, ex, "channel", 3.0)[0] == "explicit"
    verdict, why = classify(m, None, ex, "channel", 3.0)
    assert verdict == "silent" and "healthy sensor 1" in why


def test_replay_cells_rebuilds_a_cells_first_failure_from_claims_json() -> None:
    """``tools/replay_cells.py`` reruns what ``claims.json`` keeps of a run: the same faults,
    entropy and disturbance (the rotor speed to its last bits, as ``omega / omega_b``)."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
    try:
        import replay_cells
    finally:
        sys.path.pop(0)
    faults = (
        FaultCase("sensor", 2, "bias", at=0.399, params=(("size", -1.9e-05),)),
        FaultCase("sensor", 1, "intermittent", at=0.6, params=(("size", 1e-4), ("period", 0.1))),
    )
    dist = DisturbanceCase(639.7, 0.9968, 1.39, second=233.3, g=-2.5, ramp=0.5, start=2.3)
    ex = Example(faults, dist, 3135698509210327619)
    cell = CellResult(Cell("bias", "intermittent", 2), True)
    cell.add("explicit", "system fail-passive at 0.6080 s", ex)
    back = replay_cells.example(json.loads(json.dumps(cell.as_dict()))["first_failure"])
    assert back.faults == faults and back.entropy == ex.entropy
    assert back.disturbance.speed == pytest.approx(dist.speed, rel=1e-15)
    assert back == Example(
        faults, DisturbanceCase(**{**vars(dist), "speed": back.disturbance.speed}), ex.entropy
    )

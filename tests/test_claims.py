"""The claims machinery: batched runs equal runs alone, replays give the search's bits, the
predicates are pinned at their bounds, the shrinker finds the simplest failing example, the
invariants fire at the frame they are broken, and a small budget of every claim's search
(the thorough budget is behind the slow marker)."""

from __future__ import annotations

import json
import math
from collections import Counter
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis.stateful import run_state_machine_as_test

from triplex.apps import claims as claims_app
from triplex.apps.cli import main
from triplex.campaign.plan import plan_from_text, run_inputs
from triplex.claims import CLAIMS, INVARIANTS, InvariantRecorder, get_claim, run_examples
from triplex.claims.claims import MIN_ISOLATION_DB, MIN_RINGDOWN_DB
from triplex.claims.replay import campaign_yaml
from triplex.claims.search import (
    ClaimResult,
    Outcome,
    check_example,
    draw_examples,
    search,
    shrink,
)
from triplex.claims.space import DURATION, NOMINAL, DisturbanceCase, Example, FaultCase
from triplex.system.config import reference_system
from triplex.system.simulation import simulate
from triplex.testing.machine import SystemMachine

BIAS = FaultCase("sensor", 2, "bias", at=0.6, params=(("size", 5e-5),))
HARD = FaultCase("actuator", 3, "hardover", at=0.8, params=(("polarity", 1.0),))
OFFSET = FaultCase("controller", 1, "offset", at=0.7, until=0.9, params=(("size", 200.0),))


def _same(a: dict[str, float], b: dict[str, float]) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert np.float64(a[k]).tobytes() == np.float64(b[k]).tobytes(), k


@pytest.mark.slow
def test_an_example_in_a_batch_gives_the_bits_it_gives_alone() -> None:
    """Examples with different faults share one batch (absent faults have their onset at
    infinity there): each gives, metric for metric and bit for bit, what it gives alone."""
    exs = [
        Example((BIAS,), NOMINAL, 11),
        Example((HARD, BIAS), NOMINAL, 12),
        Example((OFFSET,), NOMINAL, 13),
        Example((), NOMINAL, 14),
    ]
    together = run_examples(exs, duration=1.2)
    for ex, (m, v) in zip(exs, together, strict=True):
        (alone, va) = run_examples([ex], duration=1.2)[0]
        _same({k: m[k] for k in alone}, alone)
        assert v == va


@pytest.mark.slow
def test_the_replay_yaml_is_a_campaign_that_gives_the_search_its_bits() -> None:
    """The counterexample YAML loads as a campaign; its one run has the example's seed and
    faults, so simulating it gives exactly the metrics the search saw."""
    ex = Example((HARD, OFFSET), DisturbanceCase(700.0, 1.002, 0.3, 100.0, 1.5, 0.5, 0.4), 99)
    ((m, _),) = run_examples([ex])
    text = campaign_yaml("one-actuator-fault", ex, "something")
    plan = plan_from_text(text, "replay.yaml")
    faults, seeds, _ = run_inputs(plan, [0])
    assert seeds[0].entropy == ex.entropy and seeds[0].spawn_key == (0, 0)
    case = plan.cases[0]
    res = simulate(plan.system, faults, case.duration, seeds, case.disturbance)
    _same({k: float(v[0]) for k, v in res.metrics.items()}, m)


def _metrics(**over: float) -> dict[str, float]:
    """A fault-free run's metrics that hold every claim; ``over`` changes some."""
    m: dict[str, float] = {"isolation_db": 90.0, "system.failsafe_at": math.nan}
    for p in ("sensor", "controller", "actuator"):
        m[f"{p}.status"] = 0.0
        m[f"{p}.failed_at"] = math.nan
        for c in (1, 2, 3):
            m[f"{p}.{c}.isolated"] = 0.0
            m[f"{p}.{c}.isolated_at"] = math.nan
            m[f"{p}.{c}.false_alarms"] = 0.0
    for c in (1, 2, 3):
        m[f"channel.{c}.failsafe_at"] = math.nan
    m.update(over)
    return m


def test_the_isolation_bounds_are_pinned() -> None:
    claim = get_claim("fault-free")
    ex = Example((), NOMINAL, 0)
    assert claim.check(_metrics(isolation_db=MIN_ISOLATION_DB), ex) == ""
    assert claim.check(_metrics(isolation_db=np.nextafter(MIN_ISOLATION_DB, 0)), ex) != ""
    assert claim.check(_metrics(isolation_db=math.nan), ex) != ""
    one = get_claim("one-sensor-fault")
    f = replace(BIAS, params=(("size", 1e-6),))  # below its declared size: no detection claimed
    fx = Example((f,), NOMINAL, 0)
    ok = _metrics(**{"sensor.2.bias.isolation_db_after": MIN_RINGDOWN_DB})
    assert one.check(ok, fx) == ""
    low = np.nextafter(MIN_RINGDOWN_DB, 0)
    assert "after sensor.2.bias" in one.check(
        _metrics(**{"sensor.2.bias.isolation_db_after": low}), fx
    )


def test_a_detection_is_claimed_to_the_declared_delay() -> None:
    """A 50 um bias is declared detected within 60 ms and then isolated: at 60 ms it holds,
    one ulp later it fails; never detected fails; detected but not isolated fails."""
    claim = get_claim("one-sensor-fault")
    ex = Example((BIAS,), NOMINAL, 0)
    iso = {"sensor.2.isolated": 1.0, "sensor.2.isolated_at": 0.61}
    assert claim.check(_metrics(**{"sensor.2.bias.detection_delay": 0.06}, **iso), ex) == ""
    late = np.nextafter(0.06, 1)
    assert "detected after" in claim.check(
        _metrics(**{"sensor.2.bias.detection_delay": late}, **iso), ex
    )
    assert "not detected" in claim.check(
        _metrics(**{"sensor.2.bias.detection_delay": math.nan}, **iso), ex
    )
    assert "never isolated" in claim.check(_metrics(**{"sensor.2.bias.detection_delay": 0.01}), ex)
    # a healthy sensor isolated
    bad = _metrics(**{"sensor.2.bias.detection_delay": 0.01, "sensor.1.isolated": 1.0}, **iso)
    assert "healthy sensor 1" in claim.check(bad, ex)


def test_two_faults_blame_and_silence_are_pinned() -> None:
    """Two sensor faults: the healthy sensor isolated while a faulty one is in use fails,
    unless the plane says FAILED; a detectable fault left in use with no status fails."""
    claim = get_claim("two-sensor-faults")
    a = replace(BIAS, channel=1)
    b = replace(BIAS, channel=2, at=0.62, params=(("size", -8e-5),))
    ex = Example((a, b), NOMINAL, 0)
    healthy = {"sensor.3.isolated": 1.0, "sensor.3.isolated_at": 0.6, "sensor.status": 2.0}
    assert "while faulty" in claim.check(_metrics(**healthy), ex)
    from triplex.sensors.monitor import SensorStatus

    failed = dict(healthy, **{"sensor.status": float(SensorStatus.FAILED)})
    assert claim.check(_metrics(**failed), ex) == ""
    one = {"sensor.1.isolated": 1.0, "sensor.1.isolated_at": 0.6, "sensor.status": 2.0}
    assert "silent" in claim.check(_metrics(**one), ex)
    both = dict(one, **{"sensor.2.isolated": 1.0, "sensor.2.isolated_at": 0.63})
    assert claim.check(_metrics(**both), ex) == ""
    # sensor 1 isolated, sensor 3 (healthy) isolated, sensor 2 in use: wrong while sensor 2's
    # fault lasts to the end (or one sample past it), right once it has ended
    wrong = dict(healthy, **{"sensor.1.isolated": 1.0, "sensor.1.isolated_at": 0.6})
    assert "while faulty sensor 2" in claim.check(_metrics(**wrong), ex)
    for until, held in ((DURATION, False), (np.nextafter(DURATION, 0), True), (0.7, True)):
        tx = Example((a, replace(b, until=until)), NOMINAL, 0)
        assert (claim.check(_metrics(**wrong), tx) == "") is held, until


def test_the_shrinker_finds_the_simplest_failing_example() -> None:
    """A claim that fails whenever a sensor bias is above 1e-4 m: from a complex failing
    example (two faults, a manoeuvre, odd numbers) the shrinker gets to one bias of 2e-4 m
    in channel 1 at 1 s, permanent, under the nominal disturbance."""
    claim = replace(
        get_claim("faults-in-different-planes"),
        min_faults=1,
        valid=lambda fs: len(fs) >= 1,
    )

    def fails(ex: Example) -> str:
        big = [f for f in ex.faults if f.kind == "bias" and abs(f.param("size")) > 1e-4]
        return "too big" if big else ""

    def runner(c, exs, system):  # type: ignore[no-untyped-def]
        return [Outcome(e, {}, fails(e)) for e in exs]

    start = Example(
        (
            FaultCase("actuator", 2, "drift", at=0.7311, until=0.9, params=(("rate", 33.3),)),
            FaultCase("sensor", 3, "bias", at=0.8123, until=1.01, params=(("size", 2.345e-4),)),
        ),
        DisturbanceCase(1234.0, 1.003, 0.7, 55.0, 2.5, 0.8, 1.1),
        5,
    )
    best, tried = shrink(claim, Outcome(start, {}, "too big"), runner=runner)
    assert best.example == Example(
        (FaultCase("sensor", 1, "bias", at=1.0, params=(("size", 2e-4),)),), NOMINAL, 5
    )
    assert tried > 0
    # --shrink-rounds: 0 keeps the example as found; each round tries one batch of candidates.
    rounds = []

    def counting(c, exs, system):  # type: ignore[no-untyped-def]
        rounds.append(len(exs))
        return runner(c, exs, system)

    assert shrink(claim, Outcome(start, {}, "too big"), max_rounds=0, runner=counting) == (
        Outcome(start, {}, "too big"),
        0,
    )
    one, tried_one = shrink(claim, Outcome(start, {}, "too big"), max_rounds=1, runner=counting)
    assert len(rounds) == 1 and tried_one == rounds[0] and one.example != start
    two, _ = shrink(claim, Outcome(start, {}, "too big"), max_rounds=2, runner=counting)
    assert len(rounds) == 3 and two.example != one.example


def _frame(k: int, **over: object) -> SimpleNamespace:
    """A fault-free frame of one run (the fields the invariants read)."""
    f = dict(
        sensor_isolated=np.zeros((1, 3, 3), bool),
        sensor_status=np.zeros((1, 3), np.int64),
        failsafe=np.zeros((1, 3), bool),
        node_isolated=np.zeros((1, 3), bool),
        node_status=np.zeros(1, np.int64),
        word=np.zeros(1, np.int64),
        active=np.ones((1, 3), bool),
        servo_status=np.zeros(1, np.int64),
        current=np.ones((1, 3)),
    )
    f.update(over)
    return SimpleNamespace(
        k=k,
        up=np.ones((1, 3), bool),
        channels=SimpleNamespace(sensor_isolated=f["sensor_isolated"],
                                 sensor_status=f["sensor_status"], failsafe=f["failsafe"]),
        node=SimpleNamespace(isolated=f["node_isolated"], status=f["node_status"],
                             frame=np.concatenate([np.zeros((1, 4), np.int64),
                                                   np.asarray(f["word"])[:, None]], axis=1)),
        servo=SimpleNamespace(active=f["active"], status=f["servo_status"], current=f["current"]),
    )  # fmt: skip


@pytest.mark.parametrize("code", range(len(INVARIANTS)))
def test_each_invariant_fires_at_the_frame_it_is_broken(code: int) -> None:
    """Frames 0-4 keep every invariant (a lane shut down at frame 3 with its current, a
    processor isolated with DEGRADED status and its bit in the status word); frame 5 breaks
    invariant ``code`` alone: the recorder names it, at frame 5."""
    iso1 = np.zeros((1, 3), bool)
    iso1[0, 1] = True
    down = dict(active=np.array([[True, True, False]]), servo_status=np.array([1]))
    good = [_frame(k) for k in range(3)]
    good.append(_frame(3, **down))  # the trip step: still its current
    good.append(_frame(4, **down, current=np.array([[1.0, 1.0, 0.0]]), node_isolated=iso1,
                       node_status=np.array([2]), word=np.array([16])))  # fmt: skip
    base = dict(down, current=np.array([[1.0, 1.0, 0.0]]), node_isolated=iso1,
                node_status=np.array([2]), word=np.array([16]))  # fmt: skip
    s_iso = np.zeros((1, 3, 3), bool)
    broken = {
        0: None,  # needs a sensor isolated first: below
        1: dict(
            node_isolated=np.zeros((1, 3), bool), node_status=np.array([0]), word=np.array([0])
        ),
        2: dict(active=np.ones((1, 3), bool), servo_status=np.array([0]), current=np.ones((1, 3))),
        3: None,
        4: dict(sensor_status=np.array([[2, 0, 0]])),
        5: dict(node_status=np.array([0])),
        6: dict(servo_status=np.array([2])),
        7: dict(word=np.array([0])),
        8: dict(current=np.array([[1.0, 1.0, 0.5]])),
    }
    rec = InvariantRecorder(1)
    if code in (0, 3):  # a latch broken: set at frame 4, cleared at 5
        key = "sensor_isolated" if code == 0 else "failsafe"
        val = s_iso.copy()
        val[0, :, 0] = True
        on = {key: val if code == 0 else np.ones((1, 3), bool)}
        if code == 0:
            on["sensor_status"] = np.full((1, 3), 2)
        good[4] = _frame(4, **base, **on)
        last = _frame(5, **base)
    else:
        last = _frame(5, **{**base, **broken[code]})  # type: ignore[dict-item]
    for fr in good:
        rec.record(fr)  # type: ignore[arg-type]
    assert rec.violation(0) is None
    rec.record(last)  # type: ignore[arg-type]
    assert rec.first_at[0] == 5 and rec.code[0] == code, (rec.first_at, rec.code)
    assert INVARIANTS[code] in (rec.violation(0) or "")


def test_a_sensor_is_re_admitted_only_with_another_isolated() -> None:
    """The analytical check's revision (a sensor outvoted by two agreeing faulty ones
    re-admitted in the frame one or both are isolated) keeps the latch invariant; a sensor
    cleared with no other isolated breaks it."""
    one = np.zeros((1, 3, 3), bool)
    one[0, :, 0] = True
    two = np.zeros((1, 3, 3), bool)
    two[0, :, 1:] = True
    half = np.zeros((1, 3, 3), bool)
    half[0, :, 1] = True
    none = np.zeros((1, 3, 3), bool)
    for after, status, broken in ((two, 3, False), (half, 2, False), (none, 0, True)):
        rec = InvariantRecorder(1)
        rec.record(_frame(0, sensor_isolated=one, sensor_status=np.full((1, 3), 2)))  # type: ignore[arg-type]
        rec.record(_frame(1, sensor_isolated=after, sensor_status=np.full((1, 3), status)))  # type: ignore[arg-type]
        assert (rec.violation(0) is not None) is broken
        if broken:
            assert INVARIANTS[0] in (rec.violation(0) or "")


@pytest.mark.slow
def test_the_state_machine_finds_no_violation() -> None:
    """Hypothesis drives the system step: inject pending faults at chosen frames, advance, and
    check the invariants and the blame rules after every frame."""
    run_state_machine_as_test(
        SystemMachine,
        settings=settings(
            max_examples=12,
            stateful_step_count=8,
            deadline=None,
            derandomize=True,
            suppress_health_check=list(HealthCheck),
        ),
    )


HOLDS = [c.name for c in CLAIMS if not c.limit]


@pytest.mark.slow
def test_a_small_search_of_each_claim_holds() -> None:
    """16 examples of each claim that holds, as ``search`` draws them (seed 7), each in its own
    disturbance, every claim's examples in one batch (``simulate(disturbances=)``): no
    counterexample. Each claim alone, at 256 examples, is ``-m slow`` too. Slow itself: a batch
    of 3 s examples costs mostly per frame (104 s at 16 per claim, 85 s at 6, measured with
    ``--durations`` on 2 cores shared with a claims run); the default suite keeps the
    identical-faults search, the command's own test and the state machine below, and issue 20's
    compiled frame should bring it back."""
    owners, examples = [], []
    for name in HOLDS:
        claim = get_claim(name)
        for ex in draw_examples(claim, 16, 7, 16):
            owners.append(claim)
            examples.append(ex)
    failures: dict[str, list[tuple[str, str]]] = {}
    for claim, ex, (m, v) in zip(owners, examples, run_examples(examples), strict=True):
        why = check_example(claim, m, v, ex)
        if why:
            failures.setdefault(claim.name, []).append((str(ex), why))
    assert failures == {}
    assert Counter(c.name for c in owners) == dict.fromkeys(HOLDS, 16)


def test_two_identical_faults_are_told_apart() -> None:
    """What was the limit (every identical pair of offsets or biases at the same sample
    outvoted the healthy channel) holds now: in each example both faulty units are isolated
    and the healthy one is not (the analytical sensor breaks the sensors' tie, each processor's
    wrap-around withholds its own offset words)."""
    claim = get_claim("two-identical-faults")
    assert claim.limit is None
    exs = [replace(e, disturbance=NOMINAL) for e in draw_examples(claim, 6, seed=1, group=6)]
    outs = run_examples(exs)
    planes = set()
    for e, (m, v) in zip(exs, outs, strict=True):
        assert not v and not claim.check(m, e)
        plane = e.faults[0].plane
        planes.add(plane)
        faulty = {f.channel for f in e.faults}
        for c in (1, 2, 3):
            assert m[f"{plane}.{c}.isolated"] == (1.0 if c in faulty else 0.0), (e, c)
    assert planes == {"sensor", "controller"}


@pytest.mark.slow
def test_an_open_coil_near_the_monitor_threshold_is_confirmed() -> None:
    """At 1441 N an open coil's lane miscompares only at the peaks of each cycle (7.5 % of its
    samples): the up-down confirmation shuts it down and isolation stays active. With the old
    consecutive-sample confirmation (``confirmation_leak=0``) it never confirmed, every flag
    held the identification, and isolation fell to 35 dB."""
    ex = [Example((FaultCase("actuator", 1, "open_coil", at=0.9),), DisturbanceCase(1441.0), s)
          for s in (3, 4)]  # fmt: skip
    for m, v in run_examples(ex):
        assert v is None
        assert m["actuator.1.isolated"] == 1.0 and m["isolation_db"] > 90.0, m["isolation_db"]
    old = reference_system()
    old = replace(old, servo=replace(old.servo, confirmation_leak=0))
    for m, _ in run_examples(ex, system=old):
        assert m["actuator.1.isolated"] == 0.0 and 30.0 < m["isolation_db"] < 40.0


def test_the_command_writes_the_table_the_json_and_a_replay(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    rc = main(["claims", "--examples", "2", "--only", "fault-free", "--out", str(tmp_path),
               "--quiet", "--shrink-rounds", "0"])  # fmt: skip
    assert rc == 0
    out = capsys.readouterr().out
    assert "fault-free" in out and "held" in out
    doc = json.loads((tmp_path / "claims.json").read_text())
    by = {c["claim"]: c for c in doc["claims"]}
    assert by["fault-free"]["verdict"] == "held" and by["fault-free"]["examples"] == 2
    assert doc["shrink_rounds"] == 0 and doc["matrices"] == []
    # a failure (no claim fails today: one made up) is written with a replay that validates,
    # and makes the status 1
    claim = get_claim("one-sensor-fault")
    ex = Example((FaultCase("sensor", 2, "bias", at=0.5, params=(("size", 1e-4),)),), NOMINAL, 9)
    bad = ClaimResult(claim, tried=1, failures=1, first=Outcome(ex, {}, "made up"))
    bad.shrunk = bad.first
    claims_app._write(tmp_path, [bad], {"seed": 0})
    doc = json.loads((tmp_path / "claims.json").read_text())
    replay = tmp_path / doc["claims"][0]["replay"]
    assert main(["validate", str(replay)]) == 0
    assert plan_from_text(replay.read_text(), str(replay)).cases[0].duration == DURATION
    assert claims_app._status([bad]) == 1
    limited = ClaimResult(replace(claim, limit="stated"), tried=1, failures=1)
    assert claims_app._status([limited]) == 0  # a limit failing is what it states


def test_a_bad_claim_name_is_a_one_line_error(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["claims", "--only", "nope", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("triplex: error: --only: expected a claim name") and "nope" in err
    assert not (tmp_path / "claims.json").exists()


@pytest.mark.slow
@pytest.mark.parametrize("name", HOLDS)
def test_a_thorough_search_of_each_claim_holds(name: str) -> None:
    r = search(get_claim(name), 256, seed=2026, group=32, shrink_budget_s=0.0)
    assert r.held, [(str(o.example), o.failure) for o in r.examples if o.failure][:3]


@pytest.mark.parametrize("name", [c.name for c in CLAIMS])
def test_every_draw_and_every_shrink_candidate_is_a_valid_example(name: str) -> None:
    """What the search draws, and every simplification the shrinker tries, is an example of
    the claim that the system accepts (a 12-bit word's offset within +/-4095 LSB, a bit 0-11):
    a search never stops on a fault it made up."""
    from triplex.claims.search import candidates
    from triplex.system.simulation import check_faults

    claim = get_claim(name)
    system = reference_system()
    for ex in draw_examples(claim, 40, seed=1, group=8):
        assert claim.valid(ex.faults), str(ex)
        check_faults([f.fault() for f in ex.faults], system)
        for cand in candidates(claim, ex):
            if claim.valid(cand.faults):
                check_faults([f.fault() for f in cand.faults], system)


def test_an_unknown_claim_is_a_config_error_naming_the_claims() -> None:
    from triplex.errors import ConfigError

    with pytest.raises(ConfigError, match=r"claim: expected one of fault-free, .*got 'nope'"):
        get_claim("nope")

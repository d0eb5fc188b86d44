"""Planning in time linear in the cases: each grid unit checked once per value, the cases built
when read, the first invalid case named as checking every case would name it, and the caps
(cases, run-steps, a run's memory) refused in one line before any case is built."""

from __future__ import annotations

import itertools
import pickle

import pytest

from triplex.campaign import plan as plan_mod
from triplex.campaign.estimate import batch_bytes
from triplex.campaign.plan import plan_from_text
from triplex.errors import ScenarioError

BASE = """\
name: scale
duration: 1.0
disturbance:
  - {{kind: harmonic, amplitude: 1000.0, omega: 135.72}}
faults:
  - {{plane: sensor, channel: 2, kind: bias, at: 0.5, size: 5.0e-5}}
  - {{plane: controller, channel: 1, kind: offset, at: 0.3, size: 30}}
sweep:
  seeds: {seeds}
  grid:
{grid}
"""

SIZES = [1e-5, 2e-5, 3e-5, 4e-5, 5e-5]
ATS = [0.1, 0.2, 0.3, 0.4]
LSB = [10, 20, 30]
AMPS = [0.0, 500.0]


def _text(grid: str, seeds: int = 1) -> str:
    return BASE.format(grid=grid, seeds=seeds)


def _grid(**paths: list[object]) -> str:
    return "\n".join(f"    {k.replace('__', '.')}: {v!r}" for k, v in paths.items())


def test_every_case_is_the_product_in_order_with_its_groups() -> None:
    grid = _grid(faults__0__size=SIZES, faults__0__at=ATS, faults__1__size=LSB, duration=[1.0, 2.0])
    plan = plan_from_text(_text(grid), "s.yaml")
    combos = list(itertools.product(SIZES, ATS, LSB, [1.0, 2.0]))
    assert len(plan.cases) == len(combos) == 120
    for c, (size, at, lsb, dur) in zip(plan.cases, combos, strict=True):
        assert c.faults[0]["size"] == size and c.faults[0]["at"] == at
        assert c.faults[1]["size"] == lsb and c.duration == dur
        assert [k for k, _ in c.values] == [
            "faults.0.size",
            "faults.0.at",
            "faults.1.size",
            "duration",
        ]
    # a group per duration (the rest are fault values), numbered by first case
    assert plan.groups == (tuple(range(0, 120, 2)), tuple(range(1, 120, 2)))
    assert [plan.cases[i].group for i in (0, 1, 2, 119)] == [0, 1, 0, 1]
    assert plan.cases[-1] == plan.cases[119] and plan.cases[5:7] == (plan.cases[5], plan.cases[6])
    with pytest.raises(IndexError):
        plan.cases[120]
    back = pickle.loads(pickle.dumps(plan))
    assert back.cases == plan.cases and back.groups == plan.groups


def test_a_disturbance_sweep_makes_groups_of_its_own() -> None:
    grid = _grid(disturbance__0__amplitude=AMPS, faults__0__size=SIZES)
    plan = plan_from_text(_text(grid), "s.yaml")
    assert plan.groups == (tuple(range(5)), tuple(range(5, 10)))
    assert plan.cases[7].disturbance.harmonics[0].amplitude == 500.0


@pytest.mark.parametrize(
    ("grid", "want"),
    [
        # a bad value of the first key: the first case holding it, every other key at its first
        (
            _grid(faults__0__size=[1e-5, 0.0], faults__0__at=ATS),
            "s.yaml:11: faults.0.size: case 4 (faults.0.size=0.0, faults.0.at=0.1): size expected "
            "a non-zero value (m)",
        ),
        # of the last key (the fastest)
        (
            _grid(faults__1__size=LSB, faults__0__at=[0.1, -0.1]),
            "s.yaml:12: case 1 (faults.1.size=10, faults.0.at=-0.1): faults.0.at: expected greater "
            "than or equal to 0, got -0.1",
        ),
        # two keys that are fine alone and not together: an onset after a shorter run
        (
            _grid(faults__0__at=[0.6, 0.2], duration=[1.0, 0.5]),
            "s.yaml:11: faults.0.at: case 1 (faults.0.at=0.6, duration=0.5): expected an onset "
            "before the end of the run (0.5 s), got 0.6",
        ),
        # units that fail at different cases: the earliest wins
        (
            _grid(faults__0__size=[1e-5, 2e-5, 0.0], faults__1__size=[10, 9999]),
            "s.yaml:12: case 1 (faults.0.size=1e-05, faults.1.size=9999): faults.1.size: "
            "expected less than or equal to 4095, got 9999",
        ),
    ],
)
def test_the_first_invalid_case_is_named_as_a_case_by_case_check_would(
    grid: str, want: str
) -> None:
    with pytest.raises(ScenarioError) as info:
        plan_from_text(_text(grid), "s.yaml")
    assert want in str(info.value), str(info.value)
    assert "\n" not in str(info.value)


def test_a_field_swept_over_a_swept_whole_fault_leaves_the_grid_values_alone() -> None:
    text = _text(
        "    faults.0:\n"
        "      - {plane: sensor, channel: 2, kind: drift, at: 0.5, rate: 0.1}\n"
        "    faults.0.rate: [1.0, 2.0]"
    )
    plan = plan_from_text(text, "s.yaml")
    assert [c.faults[0]["rate"] for c in plan.cases] == [1.0, 2.0]
    assert [c.label for c in plan.cases] == [
        "faults.0=sensor.2.drift(rate=0.1), faults.0.rate=1.0",
        "faults.0=sensor.2.drift(rate=0.1), faults.0.rate=2.0",
    ]


def _never_expand(*args: object, **kwargs: object) -> None:
    raise AssertionError("the cases were expanded before the cap was checked")


def test_more_cases_than_the_cap_are_refused_before_any_is_built(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    grid = _grid(faults__0__size=SIZES, faults__0__at=ATS)  # 20 cases
    monkeypatch.setattr(plan_mod, "MAX_CASES", 20)
    assert len(plan_from_text(_text(grid), "s.yaml").cases) == 20  # at the cap
    monkeypatch.setattr(plan_mod, "MAX_CASES", 19)
    monkeypatch.setattr(plan_mod, "_expand_cases", _never_expand)
    with pytest.raises(ScenarioError) as info:
        plan_from_text(_text(grid), "s.yaml")
    msg = str(info.value)
    assert msg.startswith(
        "s.yaml:8: sweep: 20 case(s) (5 x 4 grid values) x 1 seed(s) = 20 runs of 40,000 "
        "run-steps in all (about "
    )
    assert msg.endswith(
        "more than the 19 cases a campaign may have; split the grid over several campaigns"
    )


def test_the_real_cap_refuses_two_million_cases_at_once(monkeypatch: pytest.MonkeyPatch) -> None:
    assert plan_mod.MAX_CASES == 10**6
    ten = list(range(1, 11))
    grid = _grid(
        faults__1__size=ten,
        faults__1__at=[0.1 * k for k in ten],
        faults__0__at=[0.05 * k for k in ten],
        disturbance__0__amplitude=[10.0 * k for k in ten],
        disturbance__0__phase=[0.1 * k for k in ten],
        faults__0__size=[1e-5 * k for k in ten],
        duration=[1.0, 2.0],
    )
    monkeypatch.setattr(plan_mod, "_expand_cases", _never_expand)
    with pytest.raises(ScenarioError, match=r"^s\.yaml:8: sweep: 2,000,000 case\(s\) \(10 x 10 x"):
        plan_from_text(_text(grid), "s.yaml")


def test_more_run_steps_than_the_cap_are_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    text = _text(_grid(duration=[1.0, 2.0]), seeds=1000)  # 1000 x (2000 + 4000) run-steps
    monkeypatch.setattr(plan_mod, "MAX_RUN_STEPS", 6_000_000)
    assert plan_from_text(text, "s.yaml").runs == 2000  # at the cap
    monkeypatch.setattr(plan_mod, "MAX_RUN_STEPS", 5_999_999)
    with pytest.raises(ScenarioError) as info:
        plan_from_text(text, "s.yaml")
    assert str(info.value).startswith(
        "s.yaml:8: sweep: 2 case(s) (2 grid values) x 1,000 seed(s) = 2,000 runs of 6,000,000 "
        "run-steps in all (about 1.7 min on one core): more than the 5,999,999 run-steps"
    )


def test_a_run_that_alone_needs_more_than_a_worker_has_is_refused(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    text = _text(_grid(faults__0__size=SIZES)).replace("duration: 1.0", "duration: 3.0")
    need = batch_bytes(1, 6000)
    monkeypatch.setattr(plan_mod, "MEMORY_LIMIT", need)
    assert len(plan_from_text(text, "s.yaml").cases) == 5  # at the limit
    monkeypatch.setattr(plan_mod, "MEMORY_LIMIT", need - 1)
    with pytest.raises(ScenarioError) as info:
        plan_from_text(text, "s.yaml")
    assert str(info.value).startswith(
        "s.yaml:2: duration: a run of 6,000 steps (3 s at 2000 Hz) needs about "
    )


def test_the_schema_s_longest_run_at_the_highest_rate_is_refused_for_its_memory() -> None:
    text = _text(_grid(faults__0__size=SIZES)).replace(
        "duration: 1.0", "duration: 3600.0\nsample_rate: 20000.0"
    )
    with pytest.raises(ScenarioError, match=r"^s\.yaml:2: duration: a run of 72,000,000 steps"):
        plan_from_text(text, "s.yaml")


@pytest.mark.slow
def test_a_million_cases_are_planned() -> None:
    ten = list(range(1, 11))
    grid = _grid(
        faults__1__size=ten,
        faults__1__at=[0.05 * k for k in ten],
        faults__0__at=[0.05 * k for k in ten],
        disturbance__0__amplitude=[10.0 * k for k in ten],
        disturbance__0__phase=[0.1 * k for k in ten],
        faults__0__size=[1e-5 * k for k in ten],
    )
    plan = plan_from_text(_text(grid), "s.yaml")
    assert len(plan.cases) == 10**6 and len(plan.groups) == 100
    last = plan.cases[-1]
    assert last.faults[1]["size"] == 10 and last.faults[0]["size"] == 1e-4

"""Two channels lost: the last channel drives the actuator alone, and the metrics say so.

Issue 18, point 5. The servo lanes select among the command words that arrived
(:func:`~triplex.actuators.servovalve.select_arrived`), so with two channels killed, hung or
garbled the third flies the system; plane 1 is reported by the majority of the channels that
are up (the last one alone), and the system is fail-passive when a majority of the words that
arrive command zero (:mod:`triplex.system.recorders`).
"""

from __future__ import annotations

import numpy as np
import pytest

from faults import Fault
from triplex.system import reference_system, simulate
from triplex.system._recorder_kernels import record_frame


def _frame(up: list[bool], isolated_by: list[int], failsafe: list[bool], omitted: list[bool]):  # type: ignore[no-untyped-def]
    """One frame through the recorder's kernel: channels ``up``, sensor 1 isolated by the
    first ``isolated_by[0]`` channels that are up, each channel fail-passive or omitted; the
    plane 1 isolation of sensor 1 and whether the system went fail-passive."""
    b3 = np.zeros((1, 3), np.bool_)
    i3 = np.zeros((1, 3), np.int64)
    i1 = np.zeros(1, np.int64)
    f1 = np.zeros(1)
    iso = np.zeros((1, 3, 3), np.bool_)
    ups = [c for c in range(3) if up[c]]
    for c in ups[: isolated_by[0]]:
        iso[0, c, 0] = True
    iso_at = np.full((3, 1, 3), -1, np.int64)
    sys_fs = np.full(1, -1, np.int64)
    record_frame(
        0, 1, 0, 0.0, np.array([up]), np.zeros((1, 3, 3), np.bool_), iso, i3, b3, b3, i1, b3,
        np.ones((1, 3), np.bool_), i1, np.array([failsafe]), np.array([omitted]), f1, f1,
        np.full(1, np.inf), np.full((3, 1, 3), -1, np.int64), np.zeros((3, 1, 3), np.bool_),
        np.zeros((3, 1, 3), np.int64), np.full((3, 1, 3), np.inf), iso_at,
        np.full((3, 1), -1, np.int64), np.zeros((3, 1), np.int64), i1.copy(), i3.copy(),
        i3.copy(), np.full(1, -1, np.int64), np.full((1, 3), -1, np.int64), sys_fs,
        np.full((1, 3), -1, np.int64), i3.copy(), f1.copy(), f1.copy(), np.zeros((0, 1)),
        np.zeros((0, 1)), np.zeros((1, 3, 3), np.bool_), np.full((1, 3), -1, np.int64),
        i3.copy(), i1.copy(),
    )  # fmt: skip
    return bool(iso_at[0, 0, 0] == 0), bool(sys_fs[0] == 0)


@pytest.mark.parametrize(
    ("up", "by", "isolated"),
    [
        ([True] * 3, 2, True),  # two of three
        ([True] * 3, 1, False),
        ([False, True, True], 2, True),  # both of two
        ([False, True, True], 1, False),
        ([False, False, True], 1, True),  # the last channel's monitor is plane 1's
        ([False, False, True], 0, False),
    ],
)
def test_plane_1_is_the_majority_of_the_channels_up(
    up: list[bool], by: int, isolated: bool
) -> None:
    assert _frame(up, [by], [False] * 3, [False] * 3)[0] is isolated


@pytest.mark.parametrize(
    ("up", "failsafe", "omitted", "passive"),
    [
        ([True] * 3, [True, True, False], [False] * 3, True),  # the mid value of three is zero
        ([True] * 3, [True, False, False], [False] * 3, False),
        ([False, True, True], [False, True, True], [False] * 3, True),  # their mean is zero
        ([False, True, True], [False, True, False], [False] * 3, False),
        ([False, False, True], [False, False, True], [False] * 3, True),  # the last one's zero
        ([False, False, True], [False] * 3, [False] * 3, False),
        # a garbled channel is up, but its zero does not arrive: the other two decide
        ([True] * 3, [True, True, False], [True, False, False], False),
        ([True] * 3, [False, True, True], [True, False, False], True),
    ],
)
def test_fail_passive_is_a_majority_of_the_words_that_arrive(
    up: list[bool], failsafe: list[bool], omitted: list[bool], passive: bool
) -> None:
    assert _frame(up, [0], failsafe, omitted)[1] is passive


def test_two_channels_killed_apart_leave_the_third_operative() -> None:
    """Channels 1 and 2 killed 20 ms apart (a gap of the 0-50 ms class) at 1000 N: channel 3
    isolates both sensors and flies alone, in every plane, at the isolation of three (before:
    the mid value of two ``0x000`` words and channel 3's was zero, 13.6 dB, passive and no
    status)."""
    faults = [Fault("channel", 1, "kill", at=0.3), Fault("channel", 2, "kill", at=0.32)]
    m = simulate(reference_system(), faults, duration=1.4, seeds=[3]).run(0)
    assert m["isolation_db"] > 80.0 and m["isolation_db_recovered"] > 60.0, m
    assert np.isnan(m["system.failsafe_at"])
    for plane in ("sensor", "controller", "actuator"):
        assert (m[f"{plane}.1.isolated"], m[f"{plane}.2.isolated"]) == (1.0, 1.0), plane
        assert m[f"{plane}.3.isolated"] == 0.0, plane


def test_two_channels_killed_at_the_same_sample_go_fail_passive_and_say_so() -> None:
    """At the same sample the last channel's monitor sees two sensor words go at once and
    cannot tell which sensors went: it goes fail-passive (its own words, the last ones, command
    zero) and the system says so (``system.failsafe_at``, plane 1 ``FAILED``)."""
    faults = [Fault("channel", 1, "kill", at=0.3), Fault("channel", 2, "kill", at=0.3)]
    m = simulate(reference_system(), faults, duration=0.4, seeds=[3]).run(0)
    assert 0.3 <= m["system.failsafe_at"] <= 0.35 and m["sensor.status"] == 4.0, m

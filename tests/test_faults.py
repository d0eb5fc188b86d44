"""Fault specifications and their injection, per run of a batch."""

from __future__ import annotations

import numpy as np
import pytest

from faults import KINDS, Fault, FaultError, FaultInjector


def test_every_kind_of_every_plane_can_be_built() -> None:
    for plane, kinds in KINDS.items():
        for kind, specs in kinds.items():
            params = {}
            for name, spec in specs.items():
                value = 1.0 if spec.lo is None or spec.lo < 1 else spec.lo
                if spec.hi is not None:
                    value = min(value, spec.hi)
                params[name] = value
            f = Fault(plane, 2, kind, at=0.1, **params)
            assert f.label == f"{plane}.2.{kind}"


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"plane": "software", "channel": 1, "kind": "bias", "at": 0.0}, "plane expected one of"),
        ({"plane": "sensor", "channel": 0, "kind": "bias", "at": 0.0, "size": 1.0}, "1, 2 or 3"),
        ({"plane": "sensor", "channel": 1, "kind": "offset", "at": 0.0}, "kind expected one of"),
        ({"plane": "sensor", "channel": 1, "kind": "bias", "at": 0.0}, "size .* is required"),
        (
            {"plane": "sensor", "channel": 1, "kind": "bias", "at": 0.0, "size": 1, "x": 2},
            "unknown parameter",
        ),
        ({"plane": "sensor", "channel": 1, "kind": "bias", "at": -1.0, "size": 1}, "at expected"),
        (
            {"plane": "sensor", "channel": 1, "kind": "zero", "at": 1.0, "until": 0.5},
            "until expected > at",
        ),
        (
            {"plane": "controller", "channel": 1, "kind": "bitflip", "at": 0.0, "bit": 12},
            "bit expected <= 11",
        ),
        (
            {"plane": "controller", "channel": 1, "kind": "offset", "at": 0.0, "size": 1.5},
            "integer",
        ),
        (
            {"plane": "actuator", "channel": 1, "kind": "hardover", "at": 0.0, "polarity": 0},
            "non-zero",
        ),
        (
            {
                "plane": "sensor",
                "channel": 1,
                "kind": "intermittent",
                "at": 0.0,
                "size": 1e-4,
                "period": 0.0,
            },
            "period expected > 0",
        ),
        (
            {"plane": "sensor", "channel": 1, "kind": "bias", "at": 0.0, "size": float("nan")},
            "finite",
        ),
    ],
)
def test_bad_fault_specifications(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(FaultError, match=match):
        Fault(**kwargs)  # type: ignore[arg-type]


def test_faults_are_immutable() -> None:
    f = Fault("sensor", 1, "zero", at=0.0)
    with pytest.raises(AttributeError):
        f.at = np.asarray(1.0)  # type: ignore[misc]


def test_sensor_kinds_per_run() -> None:
    at = np.array([0.0, 1.0, 5.0])
    inj = FaultInjector(
        [
            Fault("sensor", 1, "bias", at=at, size=np.array([1.0, 2.0, 3.0])),
            Fault("sensor", 2, "drift", at=0.5, rate=2.0),
            Fault("sensor", 3, "stuck", at=1.0, until=2.0),
        ],
        batch=3,
    )
    x = np.full((3, 3), 10.0)
    out = inj.sensor(1.0, x)
    assert out[:, 0].tolist() == [11.0, 12.0, 10.0]  # run 3's bias starts at 5 s
    assert out[:, 1].tolist() == [11.0, 11.0, 11.0]  # 2 m/s for 0.5 s
    assert out[:, 2].tolist() == [10.0, 10.0, 10.0]  # stuck at the onset value
    out = inj.sensor(1.5, x + 5.0)
    assert out[:, 2].tolist() == [10.0, 10.0, 10.0]  # still the value at onset
    out = inj.sensor(2.0, x + 5.0)
    assert out[:, 2].tolist() == [15.0, 15.0, 15.0]  # until reached: healthy again


def test_zero_noise_and_intermittent() -> None:
    inj = FaultInjector(
        [
            Fault("sensor", 1, "zero", at=0.0),
            Fault("sensor", 2, "noise", at=0.0, std=0.5),
            Fault("sensor", 3, "intermittent", at=0.0, size=1.0, period=1.0, duty=0.25),
        ],
        batch=2,
    )
    noise = np.array([[9.0, 2.0, 9.0], [9.0, -4.0, 9.0]])
    out = inj.sensor(0.1, np.zeros((2, 3)) + 3.0, noise)
    assert out.tolist() == [[0.0, 4.0, 4.0], [0.0, 1.0, 4.0]]
    out = inj.sensor(0.5, np.zeros((2, 3)) + 3.0, noise)
    assert out[:, 2].tolist() == [3.0, 3.0]  # off for the rest of the period
    with pytest.raises(FaultError, match="standard normal"):
        inj.sensor(0.1, np.zeros((2, 3)))


def test_controller_kinds_on_words() -> None:
    inj = FaultInjector(
        [
            Fault("controller", 1, "offset", at=0.0, size=-100),
            Fault("controller", 2, "bitflip", at=0.0, bit=11),
            Fault("controller", 3, "stuck", at=0.0),
        ],
        batch=1,
    )
    w = inj.controller(0.0, np.array([[50, 0x123, 2000]]))
    assert w.tolist() == [[0, 0x923, 2000]]  # the offset saturates at 0
    w = inj.controller(0.1, np.array([[2000, 0x923, 2500]]))
    assert w.tolist() == [[1900, 0x123, 2000]]
    inj = FaultInjector([Fault("controller", 2, "omission", at=0.2)], batch=1)
    assert inj.controller(0.1, np.array([[7, 7, 7]])).tolist() == [[7, 7, 7]]
    assert inj.controller(0.2, np.array([[7, 7, 7]])).tolist() == [[7, 0, 7]]


def test_actuator_kinds() -> None:
    inj = FaultInjector(
        [
            Fault("actuator", 1, "hardover", at=0.0, polarity=-1),
            Fault("actuator", 2, "drift", at=1.0, rate=0.5),
            Fault("actuator", 3, "loss_of_supply", at=np.array([0.0, 9.0])),
        ],
        batch=2,
    )
    a = inj.actuator(2.0)
    assert a.hardover.tolist() == [[-1, 0, 0], [-1, 0, 0]]
    assert a.drift_rate.tolist() == [[0, 0.5, 0], [0, 0.5, 0]]
    assert a.loss_of_supply.tolist() == [[False, False, True], [False, False, False]]
    assert not a.loss_of_command.any()


def test_per_run_arrays_must_match_the_batch() -> None:
    with pytest.raises(FaultError, match=r"expected a scalar or shape \(4,\)"):
        FaultInjector([Fault("sensor", 1, "zero", at=np.zeros(3))], batch=4)

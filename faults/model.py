"""What a fault is: where it enters (plane, channel), what it does (kind and parameters) and when.

A :class:`Fault` is a specification, checked when it is built; it holds no state. Its time and
size may be scalars (every run of a batch alike) or arrays over runs, shape ``(B,)``: every fault
can differ per run. :class:`faults.inject.FaultInjector` turns a list of faults into arrays for one
batch, and the system applies each one inside the step where it belongs (the sensor reading, the
12-bit word a processor sends, the servo lane), never by editing results.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .errors import FaultError  # re-exported: faults.model.FaultError stays importable

__all__ = [
    "BURST_TOLERANCE",
    "FAULT_PLANES",
    "KINDS",
    "PLANES",
    "PROCESS_KINDS",
    "Fault",
    "FaultError",
    "ParamSpec",
]


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of a fault kind: its unit, its legal range and its default (None: required)."""

    unit: str
    lo: float | None = None
    hi: float | None = None
    default: float | None = None
    integer: bool = False
    nonzero: bool = False


PLANES = ("sensor", "controller", "actuator")
"""The three redundancy planes (each one has a monitor and isolates channels)."""

FAULT_PLANES = (*PLANES, "channel")
"""Where a fault can enter: a plane's port, or a whole channel (its process and its frames)."""

PROCESS_KINDS = ("kill", "hang")
"""Channel faults that act on a whole OS process (one per batch in the process engine)."""

#: Fault kinds per plane and their parameters (name -> ParamSpec).
KINDS: Mapping[str, Mapping[str, Mapping[str, ParamSpec]]] = {
    "sensor": {
        "bias": {"size": ParamSpec("m", nonzero=True)},
        "zero": {},
        "stuck": {},
        "drift": {"rate": ParamSpec("m/s", nonzero=True)},
        "noise": {"std": ParamSpec("m", lo=0.0)},
        "intermittent": {
            "size": ParamSpec("m", nonzero=True),
            "period": ParamSpec("s", lo=0.0),
            "duty": ParamSpec("1", lo=0.0, hi=1.0, default=0.5),
        },
        "asymmetric": {
            "to1": ParamSpec("LSB", lo=-4095, hi=4095, integer=True, default=0.0),
            "to2": ParamSpec("LSB", lo=-4095, hi=4095, integer=True, default=0.0),
            "to3": ParamSpec("LSB", lo=-4095, hi=4095, integer=True, default=0.0),
        },
    },
    "controller": {
        "offset": {"size": ParamSpec("LSB", integer=True, nonzero=True)},
        "stuck": {},
        "bitflip": {"bit": ParamSpec("bit", lo=0, hi=11, integer=True)},
        "omission": {},
        "compute": {"size": ParamSpec("design gain", lo=-0.5, hi=0.5, nonzero=True)},
    },
    "actuator": {
        "hardover": {"polarity": ParamSpec("+1/-1", lo=-1, hi=1, integer=True, nonzero=True)},
        "drift": {"rate": ParamSpec("mA/s", nonzero=True)},
        "loss_of_command": {},
        "open_coil": {},
        "loss_of_supply": {},
    },
    "channel": {
        "kill": {},
        "hang": {},
        "garble": {},
    },
}


def _check_value(
    name: str, value: Any, spec: ParamSpec, where: str, *, allow_inf: bool = False
) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise FaultError(f"{where}: {name} expected a number ({spec.unit}), got {value!r}") from e
    if a.ndim > 1:
        raise FaultError(f"{where}: {name} expected a scalar or an array over runs (B,)")
    if np.any(np.isnan(a)) or (not allow_inf and not np.all(np.isfinite(a))):
        raise FaultError(f"{where}: {name} expected finite values ({spec.unit})")
    if allow_inf and np.any(a == -np.inf):
        raise FaultError(f"{where}: {name} expected a time or +inf (never), got -inf")
    if spec.integer and not np.all(a == np.round(a)):
        raise FaultError(f"{where}: {name} expected an integer ({spec.unit}), got {value!r}")
    if spec.lo is not None and np.any(a < spec.lo):
        raise FaultError(f"{where}: {name} expected >= {spec.lo} ({spec.unit}), got {value!r}")
    if spec.hi is not None and np.any(a > spec.hi):
        raise FaultError(f"{where}: {name} expected <= {spec.hi} ({spec.unit}), got {value!r}")
    if spec.nonzero and np.any(a == 0):
        raise FaultError(f"{where}: {name} expected a non-zero value ({spec.unit})")
    if name == "period" and np.any(a <= 0):
        raise FaultError(f"{where}: period expected > 0 (s), got {value!r}")
    return a


BURST_TOLERANCE = 1e-9
"""Times within 1 ns are the same instant when bursts are placed (``at + n every`` lands on a
sample though ``n every`` is not exact in binary)."""


def _bursts(every: Any, width: Any, where: str, process_kind: str) -> tuple[Any, Any]:
    """``every`` and ``width`` checked: both None, or both > 0 with ``width < every``."""
    if every is None and width is None:
        return None, None
    if process_kind in PROCESS_KINDS:
        raise FaultError(f"{where}: every/width are not allowed: a {process_kind}ed process "
                         "stays down")  # fmt: skip
    if every is None or width is None:
        raise FaultError(f"{where}: bursts need both every and width (s)")
    e = _check_value("every", every, ParamSpec("s", lo=0.0, nonzero=True), where)
    w = _check_value("width", width, ParamSpec("s", lo=0.0, nonzero=True), where)
    if np.any(w >= e):
        raise FaultError(f"{where}: width expected < every (a burst shorter than its period)")
    return e, w


class Fault:
    """A fault in one plane of one channel.

    ``Fault(plane, channel, kind, at, until=None, **params)``.

    ``plane`` is ``sensor``, ``controller``, ``actuator`` or ``channel``; ``channel`` 1..3; ``kind``
    one of :data:`KINDS` for that plane; ``at`` the onset time (s) and ``until`` the end (s, None
    for permanent). ``at``, ``until`` and every parameter may be scalars or arrays over runs; an
    ``at`` of ``inf`` means the fault never happens in that run (one list of faults can then give
    every run of a batch its own fault).

    **Bursts** (any kind but ``kill`` and ``hang``): with ``every`` and ``width`` (s, both > 0,
    ``width < every``) the fault is present only in bursts of ``width`` starting at ``at``,
    ``at + every``, ``at + 2 every``, ... until ``until`` (None: for ever): a fault that comes
    back, each burst as short as one sample (``width`` up to one sample period is one sample
    at the sample times ``at + n every``; times are compared with a 1 ns tolerance, so a burst
    meant to start at a sample does). Within a burst the kind acts as it does permanently
    (a ``stuck`` value is the one frozen at the first burst's onset, a ``drift`` ramps from
    ``at``). :attr:`bursts` counts them.

    Sensor kinds (on the channel's displacement reading, before its 12-bit ADC): ``bias``
    (``size``, m), ``zero`` (reads 0), ``stuck`` (reads its value at onset), ``drift`` (``rate``,
    m/s, a ramp from onset), ``noise`` (``std``, m, added white noise), ``intermittent``
    (``size`` m, ``period`` s, ``duty`` 0..1: a bias present for the first ``duty`` of each
    period). Controller kinds (on the 12-bit gain words the processor sends): ``offset``
    (``size``, LSB), ``stuck`` (sends its word at onset), ``bitflip`` (``bit`` 0-11 inverted),
    ``omission`` (sends nothing; the receivers read 0x000), ``compute`` (``size``, in units of
    the design gains, -0.5..0.5: the identification's result corrupted inside the processor
    before its words are formed, every gain ``g`` becoming ``g + size |g_design|``; the words
    are then what the processor intends, so a read-back of its own output cannot see it).
    Sensor kind ``asymmetric`` (a
    Byzantine sensor interface: ``to1``, ``to2``, ``to3`` LSB added to the sensor word as channel
    1, 2, 3 receives it; each channel runs its own monitor, so they may disagree). Actuator kinds
    (on the servo lane):
    ``hardover`` (``polarity`` +1/-1: coil current at its limit), ``drift`` (``rate``, mA/s: a
    ramp added to the coil current), ``loss_of_command`` (the lane's amplifier input reads 0),
    ``open_coil`` (the coil carries no current), ``loss_of_supply`` (the lane's servovalve stage
    delivers no flow). Channel kinds (plane ``channel``: the channel's process and every frame
    it sends): ``kill`` (SIGKILL at ``at``; from then on it sends nothing), ``hang`` (stops
    answering at ``at``), ``garble`` (flips bits in its frames while active: they fail their
    CRC-32 and count as omissions for every receiver).

    >>> f = Fault("sensor", 2, "bias", at=1.0, size=2e-4)
    >>> f.plane, f.channel, f.kind, float(f.at), float(f.params["size"])
    ('sensor', 2, 'bias', 1.0, 0.0002)
    >>> Fault("sensor", 4, "bias", at=1.0, size=1e-4)
    Traceback (most recent call last):
    ...
    faults.errors.FaultError: Fault(sensor, channel 4, bias): channel expected 1, 2 or 3, got 4
    """

    __slots__ = ("at", "channel", "every", "kind", "params", "plane", "until", "width")

    plane: str
    channel: int
    kind: str
    at: np.ndarray
    until: np.ndarray | None
    every: np.ndarray | None
    width: np.ndarray | None
    params: Mapping[str, np.ndarray]

    def __init__(
        self,
        plane: str,
        channel: int,
        kind: str,
        at: Any,
        until: Any = None,
        *,
        every: Any = None,
        width: Any = None,
        **params: Any,
    ) -> None:
        where = f"Fault({plane}, channel {channel}, {kind})"
        if plane not in KINDS:
            raise FaultError(
                f"{where}: plane expected one of {', '.join(FAULT_PLANES)}, got {plane!r}"
            )
        kinds = KINDS[plane]
        if kind not in kinds:
            raise FaultError(
                f"{where}: kind expected one of {', '.join(kinds)} for plane {plane}, got {kind!r}"
            )
        if isinstance(channel, bool) or not isinstance(channel, int | np.integer):
            raise FaultError(f"{where}: channel expected 1, 2 or 3, got {channel!r}")
        if int(channel) not in (1, 2, 3):
            raise FaultError(f"{where}: channel expected 1, 2 or 3, got {channel}")
        specs = kinds[kind]
        unknown = sorted(set(params) - set(specs))
        if unknown:
            known = ", ".join(specs) or "none"
            raise FaultError(
                f"{where}: unknown parameter(s) {', '.join(unknown)}; {kind} takes: {known}"
            )
        checked: dict[str, np.ndarray] = {}
        for name, spec in specs.items():
            if name not in params:
                if spec.default is None:
                    raise FaultError(f"{where}: parameter {name} ({spec.unit}) is required")
                checked[name] = np.asarray(spec.default, dtype=np.float64)
            else:
                checked[name] = _check_value(name, params[name], spec, where)
        at_a = _check_value("at", at, ParamSpec("s", lo=0.0), where, allow_inf=True)
        until_a = None
        if until is not None:
            until_a = _check_value("until", until, ParamSpec("s", lo=0.0), where, allow_inf=True)
            # A run whose fault never happens (at = inf) needs no end.
            if np.any((until_a <= at_a) & np.isfinite(at_a)):
                raise FaultError(f"{where}: until expected > at")
            if kind in PROCESS_KINDS and plane == "channel":
                raise FaultError(f"{where}: until is not allowed: a {kind}ed process stays down")
        every_a, width_a = _bursts(every, width, where, kind if plane == "channel" else "")
        object.__setattr__(self, "plane", plane)
        object.__setattr__(self, "channel", int(channel))
        object.__setattr__(self, "kind", kind)
        object.__setattr__(self, "at", at_a)
        object.__setattr__(self, "until", until_a)
        object.__setattr__(self, "every", every_a)
        object.__setattr__(self, "width", width_a)
        object.__setattr__(self, "params", dict(checked))

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"Fault is immutable; cannot set {name}")

    def __repr__(self) -> str:
        def fmt(a: np.ndarray) -> str:
            return repr(float(a)) if a.ndim == 0 else f"array(shape={a.shape})"

        parts = [repr(self.plane), str(self.channel), repr(self.kind), f"at={fmt(self.at)}"]
        if self.until is not None:
            parts.append(f"until={fmt(self.until)}")
        if self.every is not None and self.width is not None:
            parts += [f"every={fmt(self.every)}", f"width={fmt(self.width)}"]
        parts += [f"{k}={fmt(v)}" for k, v in self.params.items()]
        return f"Fault({', '.join(parts)})"

    @property
    def bursts(self) -> np.ndarray | None:
        """The number of bursts (``inf`` with no ``until``; None: not a burst fault), per run
        if the times are arrays."""
        if self.every is None:
            return None
        until = np.inf if self.until is None else self.until
        span = np.asarray(until - self.at, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            n = np.ceil((span - BURST_TOLERANCE) / self.every)
        return np.asarray(np.where(np.isfinite(self.at), n, 0.0))

    @property
    def label(self) -> str:
        """A short name, e.g. ``sensor.2.bias``, as a campaign table names it."""
        return f"{self.plane}.{self.channel}.{self.kind}"

"""The fault injector's compiled ports (:mod:`faults._inject_kernels`) against the numpy logic
they replaced, bit for bit, on random fault sets: every kind of every plane, bursts, stuck
faults, onsets at infinity, per-run times and sizes, the channel subsets ``(c,)`` of the
process engine."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numba
import numpy as np
import pytest

from faults import KINDS, Fault, FaultError, FaultInjector
from faults import _inject_kernels as k
from faults.inject import CompiledFault
from faults.model import BURST_TOLERANCE

DT = 5e-4


# -- the numpy logic of the injector before it was compiled (the reference) -----------------


def _active(f: CompiledFault, t: float) -> np.ndarray:
    on = (t >= f.at) & (t < f.until)
    if f.every is not None and f.width is not None and on.any():
        with np.errstate(invalid="ignore"):
            since = np.where(on, t - f.at, 0.0)
            n = np.floor(since / f.every + BURST_TOLERANCE)
            on &= since - n * f.every < f.width - BURST_TOLERANCE
    return np.asarray(on, dtype=np.bool_)


class Reference:
    """The per-fault numpy loop, on the compiled injector's own fault arrays (so that
    ``schedule`` moves both)."""

    def __init__(self, faults: Sequence[CompiledFault], batch: int) -> None:
        self.faults, self.batch = tuple(faults), batch
        self._held: dict[int, np.ndarray] = {}
        self._caught = np.zeros((len(self.faults), batch), dtype=np.bool_)

    def _hold(self, i: int, active: np.ndarray, current: np.ndarray) -> np.ndarray:
        held = self._held.get(i)
        if held is None or held.shape != current.shape:
            held = np.zeros_like(current, dtype=np.float64)
        a = active.reshape(active.shape + (1,) * (current.ndim - 1))
        first = a & ~self._caught[i].reshape(a.shape)
        held = np.where(first, current, held)
        self._held[i] = held
        self._caught[i] |= active
        return np.asarray(held, dtype=np.float64)

    def _ports(self, plane: str, channels: Sequence[int], kinds: Sequence[str] | None = None
               ) -> list[tuple[int, CompiledFault, int]]:  # fmt: skip
        return [
            (i, f, list(channels).index(f.channel))
            for i, f in enumerate(self.faults)
            if f.plane == plane and f.channel in channels and (kinds is None or f.kind in kinds)
        ]

    def sensor(self, t: float, readings: np.ndarray, noise: np.ndarray | None,
               channels: Sequence[int]) -> np.ndarray:  # fmt: skip
        x = np.array(readings, dtype=np.float64, copy=True)
        for i, f, c in self._ports("sensor", channels):
            if f.kind == "asymmetric":
                continue
            a = _active(f, t)
            p = f.params
            if f.kind == "bias":
                x[:, c] = np.where(a, x[:, c] + p["size"], x[:, c])
            elif f.kind == "zero":
                x[:, c] = np.where(a, 0.0, x[:, c])
            elif f.kind == "stuck":
                x[:, c] = np.where(a, self._hold(i, a, x[:, c]), x[:, c])
            elif f.kind == "drift":
                since = np.where(a, t - f.at, 0.0)
                x[:, c] = np.where(a, x[:, c] + p["rate"] * since, x[:, c])
            elif f.kind == "noise":
                if noise is None:
                    raise FaultError(f"{f.label}: the noise kind needs standard normal draws")
                x[:, c] = np.where(a, x[:, c] + p["std"] * noise[:, c], x[:, c])
            elif f.kind == "intermittent":
                with np.errstate(invalid="ignore"):
                    since = np.where(a, t - f.at, 0.0)
                    phase = np.mod(since, p["period"]) / p["period"]
                on = a & (phase < p["duty"])
                x[:, c] = np.where(on, x[:, c] + p["size"], x[:, c])
        return x

    def asymmetric(self, t: float, words: np.ndarray, bits: int, channels: Sequence[int]
                   ) -> np.ndarray:  # fmt: skip
        w = np.array(words, dtype=np.int64, copy=True)
        top = 2**bits - 1
        for _, f, c in self._ports("sensor", channels, ("asymmetric",)):
            a = _active(f, t)[:, None]
            off = np.stack([f.params[f"to{j}"] for j in (1, 2, 3)], axis=1).astype(np.int64)
            w[:, c, :] = np.where(a, np.clip(w[:, c, :] + off, 0, top), w[:, c, :])
        return w

    def controller(self, t: float, words: np.ndarray, bits: int, channels: Sequence[int]
                   ) -> np.ndarray:  # fmt: skip
        w = np.array(words, dtype=np.int64, copy=True)
        top = 2**bits - 1
        extra = (1,) * (w.ndim - 2)
        for i, f, c in self._ports("controller", channels):
            active = _active(f, t)
            a = active.reshape(active.shape + extra)
            col = w[..., c]
            if f.kind == "offset":
                size = f.params["size"].astype(np.int64).reshape(a.shape)
                w[..., c] = np.where(a, np.clip(col + size, 0, top), col)
            elif f.kind == "stuck":
                held = self._hold(i, active, col.astype(np.float64)).astype(np.int64)
                w[..., c] = np.where(a, held, col)
            elif f.kind == "bitflip":
                mask = np.left_shift(1, f.params["bit"].astype(np.int64)).reshape(a.shape)
                w[..., c] = np.where(a, np.bitwise_xor(col, mask), col)
            elif f.kind == "omission":
                w[..., c] = np.where(a, 0, col)
        return w

    def compute(self, t: float, gains: np.ndarray, design: np.ndarray,
                channels: Sequence[int]) -> np.ndarray:  # fmt: skip
        g = np.array(gains, dtype=np.float64, copy=True)
        ref = np.abs(np.asarray(design, dtype=np.float64))[None, :, :]
        for _, f, c in self._ports("controller", channels, ("compute",)):
            a = _active(f, t)[:, None, None]
            size = f.params["size"][:, None, None]
            g[..., c] = np.where(a, g[..., c] + size * ref, g[..., c])
        return g

    def mask(self, port: str, t: float, channels: Sequence[int]) -> np.ndarray:
        out = np.zeros((self.batch, len(channels)), dtype=np.bool_)
        plane, kinds = {"omitting": ("controller", ("omission",)), "garbled": ("channel", (
            "garble",)), "silent": ("channel", ("kill", "hang"))}[port]  # fmt: skip
        for _, f, c in self._ports(plane, channels, kinds):
            out[:, c] |= (t >= f.at) if port == "silent" else _active(f, t)
        return out

    def actuator(self, t: float) -> list[np.ndarray]:
        b = self.batch
        hardover, drift = np.zeros((b, 3), dtype=np.int64), np.zeros((b, 3))
        flags = {n: np.zeros((b, 3), dtype=np.bool_)
                 for n in ("loss_of_command", "open_coil", "loss_of_supply")}  # fmt: skip
        for f in self.faults:
            if f.plane != "actuator":
                continue
            a, c = _active(f, t), f.channel
            if f.kind == "hardover":
                pol = f.params["polarity"].astype(np.int64)
                hardover[:, c] = np.where(a, pol, hardover[:, c])
            elif f.kind == "drift":
                drift[:, c] = np.where(a, drift[:, c] + f.params["rate"], drift[:, c])
            else:
                flags[f.kind][:, c] |= a
        return [hardover, drift, *flags.values()]


# -- random fault sets ----------------------------------------------------------------------


def _value(spec: Any, rng: np.random.Generator, b: int) -> np.ndarray | float:
    lo = -4095.0 if spec.lo is None else spec.lo
    hi = 4095.0 if spec.hi is None else spec.hi
    if spec.unit in ("m", "m/s"):
        lo, hi = (max(lo, -2e-4), min(hi, 2e-4))
    if spec.unit == "s":
        lo, hi = 2e-3, 0.05
    if spec.unit == "mA/s":
        lo, hi = -3.0, 3.0
    v = rng.uniform(lo, hi, b)
    if spec.integer:
        v = np.round(v)
    if spec.nonzero:
        v = np.where(v == 0, hi, v)
    return v if rng.random() < 0.5 else float(v[0])


def random_fault(rng: np.random.Generator, b: int, plane: str, kind: str) -> Fault:
    """A fault of ``kind`` with random (often per-run) onsets, some at infinity, an end or
    not, bursts or not, and random parameters."""
    params = {n: _value(s, rng, b) for n, s in KINDS[plane][kind].items()}
    at = rng.choice([0.0, rng.uniform(0, 0.05), DT * rng.integers(0, 100)], b)
    at = np.where(rng.random(b) < 0.2, np.inf, at)
    kw: dict[str, Any] = {}
    process = kind in ("kill", "hang")
    if not process and rng.random() < 0.5:
        kw["until"] = at + rng.choice([DT, 0.01, rng.uniform(1e-3, 0.04)], b)
    if not process and rng.random() < 0.5:
        every = rng.choice([DT, 2 * DT, 0.005, rng.uniform(2e-3, 0.01)])
        kw["every"] = every
        kw["width"] = rng.choice([min(DT, every / 2), every / 2, every - 2e-9])
    if process:
        at = float(at[0])  # one onset per batch (the process engine)
    return Fault(plane, int(rng.integers(1, 4)), kind, at=at, **kw, **params)


def random_faults(rng: np.random.Generator, b: int, n: int) -> list[Fault]:
    kinds = [(p, kd) for p, ks in KINDS.items() for kd in ks]
    return [random_fault(rng, b, *kinds[int(rng.integers(len(kinds)))]) for _ in range(n)]


def every_kind(rng: np.random.Generator, b: int) -> list[Fault]:
    return [random_fault(rng, b, p, kd) for p, ks in KINDS.items() for kd in ks]


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and a.tobytes() == b.tobytes()


def _run(faults: list[Fault], b: int, channels: Sequence[int], rng: np.random.Generator,
         steps: int = 160, schedule: bool = False) -> None:  # fmt: skip
    """Every port of the compiled injector against the reference, frame after frame."""
    inj = FaultInjector(faults, b)
    ref = Reference(inj.faults, b)
    m = len(channels)
    design = rng.normal(size=(2, 2))
    for s in range(steps):
        t = s * DT if s % 7 else float(rng.uniform(0, 0.08))
        if schedule and s == steps // 2 and inj.faults:
            i = int(rng.integers(len(inj.faults)))
            f = inj.faults[i]
            until = None if f.kind in ("kill", "hang") else t + 0.01
            inj.schedule(i, t, until)
        x = rng.normal(scale=1e-3, size=(b, m))
        x[rng.random((b, m)) < 0.05] = 0.0
        z = rng.normal(size=(b, m))
        assert _same(inj.sensor(t, x, z, channels), ref.sensor(t, x, z, channels))
        w = rng.integers(0, 4096, size=(b, m, 3))
        assert _same(inj.asymmetric(t, w, channels=channels), ref.asymmetric(t, w, 12, channels))
        gw = rng.integers(0, 4096, size=(b, 4, m))
        assert _same(inj.controller(t, gw, channels=channels), ref.controller(t, gw, 12, channels))
        g = rng.normal(size=(b, 2, 2, m))
        assert _same(inj.compute(t, g, design, channels), ref.compute(t, g, design, channels))
        for port in ("omitting", "silent", "garbled"):
            assert _same(getattr(inj, port)(t, channels), ref.mask(port, t, channels)), port
        if tuple(channels) == (0, 1, 2):
            got = inj.actuator(t)
            for a, e in zip(got, ref.actuator(t), strict=True):
                assert _same(a, e)
        for i, f in enumerate(inj.faults):
            assert _same(f.active(t), _active(f, t))
            if i in ref._held:  # what the stuck faults froze at
                held = inj.held[i] if f.plane == "sensor" else inj.held_words[i]
                assert _same(held, ref._held[i].reshape(held.shape))


@pytest.mark.parametrize("seed", range(6))
def test_every_kind_in_the_three_stacked_channels(seed: int) -> None:
    rng = np.random.default_rng(seed)
    _run(every_kind(rng, 7), 7, (0, 1, 2), rng)


@pytest.mark.parametrize("seed", range(6))
def test_random_fault_sets_several_of_a_kind_in_one_channel(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    faults = random_faults(rng, 5, 14)
    faults = [f if rng.random() < 0.5 else _in_channel(f, 2) for f in faults]
    _run(faults, 5, (0, 1, 2), rng, schedule=True)


def _in_channel(f: Fault, ch: int) -> Fault:
    kw: dict[str, Any] = {"until": f.until, "every": f.every, "width": f.width}
    return Fault(f.plane, ch, f.kind, at=f.at, **kw, **f.params)


@pytest.mark.parametrize("c", [0, 1, 2])
def test_one_channel_as_the_process_engine_calls_it(c: int) -> None:
    rng = np.random.default_rng(200 + c)
    _run(every_kind(rng, 4) + random_faults(rng, 4, 8), 4, (c,), rng)


def test_channels_in_another_order_and_one_run() -> None:
    rng = np.random.default_rng(300)
    _run(every_kind(rng, 1), 1, (2, 0, 1), rng)


def test_a_run_gives_the_same_bits_alone_or_in_a_batch() -> None:
    rng = np.random.default_rng(400)
    faults = every_kind(rng, 6)
    batch = FaultInjector(faults, 6)
    x, z = rng.normal(size=(50, 6, 3)), rng.normal(size=(50, 6, 3))
    gw = rng.integers(0, 4096, size=(50, 6, 3, 3))
    outs = [(batch.sensor(s * DT, x[s], z[s]), batch.controller(s * DT, gw[s])) for s in range(50)]
    for r in range(6):
        alone = FaultInjector([_row(f, r) for f in faults], 1)
        for s in range(50):
            assert _same(
                alone.sensor(s * DT, x[s, r : r + 1], z[s, r : r + 1]), outs[s][0][r : r + 1]
            )
            assert _same(alone.controller(s * DT, gw[s, r : r + 1]), outs[s][1][r : r + 1])


def _row(f: Fault, r: int) -> Fault:
    def pick(a: np.ndarray | None) -> Any:
        return None if a is None else (a if a.ndim == 0 else a[r])

    params = {n: pick(v) for n, v in f.params.items()}
    return Fault(f.plane, f.channel, f.kind, at=pick(f.at), until=pick(f.until),
                 every=pick(f.every), width=pick(f.width), **params)  # fmt: skip


def test_the_table_rows_are_the_compiled_faults_arrays() -> None:
    inj = FaultInjector([Fault("sensor", 2, "intermittent", at=[0.1, np.inf], size=1e-4,
                               period=0.02, every=0.05, width=0.01),
                         Fault("actuator", 3, "hardover", at=0.2, polarity=-1)], 2)  # fmt: skip
    f, g = inj.faults
    assert f.at.base is inj.at and g.until.base is inj.until and f.every.base is inj.every  # type: ignore[union-attr]
    assert f.params["duty"].base is inj.params and g.every is None and g.width is None
    assert inj.kind.tolist() == [k.SENSOR_INTERMITTENT, k.ACTUATOR_HARDOVER]
    assert inj.channel.tolist() == [1, 2] and inj.burst.tolist() == [True, False]
    assert inj.params[0, :, 1].tolist() == [1e-4, 0.02, 0.5]
    inj.schedule(1, 0.05)
    assert inj.at[1].tolist() == [0.05, 0.05]
    assert inj.actuator(0.05).hardover[:, 2].tolist() == [-1, -1]
    assert inj.actuator(0.0499).hardover[:, 2].tolist() == [0, 0]


def test_the_kind_codes_are_the_catalogue_in_order() -> None:
    names = [f"{p}_{kd}".upper() for p, ks in KINDS.items() for kd in ks]
    assert [getattr(k, n) for n in names] == list(range(len(names)))
    assert list(k.KIND_CODE.values()) == list(range(len(names)))
    assert k.N_PARAMS == 3


def test_a_missing_noise_draw_raises_after_the_faults_before_it() -> None:
    """As the loop did: the faults before the noise fault have acted (a stuck sensor froze)."""
    faults = [Fault("sensor", 1, "stuck", at=0.0), Fault("sensor", 2, "noise", at=1.0, std=1.0)]
    inj = FaultInjector(faults, 2)
    with pytest.raises(FaultError, match=r"^sensor.2.noise: the noise kind needs standard normal"):
        inj.sensor(0.0, np.full((2, 3), 4.0))
    assert inj.caught[0].all() and inj.held[0].tolist() == [4.0, 4.0]
    assert inj.sensor(0.1, np.ones((2, 1)), channels=(0,)).tolist() == [[4.0], [4.0]]
    inj.reset()
    assert not inj.caught.any() and not inj.held.any()
    assert inj.sensor(0.1, np.ones((2, 1)), channels=(0,)).tolist() == [[1.0], [1.0]]


def test_a_changed_word_shape_forgets_the_stuck_words() -> None:
    inj = FaultInjector([Fault("controller", 1, "stuck", at=0.0)], 1)
    ref = Reference(inj.faults, 1)
    for shape in [(1, 2, 3), (1, 2, 3), (1, 3), (1, 3), (1, 2, 3)]:
        w = np.arange(int(np.prod(shape))).reshape(shape) + 7 * len(shape)
        assert _same(inj.controller(0.0, w), ref.controller(0.0, w, 12, (0, 1, 2)))


def test_bad_port_input_is_refused() -> None:
    faults = [Fault("sensor", 3, "zero", at=0.0), Fault("controller", 3, "stuck", at=0.0),
              Fault("controller", 3, "compute", at=0.0, size=0.1)]  # fmt: skip
    inj = FaultInjector(faults, 2)
    with pytest.raises(FaultError, match=r"^readings has shape \(2, 2\); expected \(2, \.\.\.\)"):
        inj.sensor(0.0, np.zeros((2, 2)))
    with pytest.raises(FaultError, match=r"^readings has shape \(2,\); expected \(2, m\)"):
        inj.sensor(0.0, np.zeros(2))
    with pytest.raises(FaultError, match=r"^noise has shape \(3, 3\)"):
        inj.sensor(0.0, np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(FaultError, match=r"^words has shape \(2, 4, 2\)"):
        inj.controller(0.0, np.zeros((2, 4, 2), dtype=np.int64))
    with pytest.raises(FaultError, match=r"^design has shape \(3, 2\); expected \(2, 2\)"):
        inj.compute(0.0, np.zeros((2, 2, 2, 3)), np.ones((3, 2)))
    # no fault of the port on the channels given: the input comes back as it is
    assert inj.sensor(0.0, np.ones(5), channels=(0, 1)).tolist() == [1.0] * 5


def _signatures() -> dict[str, int]:
    return {n: len(f.signatures) for n, f in vars(k).items()
            if isinstance(f, numba.core.registry.CPUDispatcher)}  # fmt: skip


def test_the_ports_compile_nothing_after_the_injector_is_built() -> None:
    """Building an injector loads every step the ports call (a channel process must not
    compile in a frame), whatever the inputs' layout: non-contiguous, read-only, integer
    times, other dtypes."""
    rng = np.random.default_rng(500)
    inj = FaultInjector(every_kind(rng, 3), 3)
    before = _signatures()
    ro = np.ones((3, 3))
    ro.flags.writeable = False
    inj.sensor(1, np.ones((3, 6))[:, ::2], ro)
    inj.sensor(np.float64(0.01), np.ones((3, 1), dtype=np.float32), ro[:, 1:2], channels=(1,))
    inj.asymmetric(1, np.ones((3, 3, 3), dtype=np.int32), bits=np.int64(12))
    inj.controller(0.02, np.ones((3, 3), dtype=np.uint16))
    inj.controller(0.02, np.ones((3, 2, 3, 3), dtype=np.int64)[:, :, ::-1])
    inj.compute(0, np.ones((3, 2, 2, 3), dtype=np.float32), np.ones((2, 2)))
    for port in (inj.omitting, inj.silent, inj.garbled):
        port(0.03, channels=[2])
    inj.actuator(0)
    inj.faults[0].active(0)
    assert _signatures() == before


def test_the_boundaries_of_a_burst_and_of_a_duty_cycle() -> None:
    """A burst ends ``BURST_TOLERANCE`` before ``at + n every + width`` (the end itself is out);
    an intermittent bias is off from ``duty`` of its period on (the end itself is out)."""
    f = Fault("sensor", 1, "bias", at=0.0, every=1.0, width=0.5, size=1.0)
    inj = FaultInjector([f, Fault("sensor", 2, "intermittent", at=0.0, size=1.0, period=1.0,
                                  duty=0.25)], 1)  # fmt: skip
    end = 0.5 - BURST_TOLERANCE
    x = np.zeros((1, 3))
    assert inj.sensor(end, x)[0, 0] == 0.0
    assert inj.sensor(np.nextafter(end, 0.0), x)[0, 0] == 1.0
    assert inj.sensor(1.0 - BURST_TOLERANCE, x)[0, 0] == 1.0  # the next burst, 1 ns early
    assert inj.sensor(0.25, x)[0, 1] == 0.0
    assert inj.sensor(np.nextafter(0.25, 0.0), x)[0, 1] == 1.0

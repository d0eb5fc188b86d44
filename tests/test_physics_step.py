"""The compiled steps of the physics (issue 20: one implementation per part).

:meth:`Physics.actuate` is one compiled ``actuate_step`` (the DACs, the select of the words that
arrived, the servovalve, the lane event count, the plant's substeps) and :meth:`Physics.sense`
one ``sense_step`` (``y = C x``). They are checked bit for bit against the composition they
replaced (the DAC's decode, :meth:`TriplexServovalve.step`, the numpy event counter, the
row-ordered products; kept here as the reference), for every run of a batch, a run alone, the
serial and the parallel driver; refused inputs change nothing; and no kernel of these steps is
compiled in a frame once the parts are built.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

import triplex._health_kernels
import triplex.system._node_kernels
import triplex.system._physics_kernels
from faults import REFERENCE_SIZES, Fault, FaultInjector
from triplex._arrays import row_matmul
from triplex.actuators.servovalve import LaneFaults, ServovalveOutput
from triplex.errors import ConfigError, DimensionError
from triplex.health import HealthConfig, PairEventLocator
from triplex.loop.closed_loop import Disturbance
from triplex.loop.config import OMEGA_B
from triplex.system import reference_system, simulate
from triplex.system.node import VotingNode
from triplex.system.physics import Physics, PhysicsReport

DT = 5e-4
N_FRAMES = 500


def _faults() -> list[Fault]:
    """A lane whose command comes and goes in one-sample bursts (its events isolate it), a
    drift and a hardover later, an open coil in the runs that have it."""
    return [
        Fault("actuator", 2, "loss_of_command", at=0.02, until=0.06, every=0.004, width=DT),
        Fault("actuator", 3, "drift", at=0.08, **REFERENCE_SIZES[("actuator", "drift")]),
        Fault("actuator", 1, "hardover", at=0.16, polarity=-1),
        Fault("actuator", 1, "open_coil", at=0.2),
    ]


def _inputs(b: int) -> tuple[np.ndarray, np.ndarray]:
    """Command words (T, B, 3) of a 21.6 Hz command with per-run amplitudes, and the words
    missing (T, B, 3): bursts of one, two and three at a time."""
    rng = np.random.default_rng(21)
    t = np.arange(N_FRAMES) * DT
    amp = 150.0 + 100.0 * np.arange(b) % 400
    words = 2048 + np.round(amp[None, :, None] * np.sin(OMEGA_B * t)[:, None, None])
    words = words + rng.integers(-2, 3, size=(N_FRAMES, b, 3))
    miss = (
        rng.random((N_FRAMES, b, 3))
        < np.where((np.arange(N_FRAMES) % 60) < 5, 0.5, 0.01)[:, None, None]
    )
    return words.astype(np.int64), miss


class _Counter:
    """The numpy event counter the compiled step replaced (:meth:`EventCounter.update`)."""

    def __init__(self, config: HealthConfig, batch: int) -> None:
        self.config, self.window = config, config.window_steps(DT)
        self.count = np.zeros((batch, 3), dtype=np.int64)
        self.since = np.full((batch, 3), np.iinfo(np.int64).max // 2, dtype=np.int64)
        self.previous = np.zeros((batch, 3), dtype=np.bool_)
        self.tripped = np.zeros((batch, 3), dtype=np.bool_)

    def update(self, f: np.ndarray, ok: np.ndarray) -> np.ndarray:
        self.since += 1
        event = f & ~self.previous & ok
        chained = self.since <= self.window
        self.count = np.where(event, np.where(chained, self.count + 1, 1), self.count)
        self.since = np.where(event, 0, self.since)
        trip = event & (self.count >= self.config.events)
        self.count = np.where(trip, 0, self.count)
        self.previous = f.copy()
        self.tripped |= trip
        return trip


class _Reference:
    """The composition :meth:`Physics.actuate` was before it was compiled (verbatim, but for
    the currents of a lane shut down by the monitor in a run with no event trip in the same
    frame: the numpy version zeroed them when *any* run of the batch tripped, so a run's
    output depended on the others; the compiled step keeps them per run, as a run alone did)."""

    def __init__(self, ph: Physics) -> None:
        self.ph = ph
        self.x = np.zeros_like(ph.x)
        self.state = ph._servo.initial_state(ph.batch)
        self.events = _Counter(ph.system.health, ph.batch)
        self.flag = np.zeros(ph.batch, dtype=np.bool_)

    def sense(self) -> np.ndarray:
        return row_matmul(self.x, self.ph._c)

    def actuate(self, k: int, words: np.ndarray, missing: np.ndarray) -> ServovalveOutput:
        ph = self.ph
        lane = ph._injector.actuator(float(ph.t[k]))
        faults = LaneFaults(lane.hardover, lane.drift_rate, lane.loss_of_command | missing,
                            lane.open_coil, lane.loss_of_supply, ph.batch)  # fmt: skip
        self.state, out = ph._servo.step(self.state, ph._dac.decode(words), faults, ~missing)
        trip = self.events.update(out.miscompare, out.active)
        if trip.any():
            st = self.state
            active = out.active & ~trip
            self.state = st._replace(
                active=active, shut_down_at=np.where(trip, st.k - 1, out.shut_down_at),
                q=np.where(active, st.q, 0.0),
                miscompare_count=np.where(trip, 0, st.miscompare_count),
            )  # fmt: skip
            row = trip.any(axis=1)[:, None]
            out = out._replace(
                active=active, shut_down_at=self.state.shut_down_at,
                status=3 - active.sum(axis=1).astype(np.int64),
                current=np.where(row & ~active, 0.0, out.current),
            )  # fmt: skip
        self.flag = out.miscompare.any(axis=1)
        x = self.x
        for j in range(ph.substeps):
            x[:, 4] = out.y_substeps[:, j]
            x = row_matmul(x, ph._phi) + ph._fd[ph._which, k, j][:, None] * ph._gam
        self.x = x
        return out


def _same(a: object, b: object) -> bool:
    x, y = np.asarray(a), np.asarray(b)
    if x.dtype.kind == "f":
        return x.shape == y.shape and np.array_equal(x.view(np.uint64), y.view(np.uint64))
    return np.array_equal(x, y)


def _physics(seeds: list[int], faults: list[Fault] | None = None) -> Physics:
    dists = [Disturbance.sine(1000.0, OMEGA_B), Disturbance.sine(400.0, 2 * OMEGA_B)]
    which = np.arange(len(seeds)) % 2
    inj = FaultInjector(_faults() if faults is None else faults, len(seeds))
    return Physics(reference_system(), seeds, dists, inj, N_FRAMES, which)


def test_the_physics_steps_are_the_servovalve_counter_and_plant_they_replaced() -> None:
    b = 5
    ph = _physics(list(range(b)))
    ref = _Reference(ph)
    words, miss = _inputs(b)
    trips = 0
    for k in range(N_FRAMES):
        rep = ph.sense(k)
        y = ref.sense()
        for f, col in (("delta", 0), ("f_t", 2), ("f_meas", 3)):
            assert _same(getattr(rep, f), y[:, col]), (f, k)
        assert _same(rep.servo_flag, ref.flag), k
        out = ph.actuate(k, words[k], miss[k])
        want = ref.actuate(k, words[k], miss[k])
        for f in out._fields:
            assert _same(getattr(out, f), getattr(want, f)), (f, k)
        assert _same(ph.x, ref.x), k
        for f in ("y", "q", "q_model", "drift", "active", "miscompare_count", "shut_down_at"):
            assert _same(getattr(ph.servo_state, f), getattr(ref.state, f)), (f, k)
        assert ph.servo_state.k == ref.state.k
        trips += int(ref.events.tripped.sum())
    assert trips > 0 and (ref.state.shut_down_at >= 0).sum() >= b  # events and shutdowns met


def test_a_run_alone_is_its_row_in_a_batch_serial_or_in_parallel() -> None:
    from triplex.system._physics_kernels import PARALLEL_ROWS

    b = PARALLEL_ROWS + 9
    batch = _physics(list(range(b)))
    assert batch._actuate_kernel is triplex.system._physics_kernels.actuate_par
    picks = [0, 3, 70, b - 1]
    alone = [_physics([i]) for i in picks]
    for a, i in zip(alone, picks, strict=True):  # each run its own disturbance, as in the batch
        a._which[:] = batch._which[i]
    words, miss = _inputs(b)
    for k in range(200):
        rb: PhysicsReport = batch.sense(k)
        ob = batch.actuate(k, words[k], miss[k])
        for a, i in zip(alone, picks, strict=True):
            ra = a.sense(k)
            oa = a.actuate(k, words[k, i : i + 1], miss[k, i : i + 1])
            for f in ("delta", "f_t", "f_meas", "servo_flag", "noise"):
                assert _same(getattr(rb, f)[i], getattr(ra, f)[0]), (f, k, i)
            for f in ob._fields:
                assert _same(getattr(ob, f)[i], getattr(oa, f)[0]), (f, k, i)


def test_a_refused_frame_changes_nothing_and_says_why() -> None:
    ph = _physics([1, 2])
    words = np.full((2, 3), 2048, dtype=np.int64)
    none = np.zeros((2, 3), dtype=np.bool_)
    ph.sense(0)
    ph.actuate(0, words, none)
    before = [np.copy(a) for a in ph.servo_state[:-1]] + [ph.x.copy()]
    bad = words.copy()
    bad[1, 2] = 4096
    with pytest.raises(ConfigError, match=r"words: expected integers in 0\.\.4095"):
        ph.actuate(1, bad, none)
    with pytest.raises(DimensionError, match=r"arrived: expected shape \(2, 3\), got \(2, 1\)"):
        ph.actuate(1, words, np.zeros((2, 1), dtype=np.bool_))
    with pytest.raises(DimensionError, match=r"commands: expected shape \(2, 3\)"):
        ph.actuate(1, words[:1], none[:1])
    after = [*ph.servo_state[:-1], ph.x]
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))
    assert ph.servo_state.k == 1
    # inputs of other dtypes and layouts take the checked path: the same frame
    ref = _physics([1, 2])
    ref.sense(0), ref.actuate(0, words, none)
    f = np.asfortranarray
    out, want = ph.actuate(1, f(words.astype(float)), f(none)), ref.actuate(1, words, none)
    assert all(_same(getattr(out, n), getattr(want, n)) for n in out._fields)


def test_no_kernel_of_these_steps_is_compiled_in_a_frame() -> None:
    """Built parts have loaded their compiled steps (a channel process must not compile or
    load one in its first frame): no specialisation is added by frames, serial or parallel."""
    modules = [triplex._health_kernels, triplex.system._node_kernels,
               triplex.system._physics_kernels]  # fmt: skip
    system = reference_system()
    for batch in (1, 200):
        _physics(list(range(batch)))
        VotingNode(system, batch, 2 * len(system.loop.controller.harmonics))
        PairEventLocator(system.health, DT, batch)

    def signatures() -> dict[str, int]:
        return {
            f"{m.__name__}.{n}": len(f.signatures)
            for m in modules
            for n, f in vars(m).items()
            if isinstance(f, numba.core.registry.CPUDispatcher)
        }

    before = signatures()
    faults = [Fault(p, 1 + i % 3, k, at=0.01, **REFERENCE_SIZES[(p, k)])
              for i, (p, k) in enumerate(REFERENCE_SIZES)]  # fmt: skip
    for batch in (1, 200):
        simulate(system, faults, duration=0.02, seeds=range(batch))
    assert signatures() == before

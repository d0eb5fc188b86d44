"""``triplex.simulate``: the batched engine (or the process engine) plus the recorders.

A :class:`Simulation` checks its arguments, builds the parts of :mod:`triplex.system` (the
channels, the voting node, the physics) for a batch of runs and advances them one frame per
:meth:`~Simulation.step` with the chosen engine (:mod:`triplex.system.engines`), feeding the
recorders (:mod:`triplex.system.recorders`, and any of the caller's own). :func:`simulate` runs
one to its end and returns what the recorders measured.

>>> from triplex.system.config import reference_system
>>> with Simulation(reference_system(), duration=0.01, seeds=[1, 2]) as sim:
...     frame = sim.step()
...     sim.k, frame.up.shape, sim.done
(1, (2, 3), False)
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from faults import Fault, FaultError, FaultInjector
from triplex._arrays import FloatArray, check_positive
from triplex.errors import ConfigError, ScenarioError, TriplexError
from triplex.loop.closed_loop import Disturbance, Harmonic, Manoeuvre
from triplex.loop.config import OMEGA_B
from triplex.rare.signature import SignatureTilt
from triplex.rare.tilt import Tilt
from triplex.system.compiled import CompiledFrame, compiled_frame_applies
from triplex.system.config import SystemConfig
from triplex.system.engines import ENGINES, BatchedChannels, ChannelBank, step_frame
from triplex.system.invariants import InvariantRecorder
from triplex.system.node import VotingNode
from triplex.system.physics import Physics, Seed
from triplex.system.processes import ChannelProcess, ProcessChannels, default_deadline
from triplex.system.recorders import Frame, MetricsRecorder, Recorder, TraceRecorder, fault_labels

__all__ = [
    "PROGRESS_EVERY",
    "Simulation",
    "SimulationError",
    "SimulationResult",
    "check_faults",
    "simulate",
]

PROGRESS_EVERY = 50
"""Frames between two calls of :func:`simulate`'s ``progress`` (and one after the last frame):
25 ms of simulated time at the paper's 2 kHz, a few milliseconds of wall time for a batch of
hundreds of runs, so a progress bar moves smoothly while a call costs nothing measurable."""


class SimulationError(TriplexError, RuntimeError):
    """A :class:`Simulation` was asked for what it cannot do now (a step past its last frame,
    a result before its last frame, anything after :meth:`Simulation.close`)."""


@dataclass(frozen=True)
class SimulationResult:
    """What :func:`simulate` returns.

    ``metrics`` maps each metric name to an array over runs ``(B,)`` (see :func:`simulate`);
    ``traces`` holds time traces ``(R, T)`` when asked for (``t`` is ``(T,)``), else is empty;
    ``trace_runs`` the ``R`` runs (indices into ``seeds``) they belong to: every run for
    ``traces=True``, or those listed;
    ``seeds`` and ``faults`` are what was simulated, ``labels`` the faults' metric names;
    ``engine`` the engine that ran it and ``processes`` (process engine) what became of each
    channel's OS process (:class:`~triplex.system.processes.ChannelProcess`: pid, exit code);
    ``timing`` the wall time (s) of ``setup`` (building the parts, spawning the processes),
    ``frames`` (the frame loop) and ``metrics``.
    """

    metrics: dict[str, FloatArray]
    seeds: tuple[Seed, ...]
    faults: tuple[Fault, ...]
    labels: tuple[str, ...]
    duration: float
    traces: dict[str, FloatArray] = field(default_factory=dict)
    trace_runs: tuple[int, ...] = ()
    engine: str = "batched"
    processes: tuple[ChannelProcess, ...] = ()
    timing: dict[str, float] = field(default_factory=dict)

    def run(self, i: int) -> dict[str, float]:
        """The metrics of run ``i`` as plain floats."""
        return {k: float(v[i]) for k, v in self.metrics.items()}


def _trace_runs(traces: Any, batch: int) -> tuple[bool, list[int] | None]:
    """``traces``: True (every run: ``(True, None)``), False (none: ``(False, None)``), or run
    indices (0-based, each once) whose traces alone are kept."""
    if isinstance(traces, bool | np.bool_):
        return bool(traces), None
    if isinstance(traces, str | bytes) or not isinstance(traces, Sequence | range | np.ndarray):
        raise ConfigError(
            f"traces: expected True, False or a list of run indices 0..{batch - 1}, got {traces!r}"
        )
    out = []
    for i, r in enumerate(traces):
        if isinstance(r, bool | np.bool_) or not isinstance(r, int | np.integer):
            raise ConfigError(f"traces[{i}]: expected a run index (an integer), got {r!r}")
        if not 0 <= int(r) < batch:
            raise ConfigError(f"traces[{i}]: expected a run index in 0..{batch - 1}, got {r}")
        out.append(int(r))
    if len(set(out)) != len(out):
        raise ConfigError("traces: each run index at most once")
    return True, out


def _check_seeds(seeds: Any) -> tuple[Seed, ...]:
    """Seeds: a non-empty sequence of integers >= 0 or ``numpy.random.SeedSequence`` objects
    (one run each)."""
    if isinstance(seeds, str | bytes) or not isinstance(seeds, Sequence | range | np.ndarray):
        raise ConfigError(
            "seeds: expected a sequence of integers >= 0 or numpy.random.SeedSequence (one run "
            f"each), got {seeds!r}"
        )
    out: list[Seed] = []
    for i, s in enumerate(seeds):
        if isinstance(s, np.random.SeedSequence):
            out.append(s)
            continue
        if isinstance(s, bool) or not isinstance(s, int | np.integer) or int(s) < 0:
            raise ConfigError(
                f"seeds[{i}]: expected an integer >= 0 or a numpy.random.SeedSequence, got {s!r}"
            )
        out.append(int(s))
    if not out:
        raise ConfigError("seeds: expected at least one seed")
    return tuple(out)


def check_faults(faults: Any, system: SystemConfig) -> tuple[Fault, ...]:
    """Faults: a sequence of :class:`faults.Fault` that fit this system's words (a bit flip
    within ``gain_bits``, an offset within the word's range); raises :class:`FaultError`."""
    if isinstance(faults, Fault) or not isinstance(faults, Sequence):
        raise FaultError(f"faults: expected a list of Fault, got {type(faults).__name__}")
    top = 2**system.gain_bits - 1
    for i, f in enumerate(faults):
        if not isinstance(f, Fault):
            raise FaultError(f"faults[{i}]: expected a Fault, got {type(f).__name__}")
        if (
            f.plane == "controller"
            and f.kind == "bitflip"
            and np.any(f.params["bit"] >= system.gain_bits)
        ):
            raise FaultError(
                f"faults[{i}] ({f.label}): bit expected 0..{system.gain_bits - 1} for "
                f"{system.gain_bits}-bit gain words"
            )
        if (
            f.plane == "controller"
            and f.kind == "offset"
            and np.any(np.abs(f.params["size"]) > top)
        ):
            raise FaultError(
                f"faults[{i}] ({f.label}): size expected within +/-{top} LSB for "
                f"{system.gain_bits}-bit gain words"
            )
    return tuple(faults)


def _disturbance(disturbance: Any) -> Disturbance:
    if disturbance is None:
        return Disturbance.sine(1000.0, OMEGA_B)
    if isinstance(disturbance, Disturbance):
        return disturbance
    if isinstance(disturbance, Harmonic | Manoeuvre):
        disturbance = [disturbance]
    if isinstance(disturbance, str | bytes | Mapping) or not isinstance(disturbance, Sequence):
        raise ScenarioError(
            "disturbance: expected a list of Harmonic and at most one Manoeuvre (or None for "
            f"the paper's 1000 sin(135.72 t) N), got {type(disturbance).__name__}"
        )
    harmonics: list[Harmonic] = []
    manoeuvre: Manoeuvre | None = None
    for i, d in enumerate(disturbance):
        if isinstance(d, Harmonic):
            harmonics.append(d)
        elif isinstance(d, Manoeuvre):
            if manoeuvre is not None:
                raise ScenarioError(f"disturbance[{i}]: at most one Manoeuvre")
            manoeuvre = d
        else:
            raise ScenarioError(
                f"disturbance[{i}]: expected Harmonic or Manoeuvre, got {type(d).__name__}"
            )
    return Disturbance(harmonics=tuple(harmonics), manoeuvre=manoeuvre)


def _per_run(
    disturbances: Sequence[Any], disturbance: Any, batch: int
) -> tuple[tuple[Disturbance, ...], np.ndarray]:
    """The distinct disturbances of ``disturbances`` (one per run) and each run's index."""
    if disturbance is not None:
        raise ConfigError("disturbances: give disturbance (one for every run) or disturbances "
                          "(one per run), not both")  # fmt: skip
    if isinstance(disturbances, str | bytes | Mapping) or not isinstance(disturbances, Sequence):
        raise ScenarioError(
            f"disturbances: expected one disturbance per run, got {type(disturbances).__name__}"
        )
    if len(disturbances) != batch:
        raise ScenarioError(
            f"disturbances: expected one per run ({batch}), got {len(disturbances)}"
        )
    uniq: list[Disturbance] = []
    which = np.empty(batch, dtype=np.int64)
    for i, d in enumerate(disturbances):
        try:
            dd = _disturbance(d)
        except ScenarioError as e:
            raise ScenarioError(f"disturbances[{i}]: {e}") from None
        if dd not in uniq:
            uniq.append(dd)
        which[i] = uniq.index(dd)
    return tuple(uniq), which


class Simulation:
    """A batch of the triplex system, advanced frame by frame; :func:`simulate` documents the
    arguments and the metrics.

    ``recorders`` are the caller's own (anything with ``record(frame)``), fed every frame after
    the built-in ones. Use as a context manager (or call :meth:`close`): the process engine's
    channel processes end there.
    """

    def __init__(
        self,
        system: SystemConfig,
        faults: Sequence[Fault] = (),
        duration: float = 3.0,
        seeds: Sequence[Seed] = (0,),
        disturbance: Any = None,
        traces: bool | Sequence[int] = False,
        *,
        engine: str = "batched",
        deadline: float | None = None,
        recorders: Sequence[Recorder] = (),
        disturbances: Sequence[Any] | None = None,
        compiled: bool | None = None,
        tilt: Tilt | SignatureTilt | None = None,
    ) -> None:
        if not isinstance(system, SystemConfig):
            raise ConfigError("system: expected a SystemConfig (see triplex.reference_system())")
        if engine not in ENGINES:
            raise ConfigError(f"engine: expected one of {', '.join(ENGINES)}, got {engine!r}")
        self.duration = check_positive(duration, "duration")
        self.seeds = _check_seeds(seeds)
        self.deadline = (
            default_deadline(len(self.seeds))
            if deadline is None
            else check_positive(deadline, "deadline")
        )
        self.faults = check_faults(faults, system)
        for i, r in enumerate(recorders):
            if not callable(getattr(r, "record", None)):
                raise ConfigError(f"recorders[{i}]: expected an object with record(frame)")
        self.system = system
        self.engine = engine
        batch = len(self.seeds)
        self.batch = batch
        injector = FaultInjector(self.faults, batch)
        self.injector = injector
        """The batch's :class:`faults.FaultInjector` (:meth:`~faults.FaultInjector.schedule`
        moves a fault's onset while the run goes on, batched engine)."""
        self.disturbance = _disturbance(disturbance)
        # each run its own disturbance (``disturbances``, one per seed): the distinct ones and
        # each run's index among them
        self._dists: tuple[Disturbance, ...] = (self.disturbance,)
        self._which: np.ndarray | None = None
        if disturbances is not None:
            self._dists, self._which = _per_run(disturbances, disturbance, len(self.seeds))
            self.disturbance = self._dists[0]
        self.dt = system.loop.controller.dt
        self.n_steps = round(self.duration / self.dt)
        if self.n_steps < 2:
            raise ConfigError(f"duration: expected at least 2 controller periods, got {duration}")

        t0 = time.perf_counter()
        if tilt is not None and not isinstance(tilt, Tilt | SignatureTilt):
            raise ConfigError(
                f"tilt: expected a triplex.rare.Tilt, a SignatureTilt or None, got {tilt!r}"
            )
        if isinstance(tilt, SignatureTilt) and tilt.steps != self.n_steps:
            raise ConfigError(
                f"tilt: a SignatureTilt of runs of {tilt.steps} frames, the run has {self.n_steps}"
            )
        self.tilt = tilt
        """The importance-sampling tilt of the sensors' noise (:mod:`triplex.rare`), or None."""
        self.physics = Physics(
            system, self.seeds, self._dists, injector, self.n_steps, self._which, tilt=tilt
        )
        self.node = VotingNode(system, batch, 2 * len(system.loop.controller.harmonics))
        self._metrics = MetricsRecorder(
            system, injector.faults, self.physics.t, self._dists, self._which
        )
        keep, runs = _trace_runs(traces, batch)
        self._trace = TraceRecorder(batch, self.n_steps, runs) if keep else None
        builtin: list[Recorder] = [self._metrics]
        if self._trace is not None:
            builtin.append(self._trace)
        self._recorders = (*builtin, *recorders)
        self._bank: ChannelBank
        if engine == "processes":
            self._bank = ProcessChannels(system, batch, self.faults, deadline=self.deadline)
        else:
            self._bank = BatchedChannels(system, batch, injector)
        self.k = 0
        if compiled is not None and not isinstance(compiled, bool | np.bool_):
            raise ConfigError(f"compiled: expected True, False or None, got {compiled!r}")
        applies = compiled_frame_applies(self._bank, self._recorders)
        if compiled and not applies:
            raise ConfigError(
                "compiled: the compiled frame needs the batched engine, the metrics alone or "
                "with an InvariantRecorder (no traces, no recorders of your own) and no "
                "asymmetric fault"
            )
        self.compiled = applies if compiled is None else bool(compiled)
        """:meth:`run` advances the frames in blocks with the compiled frame
        (:mod:`triplex.system.compiled`; the same bits as :meth:`step` frame by frame)."""
        self._frame: CompiledFrame | None = None
        if self.compiled:  # its kernel loaded now (setup), its arrays gathered at run()
            assert isinstance(self._bank, BatchedChannels)
            self._compiled_frame().load()
        self._processes: tuple[ChannelProcess, ...] | None = None
        self.timing = {"setup": time.perf_counter() - t0, "frames": 0.0, "metrics": 0.0}

    @property
    def done(self) -> bool:
        """Every frame has been run."""
        return self.k >= self.n_steps

    @property
    def t(self) -> float:
        """Time (s) of the next frame."""
        return self.k * self.dt

    def _check_open(self) -> None:
        if self._processes is not None:
            raise SimulationError("the simulation is closed")

    def step(self) -> Frame:
        """Run the next frame and return its reports (:class:`~triplex.system.recorders.Frame`)."""
        self._check_open()
        if self.done:
            raise SimulationError(f"all {self.n_steps} frames have been run")
        t0 = time.perf_counter()
        try:
            frame = step_frame(self.k, self.physics, self._bank, self.node, self._recorders)
        except BaseException:
            self.close()
            raise
        self.k += 1
        self.timing["frames"] += time.perf_counter() - t0
        return frame

    def run(self, progress: Callable[[int], object] | None = None) -> None:
        """Run the remaining frames; ``progress`` (see :func:`simulate`) is called with the
        frames run so far every :data:`PROGRESS_EVERY` frames and after the last one."""
        while not self.done:
            if self.compiled:  # to the next progress call, or as far as the noise block goes
                every = self.n_steps if progress is None else PROGRESS_EVERY
                self._run_block(min(self.n_steps, (self.k // every + 1) * every))
            else:
                self.step()
            if progress is not None and (self.k % PROGRESS_EVERY == 0 or self.done):
                progress(self.k)

    def _compiled_frame(self) -> CompiledFrame:
        """The compiled frame of these parts (and the invariants' recorder, if it is one)."""
        assert isinstance(self._bank, BatchedChannels)
        inv = self._recorders[1] if len(self._recorders) == 2 else None
        assert inv is None or isinstance(inv, InvariantRecorder)
        return CompiledFrame(self.physics, self._bank, self.node, self._metrics, inv)

    def _run_block(self, k1: int) -> None:
        """Frames ``k`` to ``k1 - 1`` (or to the end of the noise streams' block) in one call of
        the compiled frame."""
        self._check_open()
        t0 = time.perf_counter()
        try:
            if self._frame is None:
                self._frame = self._compiled_frame()
            self.k = self._frame.run(self.k, k1)
        except BaseException:
            self.close()
            raise
        self.timing["frames"] += time.perf_counter() - t0

    def close(self) -> tuple[ChannelProcess, ...]:
        """Stop the channels (the process engine's processes end); what became of them."""
        if self._processes is None:
            if self._frame is not None:
                self._frame.close()
            self._processes = self._bank.close()
        return self._processes

    def __enter__(self) -> Simulation:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def result(self) -> SimulationResult:
        """The metrics (and traces) once every frame has been run."""
        if not self.done:
            raise SimulationError(
                f"result: {self.n_steps - self.k} of {self.n_steps} frames are still to run "
                "(call run())"
            )
        processes = self.close()
        t0 = time.perf_counter()
        values = self._metrics.metrics(self.duration)
        if self.tilt is not None:  # each run's likelihood ratio, from its own draws again
            values["log_weight"] = self.tilt.run_log_weights(self.seeds, self.n_steps)
        self.timing["metrics"] = time.perf_counter() - t0
        tr: dict[str, FloatArray] = {}
        if self._trace is not None:
            t = self.physics.t
            m_r = self.system.loop.plant.m_r
            if self._which is None:
                f_d = self.disturbance.force(t, m_r)
            else:  # each traced run's own
                f_d = np.stack([self._dists[int(self._which[r])].force(t, m_r)
                                for r in self._trace.runs])  # fmt: skip
            tr = self._trace.traces(t, f_d)
        return SimulationResult(
            metrics=values,
            seeds=self.seeds,
            faults=self.faults,
            labels=tuple(fault_labels(self.faults)),
            duration=self.duration,
            traces=tr,
            trace_runs=() if self._trace is None else tuple(int(r) for r in self._trace.runs),
            engine=self.engine,
            processes=processes,
            timing=dict(self.timing),
        )


def simulate(
    system: SystemConfig,
    faults: Sequence[Fault] = (),
    duration: float = 3.0,
    seeds: Sequence[Seed] = (0,),
    disturbance: Any = None,
    traces: bool | Sequence[int] = False,
    *,
    engine: str = "batched",
    deadline: float | None = None,
    progress: Callable[[int], None] | None = None,
    disturbances: Sequence[Any] | None = None,
    compiled: bool | None = None,
    tilt: Tilt | SignatureTilt | None = None,
) -> SimulationResult:
    """Run a batch of the triplex system, one run per seed, and measure what faults did.

    ``seeds`` gives each run its noise: an integer (``numpy.random.SeedSequence(seed)``) or the
    run's own :class:`numpy.random.SeedSequence` (a campaign's ``SeedSequence(entropy,
    spawn_key=(case, run))``); ``faults`` is a list of :class:`faults.Fault` (times and sizes
    may be arrays over runs);
    ``disturbance`` a list of :class:`~triplex.loop.closed_loop.Harmonic` and at most one
    :class:`~triplex.loop.closed_loop.Manoeuvre` (default: the paper's ``1000 sin(135.72 t)`` N);
    or ``disturbances``, one such disturbance per run (each run's force and isolation figures
    its own; a run gives the same bits alone or in a batch of other disturbances).
    ``traces`` is ``False`` (none), ``True`` (every run) or the indices of the runs whose time
    traces to keep (``SimulationResult.trace_runs``): the memory of a large batch then grows
    with the runs asked for, not with the batch.

    ``engine`` is ``"batched"`` (the three channels stacked in this process, the default) or
    ``"processes"`` (three OS processes, one channel each, exchanging framed bytes; ``deadline``
    (s) is how long a reply may take before it is an omission, by default
    :func:`~triplex.system.processes.default_deadline`): the same bits either way
    (:mod:`triplex.system.engines`). Faults of plane ``channel`` (``kill``, ``hang``, ``garble``)
    act on a whole channel; in the batched engine they are emulated at the ports.

    Metrics (arrays over runs), per plane ``p`` and channel ``c`` (1-3):

    - ``p.c.detected_at`` (s, NaN if never): first sample at which the plane's monitor flagged
      channel ``c`` (sensor: exactly the two pairs containing it alarmed, in the monitors of a
      majority of the channels that are up, the last one's alone,
      :mod:`triplex.system.recorders`; controller: a
      miscompare of one of its gain words, ``L_c``; actuator: the lane monitor's miscompare);
    - ``p.c.isolated`` (0/1) and ``p.c.isolated_at`` (s, NaN): latched isolation / shutdown;
    - ``p.c.false_alarms``: times the plane flagged channel ``c`` while no fault of that plane
      and channel had begun;
    - ``p.status`` (final status code of the plane:
      :class:`~triplex.sensors.monitor.SensorStatus`,
      :class:`~triplex.processors.voting.VoterStatus` (the worst over the gain words),
      :class:`~triplex.actuators.servovalve.ServoStatus`) and ``p.failed_at`` (s, NaN): when the
      plane declared it could no longer vouch for its output;
    - ``isolation_db``: ``20 log10(|F_d| / |F_t|)`` at the excitation's frequency (the
      disturbance harmonic nearest ``omega_b``: a rotor off its nominal speed is measured at its
      own speed) over the whole periods in the last 0.5 s, fitted with a quadratic trend (a
      manoeuvre's load ramping through the window does not leak into it; ``F_t`` after the
      300 Hz measurement filter, whose gain is divided out);
    - ``isolation_db_recovered``: the same fit over ``[t2 + 0.75, t2 + 1.0]`` s, ``t2`` the
      latest ``p.c.isolated_at`` over every plane and channel: whether the isolation is back
      1 s after the last unit was isolated (NaN if nothing was isolated, or if ``t2 + 1.0``
      is past the end of the run);
    - for each fault ``f`` (named ``plane.channel.kind``, then ``#2``, ``#3`` for repeats of the
      same name): ``f.isolation_db_before`` over whole periods in the 0.25 s before its onset
      (NaN for an onset before 0.3 s), ``f.isolation_db_after`` from 0.3 s after its onset
      to the next fault's onset (or the end); ``f.peak_force_n``, the peak ``|F_t|`` (raw) in
      the 0.3 s after onset; ``f.detection_delay`` (s): ``p.c.detected_at - at`` (NaN if never
      detected or detected before ``at``); isolation figures are NaN for a fault that never
      happens in a run, and all of them are NaN if the disturbance has no harmonic;
    - ``system.failsafe_at`` (s, NaN): when the system went fail-passive (a majority of the
      command words that arrive command zero force: two of three, so the servo lanes' mid value
      is zero, both of two, so their mean is, or the last one) because those channels' monitors
      could no longer vouch for ``Delta``: a second sensor fault detected but not located, or
      all three pairs alarming for ``failsafe_after`` (two sensors failing at once; one pair
      alone alarming leaves the mid value vouched for);
    - per channel ``c``: ``channel.c.failsafe_at`` (s, NaN) when it went fail-passive,
      ``channel.c.down_at`` (s, NaN) when it stopped sending (``kill``, ``hang``),
      ``channel.c.omitted_frames`` the frames in which a word of it was omitted (down or
      garbled), ``channel.c.sensor_status`` its own monitor's final status (-1 if down);
    - plane 1's minority views: ``sensor.c.isolated_by`` (channels that isolated sensor ``c``),
      ``sensor.worst_status``, ``sensor.disagreement_at`` (s, NaN: when the channels' monitors
      first disagreed on which sensors are isolated);
    - ``peak_force_n``: peak ``|F_t|`` after the first fault's onset (NaN without faults);
      ``peak_displacement_m``: peak ``|Delta|`` over the run.

    A batch of runs gives, run for run, exactly the numbers of the same seeds run alone.

    ``tilt`` (a :class:`triplex.rare.Tilt` of width 3, or a
    :class:`triplex.rare.SignatureTilt` of the run's frames): importance sampling. Each run's three
    sensor-noise draws are drawn from its component of the tilt's mixture instead of the
    standard normal (the fault noise never), and the metric ``log_weight`` is each run's exact
    ``log p / q`` of those draws (:func:`triplex.rare.run_log_weights`): a weighted mean of an
    event over the runs estimates its probability without the tilt
    (:func:`triplex.rare.weighted_estimate`). A tilted run cannot be restarted.

    ``progress``, if given, is called with the number of frames run so far after every
    :data:`PROGRESS_EVERY` frames and after the last one (a campaign's progress bar within a
    batch); it only observes: the results are the same bits with or without it.
    """
    with Simulation(
        system, faults, duration, seeds, disturbance, traces, engine=engine, deadline=deadline,
        disturbances=disturbances, compiled=compiled, tilt=tilt,
    ) as sim:  # fmt: skip
        sim.run(progress)
        return sim.result()

"""One contract suite over every public streaming part (river's ``river/checks/common.py``).

Each part is described once by a small adapter (:class:`Part`): how to build it for a batch of
``B`` runs, a valid batch of inputs for one step (named as the part's arguments), how to step it
and how to read its results (a dict of arrays). The same checks then run over every part:

- bad inputs, each on every input argument: an empty batch (B = 0), NaN, +-infinity, a finite
  but huge value (1e300), complex, bool, non-integer (where integers are expected), wrong shapes
  (1-D, 3-D, a wrong channel count, a wrong batch size) and dtypes (object, strings). Each part
  either refuses with a named :class:`~triplex.errors.TriplexError` subclass whose message names
  the argument, or handles the case as its docstring documents (the adapter says which, and
  what "handles" means is checked); a refused step leaves the part as it was (the next valid
  steps give the bits of a part that never saw the bad input);
- a refused first step does not fix the batch size of a part sized by its first step;
- a part that refuses huge values takes its documented limit (1e100, or 1e100 standard
  deviations of a detector's noise) with finite results and refuses one ulp beyond it;
- ``reset()`` equals fresh: the same outputs afterwards, bit for bit;
- one run equals its row of a batch (each row of a B = 5 batch alone, bit for bit);
- state survives pickling: pickled mid-stream and continued, the same bits as the original.

Bit-for-bit is legitimate here: the parts' arithmetic runs in the project's own kernels, row by
row, or in elementwise numpy; the identifier's fit is one ``(2, p) @ (p, p)`` product per run
and an ``einsum`` over its window, the same calls whatever ``B`` (what the campaign's "the same
bits with any batch size" already rests on).

Budget: 242 cases, 10-40 s on the shared 2-core machine (load 2-11).
"""

from __future__ import annotations

import pickle
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import pytest

from triplex._arrays import MAX_MAGNITUDE
from triplex.actuators.servovalve import TriplexServovalve
from triplex.errors import ConfigError, DimensionError, NonFiniteError, TriplexError
from triplex.health import EventCounter, HealthConfig
from triplex.loop.config import OMEGA_B, ControllerConfig
from triplex.loop.control import DiscreteController, controller_step
from triplex.loop.identification import IdentificationConfig, OnlineIdentifier
from triplex.processors.voting import MajorityVoter
from triplex.quantizer import Quantizer
from triplex.sensors.glrt import GLRDetector, VarianceGLRDetector
from triplex.sensors.kalman import KalmanFilter
from triplex.sensors.monitor import SensorMonitor

Inputs = dict[str, np.ndarray]
Outputs = dict[str, np.ndarray]


class Runner:
    """A part built for one batch: ``step(inputs) -> outputs`` and ``reset()``."""

    def step(self, inputs: Inputs) -> Outputs:
        raise NotImplementedError

    def reset(self) -> None:
        raise NotImplementedError

    def unpickled(self) -> Runner:
        """A copy of this runner whose part (or state) went through pickle and back."""
        raise NotImplementedError


def _fields(result: Any) -> Outputs:
    """Every array of a NamedTuple or dataclass result, by name (scalars as 0-d arrays)."""
    names = result._fields if hasattr(result, "_fields") else result.__dataclass_fields__
    return {n: np.asarray(getattr(result, n)) for n in names}


class _Object(Runner):
    """A stateful object with ``reset()`` (or ``reset(b)``); ``call`` steps it."""

    def __init__(self, obj: Any, call: Callable[[Any, Inputs], Any], *reset_args: int) -> None:
        self.obj, self.call, self.reset_args = obj, call, reset_args

    def step(self, inputs: Inputs) -> Outputs:
        return _fields(self.call(self.obj, inputs))

    def reset(self) -> None:
        self.obj.reset(*self.reset_args)

    def unpickled(self) -> Runner:
        return _Object(pickle.loads(pickle.dumps(self.obj)), self.call, *self.reset_args)


class _Quantizer(Runner):
    """Stateless: encode a batch of values, decode a batch of words."""

    def __init__(self) -> None:
        self.q = Quantizer(bits=12, full_scale=5e-3)

    def step(self, inputs: Inputs) -> Outputs:
        return {"encoded": self.q.encode(inputs["x"]), "decoded": self.q.decode(inputs["words"])}

    def reset(self) -> None:
        pass

    def unpickled(self) -> Runner:
        new = _Quantizer()
        new.q = pickle.loads(pickle.dumps(self.q))
        return new


class _Servo(Runner):
    """Functional: the state is a value; ``reset`` is ``reset(state, all runs)``."""

    def __init__(self, b: int) -> None:
        self.sv = TriplexServovalve()
        self.b = b
        self.state = self.sv.initial_state(b)

    def step(self, inputs: Inputs) -> Outputs:
        self.state, out = self.sv.step(self.state, inputs["commands"])
        return _fields(out)

    def reset(self) -> None:
        self.state = self.sv.reset(self.state, np.ones(self.b, dtype=bool))

    def unpickled(self) -> Runner:
        new = _Servo(self.b)
        new.sv, new.state = pickle.loads(pickle.dumps((self.sv, self.state)))
        return new


class _Controller(Runner):
    """Functional: :func:`controller_step` on a state held here."""

    def __init__(self, b: int) -> None:
        self.ctrl = DiscreteController(ControllerConfig())
        self.b = b
        self.state = self.ctrl.initial_state(b)

    def step(self, inputs: Inputs) -> Outputs:
        self.state, command = controller_step(
            self.ctrl, self.state, inputs["delta"], inputs["gains"]
        )
        return {"state": self.state, "command": command}

    def reset(self) -> None:
        self.state = self.ctrl.reset(self.state, np.ones(self.b, dtype=bool))

    def unpickled(self) -> Runner:
        new = _Controller(self.b)
        new.ctrl, new.state = pickle.loads(pickle.dumps((self.ctrl, self.state)))
        return new


@dataclass(frozen=True)
class Part:
    """How to build, feed, step and read one streaming part.

    ``integer`` names the inputs that hold integers (words), ``flags`` the boolean ones.
    ``empty``: what an empty batch (B = 0) does, "refuse" (a TriplexError naming an input) or
    "empty" (documented: every output has 0 runs). ``saturates``: the float inputs that take
    every finite value, 1e300 included (documented: the part saturates); the others refuse
    magnitudes above the limit ``limits(run)`` gives for each (1e100, or scaled by a noise
    level). ``elementwise``: inputs of any shape (the quantizer's). ``steps`` is the stream
    length of the bit-for-bit checks. ``spoil``: the inputs the bad-input checks spoil (None:
    all; a step of two calls spoils only the first call's, the second sees a changed part).
    ``lazy``: the part takes its batch size from its first step (``build`` ignores ``b``).
    """

    name: str
    build: Callable[[int], Runner]
    inputs: Callable[[np.random.Generator, int, int], Inputs]
    integer: frozenset[str] = frozenset()
    flags: frozenset[str] = frozenset()
    saturates: frozenset[str] = frozenset()
    empty: str = "refuse"
    steps: int = 12
    elementwise: frozenset[str] = frozenset()
    limits: Callable[[Runner], dict[str, float]] = lambda run: {}
    spoil: frozenset[str] | None = None
    lazy: bool = False


def _quantizer_inputs(rng: np.random.Generator, b: int, k: int) -> Inputs:
    return {"x": rng.uniform(-6e-3, 6e-3, (b, 3)), "words": rng.integers(0, 4096, (b, 3))}


def _voter_inputs(rng: np.random.Generator, b: int, k: int) -> Inputs:
    base = rng.integers(1000, 3000, (b, 1))
    words = base + rng.integers(-6, 7, (b, 3))
    words[:, 2] += np.where(k >= 4, 40, 0)  # channel 3 drifts away: confirm, isolate
    missing = rng.random((b, 3)) < 0.1
    force = np.zeros((b, 3), dtype=bool)
    return {"words": words, "missing": missing, "force": force}


def _glr_inputs(rng: np.random.Generator, b: int, k: int) -> Inputs:
    e = rng.standard_normal((b, 2))
    e[:, 0] += np.where(k >= 5, 3.0, 0.0)  # a jump in component 0
    return {"e": e}


def _var_inputs(rng: np.random.Generator, b: int, k: int) -> Inputs:
    return {"e": rng.standard_normal((b, 2)) * (1.0 if k < 5 else 4.0)}


def _kalman_inputs(rng: np.random.Generator, b: int, k: int) -> Inputs:
    return {"z": rng.standard_normal((b, 2)), "u": rng.standard_normal((b, 1))}


def _monitor_inputs(rng: np.random.Generator, b: int, k: int) -> Inputs:
    delta = 1.8e-3 * np.sin(OMEGA_B * k * 5e-4 + rng.uniform(0, 6.28, (b, 1)))
    y = delta + 5e-6 * rng.standard_normal((b, 3))
    if k >= 4:
        y[:, 2] = 0.0  # sensor 3 reads zero
    return {"y": y}


def _servo_inputs(rng: np.random.Generator, b: int, k: int) -> Inputs:
    c = rng.uniform(-1000.0, 1000.0, (b, 1)) + rng.uniform(-2.0, 2.0, (b, 3))
    return {"commands": c}


def _controller_inputs(rng: np.random.Generator, b: int, k: int) -> Inputs:
    return {"delta": rng.uniform(-2e-3, 2e-3, b), "gains": rng.uniform(-1e5, 1e5, (b, 2, 2))}


_IDENT = IdentificationConfig(
    secondary_path=(0.8 * np.exp(-0.6j), 0.5 * np.exp(0.3j)), omegas=(OMEGA_B, 2 * OMEGA_B),
    dt=5e-3,
)  # fmt: skip
# dt = 5 ms: a 10-sample window, so a short stream adapts (updates at samples 9 and 19)


def _ident_inputs(rng: np.random.Generator, b: int, k: int) -> Inputs:
    t = k * _IDENT.dt
    amp = rng.uniform(0.5e-3, 2e-3, b)
    delta = amp * np.cos(OMEGA_B * t) + 1e-6 * rng.standard_normal(b)
    ft = 2e5 * amp * np.sin(OMEGA_B * t + 0.3) + rng.standard_normal(b)
    return {"ft": ft, "delta": delta, "adapt": rng.random(b) < 0.9}


def _kalman_filter(b: int) -> KalmanFilter:
    return KalmanFilter(
        F=[[1.0, 5e-3], [0.0, 1.0]], H=[[1.0, 0.0], [0.0, 1.0]], Q=[[1e-4, 0.0], [0.0, 1e-3]],
        R=[[1.0, 0.2], [0.2, 2.0]], batch=b, Bu=[[0.0], [5e-3]],
    )  # fmt: skip


def _update_then_predict(o: KalmanFilter, i: Inputs) -> Any:
    r = o.update(i["z"])
    o.predict(i["u"])
    return r


def _predict_then_update(o: KalmanFilter, i: Inputs) -> Any:
    o.predict(i["u"])
    return o.update(i["z"])


def _glr_limit(run: Runner) -> dict[str, float]:
    return {"e": float(run.obj.max_innovation)}  # type: ignore[attr-defined]


def _monitor_limit(run: Runner) -> dict[str, float]:
    return {"y": float(run.obj.max_reading)}  # type: ignore[attr-defined]


class _Tripped(NamedTuple):
    tripped: np.ndarray
    events: np.ndarray


def _count(o: EventCounter, i: Inputs) -> _Tripped:
    return _Tripped(o.update(**i), o.events)


def _event_inputs(rng: np.random.Generator, b: int, k: int) -> Inputs:
    flags = rng.random((b, 3)) < 0.4  # rising and falling: events chain within the window
    return {"flags": flags, "in_service": rng.random((b, 3)) < 0.9}


def _fixed(*names: str) -> Callable[[Runner], dict[str, float]]:
    return lambda run: dict.fromkeys(names, MAX_MAGNITUDE)


PARTS = [
    Part("quantizer", lambda b: _Quantizer(), _quantizer_inputs, integer=frozenset({"words"}),
         saturates=frozenset({"x"}), empty="empty", steps=3,
         elementwise=frozenset({"x", "words"})),
    Part("voter", lambda b: _Object(MajorityVoter(8, 3), lambda o, i: o.vote(**i)),
         _voter_inputs, integer=frozenset({"words"}), flags=frozenset({"missing", "force"}),
         lazy=True),
    Part("glr", lambda b: _Object(GLRDetector(6, 12.0, [[1.0, 0.3], [0.3, 2.0]]),
                                  lambda o, i: o.update(**i)), _glr_inputs, limits=_glr_limit,
         lazy=True),
    Part("variance_glr", lambda b: _Object(VarianceGLRDetector(6, 9.0, [[1.0, 0.3], [0.3, 2.0]]),
                                           lambda o, i: o.update(**i)), _var_inputs,
         limits=_glr_limit, lazy=True),
    # two orders of the filter's two calls, so that the spoilt input goes to the first one
    Part("kalman", lambda b: _Object(_kalman_filter(b), _update_then_predict), _kalman_inputs,
         limits=_fixed("z"), spoil=frozenset({"z"})),
    Part("kalman_control", lambda b: _Object(_kalman_filter(b), _predict_then_update),
         _kalman_inputs, limits=_fixed("u"), spoil=frozenset({"u"})),
    Part("monitor", lambda b: _Object(SensorMonitor(), lambda o, i: o.update(**i)),
         _monitor_inputs, limits=_monitor_limit, lazy=True),
    Part("servovalve", _Servo, _servo_inputs, saturates=frozenset({"commands"})),
    Part("controller", _Controller, _controller_inputs, limits=_fixed("delta", "gains")),
    Part("identifier", lambda b: _Object(OnlineIdentifier(_IDENT), lambda o, i: o.update(**i), b),
         _ident_inputs, flags=frozenset({"adapt"}), steps=25, limits=_fixed("ft", "delta"),
         lazy=True),
    Part("event_counter",
         lambda b: _Object(EventCounter(HealthConfig(events=3, window=4e-3), 1e-3, b), _count),
         _event_inputs, flags=frozenset({"flags", "in_service"})),
]  # fmt: skip


# -- bad inputs -------------------------------------------------------------------------------


def _one(x: np.ndarray, value: Any, dtype: Any) -> np.ndarray:
    """``x`` as ``dtype`` with its last element set to ``value``."""
    a = np.array(x, dtype=dtype)
    a.reshape(-1)[-1] = value
    return a


def _bad(part: Part, name: str, case: str, x: np.ndarray, b: int) -> np.ndarray | None:
    """Input ``name`` (valid value ``x``) spoilt by ``case``; None where the case does not apply."""
    kind = "flag" if name in part.flags else "int" if name in part.integer else "float"
    if case in ("nan", "inf", "-inf", "huge"):
        value = {"nan": np.nan, "inf": np.inf, "-inf": -np.inf, "huge": 1e300}[case]
        return _one(x, value, np.float64)
    if case == "complex":
        return _one(x, 1.0 + 1.0j, np.complex128)
    if case == "bool":
        return None if kind == "flag" else np.asarray(x, dtype=np.float64) > np.median(x)
    if case == "nonint":
        return None if kind == "float" else _one(x, 0.5, np.float64)
    if case == "object":
        return np.array(x, dtype=object)
    if case == "string":
        return np.asarray(x).astype(str)
    if name in part.elementwise:
        return None  # any shape is legal (documented): see test_elementwise_parts_take_any_shape
    if case == "1-D":
        return np.asarray(x)[..., 0]
    if case == "3-D":
        return np.asarray(x)[..., None]
    if case == "channels":
        a = np.asarray(x)
        return None if a.ndim < 2 else np.concatenate([a, a[..., :1]], axis=-1)
    if case == "batch":
        a = np.asarray(x)
        return np.concatenate([a, a[:1]], axis=0)
    raise AssertionError(case)


CASES = ["nan", "inf", "-inf", "huge", "complex", "bool", "nonint", "object", "string", "1-D",
         "3-D", "channels", "batch"]  # fmt: skip
B = 5
WARM = 2  # valid steps before the bad one (the batch size is fixed, the state not empty)


def _stream(part: Part, b: int, n: int, seed: int = 0) -> list[Inputs]:
    rng = np.random.default_rng(seed)
    return [part.inputs(rng, b, k) for k in range(n)]


def _run(run: Runner, stream: list[Inputs]) -> list[Outputs]:
    return [run.step(i) for i in stream]


_REFERENCE: dict[tuple[str, int], tuple[list[Inputs], list[Outputs]]] = {}


def _reference(part: Part, n: int) -> tuple[list[Inputs], list[Outputs]]:
    """The valid stream of ``n`` steps (B runs) and a fresh part's outputs, computed once per
    part: the bad-input cases of a part all compare with it (nothing writes into them)."""
    key = (part.name, n)
    if key not in _REFERENCE:
        stream = _stream(part, B, n)
        _REFERENCE[key] = (stream, _run(part.build(B), stream))
    return _REFERENCE[key]


def _same(a: list[Outputs], b: list[Outputs]) -> None:
    """Bit for bit (NaN payloads and signed zeros included): same keys, dtypes, shapes, bytes."""
    assert len(a) == len(b)
    for k, (x, y) in enumerate(zip(a, b, strict=True)):
        assert x.keys() == y.keys()
        for name in x:
            u, v = np.asarray(x[name]), np.asarray(y[name])
            assert (u.dtype, u.shape) == (v.dtype, v.shape), (k, name)
            assert u.tobytes() == v.tobytes(), (k, name)


def _row(out: Outputs, r: int, b: int) -> Outputs:
    """Row ``r`` of every per-run output (leading axis ``b``), kept 1 long; others as they are."""
    return {n: (v[r : r + 1] if v.ndim and v.shape[0] == b else v) for n, v in out.items()}


def _rows(stream: list[Inputs], r: int, b: int) -> list[Inputs]:
    return [{n: v[r : r + 1] for n, v in i.items()} for i in stream]


IDS = [p.name for p in PARTS]


@pytest.mark.parametrize("part", PARTS, ids=IDS)
def test_reset_equals_fresh(part: Part) -> None:
    stream = _stream(part, B, part.steps)
    fresh = _run(part.build(B), stream)
    run = part.build(B)
    _run(run, _stream(part, B, part.steps, seed=1))  # another history first
    run.reset()
    _same(_run(run, stream), fresh)


@pytest.mark.parametrize("part", PARTS, ids=IDS)
def test_one_run_equals_its_row_of_a_batch(part: Part) -> None:
    stream = _stream(part, B, part.steps)
    batch = _run(part.build(B), stream)
    for r in range(B):
        alone = _run(part.build(1), _rows(stream, r, B))
        _same(alone, [_row(o, r, B) for o in batch])


@pytest.mark.parametrize("part", PARTS, ids=IDS)
def test_state_survives_pickling_mid_stream(part: Part) -> None:
    stream = _stream(part, B, part.steps)
    half = part.steps // 2
    run = part.build(B)
    _run(run, stream[:half])
    copy = run.unpickled()
    assert copy is not run
    _same(_run(copy, stream[half:]), _run(run, stream[half:]))


def _kind(part: Part, name: str) -> str:
    return "flag" if name in part.flags else "int" if name in part.integer else "float"


def _expected(part: Part, name: str, case: str) -> type[TriplexError] | None:
    """The error a spoilt input must raise, or None where the part documents that it takes it."""
    kind = _kind(part, name)
    if case in ("nan", "inf", "-inf"):
        return ConfigError if kind == "flag" else NonFiniteError  # a NaN flag is not 0 or 1
    if case == "huge":
        if name in part.saturates:
            return None
        return {"flag": ConfigError, "int": ConfigError, "float": NonFiniteError}[kind]
    if case == "nonint":
        return ConfigError
    return DimensionError  # a wrong kind of element (complex, bool, object, string) or shape


def _finite_like(out: Outputs, ref: Outputs) -> None:
    """Non-finite exactly where the reference is (NaN by design before a window fills)."""
    for n, v in out.items():
        if v.dtype.kind in "fc":
            assert np.array_equal(np.isfinite(v), np.isfinite(ref[n])), n


BAD = [
    (p, n, c) for p in PARTS for n in _stream(p, 1, 1)[0] for c in CASES if n in (p.spoil or {n})
]
BAD = [(p, n, c) for p, n, c in BAD if _bad(p, n, c, _stream(p, B, 1)[0][n], B) is not None]


@pytest.mark.parametrize(
    ("part", "name", "case"), BAD, ids=[f"{p.name}-{n}-{c}" for p, n, c in BAD]
)
def test_bad_input_is_refused_by_name_or_handled_as_documented(
    part: Part, name: str, case: str
) -> None:
    stream, ref = _reference(part, max(WARM + 3, part.steps))  # identifier: past its window
    run = part.build(B)
    _run(run, stream[:WARM])
    bad = _bad(part, name, case, stream[WARM][name], B)
    error = _expected(part, name, case)
    if error is None:  # documented: takes every finite value (saturates), stays finite
        out = run.step({**stream[WARM], name: bad})
        _finite_like(out, ref[WARM])
        for k in range(WARM + 1, len(stream)):
            _finite_like(run.step(stream[k]), ref[k])
        return
    with pytest.raises(error, match=rf"^{name}\b|\b{name}\b") as exc:
        run.step({**stream[WARM], name: bad})
    assert type(exc.value) is error
    # a refused step changes nothing: the part goes on as if it had not been called
    _same(_run(run, stream[WARM:]), ref[WARM:])


FIRST = [(p, n) for p in PARTS if p.lazy for n in _stream(p, 1, 1)[0]]


@pytest.mark.parametrize(("part", "name"), FIRST, ids=[f"{p.name}-{n}" for p, n in FIRST])
def test_a_refused_first_step_does_not_fix_the_batch_size(part: Part, name: str) -> None:
    first = _stream(part, B, 1)[0]
    run = part.build(B)
    with pytest.raises(TriplexError, match=rf"^{name}: "):
        run.step({**first, name: _one(first[name], np.nan, np.float64)})
    stream = _stream(part, 3, part.steps)  # another batch size: the part is still unsized
    _same(_run(run, stream), _run(part.build(3), stream))


@pytest.mark.parametrize("part", PARTS, ids=IDS)
def test_empty_batch_is_refused_or_gives_empty_results(part: Part) -> None:
    names = list(_stream(part, 1, 1)[0])
    empty = {n: v[:0] for n, v in _stream(part, 1, 1)[0].items()}
    if part.empty == "empty":
        out = part.build(0).step(empty)
        assert all(v.shape[0] == 0 for v in out.values())
        return
    with pytest.raises(TriplexError) as exc:
        part.build(0).step(empty)  # a part sized at construction refuses batch=0 there
    assert isinstance(exc.value, DimensionError | ConfigError)
    assert str(exc.value).split(":")[0] in [*names, "batch"]
    assert "B >= 1" in str(exc.value) or ">= 1, got 0" in str(exc.value)


LIMITED = [(p, n) for p in PARTS for n in p.limits(p.build(1))]


@pytest.mark.parametrize(("part", "name"), LIMITED, ids=[f"{p.name}-{n}" for p, n in LIMITED])
def test_the_magnitude_limit_is_taken_and_one_ulp_beyond_is_refused(part: Part, name: str) -> None:
    stream, ref = _reference(part, WARM + 3)
    run = part.build(B)
    limit = part.limits(run)[name]
    _run(run, stream[:WARM])
    above = _one(stream[WARM][name], np.nextafter(limit, np.inf), np.float64)
    with pytest.raises(NonFiniteError, match=rf"{name}: expected values of magnitude <="):
        run.step({**stream[WARM], name: -above})
    at = _one(stream[WARM][name], -limit, np.float64)
    _finite_like(run.step({**stream[WARM], name: at}), ref[WARM])
    for k in range(WARM + 1, len(stream)):
        _finite_like(run.step(stream[k]), ref[k])


def test_elementwise_parts_take_any_shape() -> None:
    q = Quantizer(bits=12, full_scale=5e-3)
    x = np.random.default_rng(3).uniform(-6e-3, 6e-3, 24)
    for shape in [(), (24,), (2, 3, 4), (1, 24, 1)]:
        xs = x[: int(np.prod(shape))].reshape(shape)
        words = q.encode(xs)
        assert words.shape == shape and words.dtype == np.int64
        assert q.encode(xs.reshape(-1)).tobytes() == words.reshape(-1).tobytes()
        assert q.decode(words).shape == shape
        assert q.decode(words).reshape(-1).tobytes() == q.decode(words.reshape(-1)).tobytes()


def test_a_fault_error_is_a_triplex_error() -> None:
    import faults
    import faults.errors
    import faults.model
    import triplex
    import triplex.errors

    assert triplex.errors.TriplexError is faults.errors.TriplexError is triplex.TriplexError
    assert faults.model.FaultError is faults.errors.FaultError is faults.FaultError
    assert triplex.errors.FaultError is triplex.FaultError is faults.FaultError
    assert issubclass(faults.FaultError, TriplexError) and issubclass(faults.FaultError, ValueError)
    with pytest.raises(TriplexError, match=r"channel expected 1, 2 or 3, got 4$") as exc:
        faults.Fault("sensor", 4, "bias", at=1.0, size=1e-4)
    assert type(exc.value) is faults.FaultError

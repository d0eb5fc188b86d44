"""A campaign file, checked and expanded into a :class:`Plan`: its cases, seeds and draws.

:func:`load_plan` reads a campaign YAML (safe loader, :mod:`triplex._yaml`), validates it
against :mod:`triplex.campaign.schema`, resolves its system (``paper`` or a system YAML, checked
the same way), refuses a campaign past the caps (:data:`MAX_CASES`, :data:`MAX_RUN_STEPS`, a run
that alone needs more memory than a worker may use) before building anything, and expands the
sweep's grid into cases (the Cartesian product, in the order the grid's keys are given, the last
one fastest). Every case is checked as if it were a campaign of its own, in time linear in the
cases: a case is made of units (its duration, each fault with the duration, the disturbance),
each unit is checked once per combination of the grid values it reads, and the cases are a
:class:`CaseTable` built from the units' results when read. Every error is one
:class:`~triplex.errors.ScenarioError` ``"FILE:LINE: field.path: what was expected"``, for the
first invalid case, worded as checking every case in turn would word it.

Seeds: run ``r`` of case ``c`` draws its noise from ``SeedSequence(entropy, spawn_key=(c, r))``
(:func:`run_seed`), whatever the batch, the order, the worker or a resumption; its random sweep
values come from ``SeedSequence(entropy, spawn_key=(c, r, 2))`` (the third child of the run's
sequence: the system spawns the first two, sensor noise and fault noise), one draw per random
field in the order the file gives them (:func:`run_inputs`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import typing
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from faults.model import KINDS, Fault, FaultError
from triplex._yaml import Lines, line_of, load_yaml
from triplex.errors import ConfigError, ScenarioError
from triplex.loop.closed_loop import Disturbance, Harmonic, Manoeuvre
from triplex.rare.missed import SensorMiss
from triplex.rare.signature import SignatureTilt
from triplex.rare.tilt import Tilt
from triplex.system.config import SystemConfig, reference_system
from triplex.system.simulation import check_faults

from .estimate import (
    MEMORY_LIMIT,
    RUN_STEPS_PER_S,
    batch_bytes,
    duration_text,
    size_text,
)
from .messages import as_mapping as _mapping
from .messages import err as _err
from .messages import raise_validation as _raise_validation
from .messages import read_text as _read
from .options import SamplingOptions, SummaryOptions
from .schema import (
    Campaign,
    Expect,
    HarmonicSpec,
    ManoeuvreSpec,
    Sampling,
)
from .system_file import load_system, system_from_text

__all__ = [
    "MAX_CASES",
    "MAX_RUN_STEPS",
    "Case",
    "CaseTable",
    "Plan",
    "RandomField",
    "load_plan",
    "load_system",
    "plan_from_text",
    "run_inputs",
    "run_seed",
    "sweep_where",
]

_SWEEP_CHILD = 2  # the run's SeedSequence child index that draws its random sweep values

MAX_CASES = 1_000_000
"""The most cases a campaign may have (the product of its grid's lengths).

Why: a million cases are planned in about 3 s (``python /tmp/h2a/time_plan.py`` on a grid of six
paths x 10 values: 3.2 s and 340 MB of peak resident memory, on the shared 2-core development
machine at a load of 8; 10^5 cases 0.22 s) and their runs, one seed of 1 s each, take about 10
core-hours (:mod:`triplex.campaign.estimate`). Past that, what comes out per case (a summary
row, a report entry, a label in ``plan.json``) is no longer something to read: split the grid
over several campaigns. Refused before any case is built."""

MAX_RUN_STEPS = 10**11
"""The most run-steps (controller periods, all runs) a campaign may have.

Why: 10^11 run-steps are about 20 core-days at the measured 58,000 run-steps/s per core
(:data:`triplex.campaign.estimate.RUN_STEPS_PER_S`): a day on a cluster of 20 cores. The
shipped scenarios need at most a few 10^7. Refused before any case is built, with the
estimate."""


@dataclass(frozen=True)
class RandomField:
    """A fault field drawn per run: ``faults.<fault>.<field>`` from ``dist`` with ``args``."""

    path: str
    fault: int
    field: str
    dist: str
    args: tuple[float, ...]

    def draw(self, rng: np.random.Generator) -> float:
        """One draw from ``rng``."""
        a = self.args
        if self.dist == "uniform":
            return float(rng.uniform(a[0], a[1]))
        if self.dist == "loguniform":
            sign = math.copysign(1.0, a[0])
            lo, hi = math.log(abs(a[0])), math.log(abs(a[1]))
            return sign * math.exp(float(rng.uniform(min(lo, hi), max(lo, hi))))
        if self.dist == "integers":
            return float(rng.integers(int(a[0]), int(a[1]), endpoint=True))
        return float(a[int(rng.integers(len(a)))])

    def extremes(self) -> tuple[float, float]:
        """The smallest and largest values it can draw."""
        return min(self.args), max(self.args)


@dataclass(frozen=True, slots=True)
class Case:
    """One case of the grid: its values and what it simulates (plain data: it pickles).

    Slotted: a campaign of a million cases holds a million of them. The cases of a grid share
    their fault mappings and disturbance (one per distinct value, :func:`_expand_cases`):
    read them, never change them."""

    index: int
    values: tuple[tuple[str, Any], ...]
    duration: float
    disturbance: Disturbance
    faults: tuple[dict[str, Any], ...]
    group: int = 0
    """Cases of one group differ only in fault values: their runs share batches."""

    @property
    def label(self) -> str:
        """``path=value, ...`` (``nominal`` for a campaign without a grid)."""
        if not self.values:
            return "nominal" if not self.faults else "all"
        return ", ".join(f"{k}={_short(v)}" for k, v in self.values)


def _short(v: Any) -> str:
    if isinstance(v, Mapping):
        extra = [f"{k}={v[k]}" for k in v if k not in ("plane", "channel", "kind", "at")]
        return f"{v.get('plane')}.{v.get('channel')}.{v.get('kind')}" + (
            f"({', '.join(extra)})" if extra else ""
        )
    return str(v)


@dataclass(frozen=True)
class Plan:
    """A checked campaign: what :mod:`triplex.campaign.runner` runs and ``replay`` reruns."""

    name: str
    source: str
    text: str
    system_text: str | None
    campaign_hash: str
    entropy: int
    seeds: int
    system: SystemConfig
    cases: Sequence[Case]
    """The grid's cases in order (a :class:`CaseTable`: indexed, iterated, ``len``)."""
    random: tuple[RandomField, ...]
    expect: Expect
    grid_paths: tuple[str, ...]
    groups: tuple[tuple[int, ...], ...] = ()
    """The cases of each group, in order (:func:`run_inputs` batches a group's runs)."""
    summary: SummaryOptions = dataclasses.field(default_factory=SummaryOptions)
    """How the summary states its figures (the campaign file's ``summary:`` block)."""
    sweep_line: int = 0
    """The line of the file's ``sweep:`` (of its first line without one; 0: unknown), where
    a refusal of the whole campaign (too many cases, too much memory) points."""
    sampling: SamplingOptions | None = None
    """Importance sampling (the file's ``sampling:`` block), or None: brute force."""

    @property
    def runs(self) -> int:
        """Runs in the campaign (cases x seeds)."""
        return len(self.cases) * self.seeds

    def run_id(self, case: int, run: int) -> int:
        """The campaign-wide id of run ``run`` of case ``case``: ``case * seeds + run``."""
        return case * self.seeds + run

    def locate(self, run_id: int) -> tuple[int, int]:
        """``(case, run)`` of a run id (:class:`~triplex.errors.ScenarioError` if none)."""
        if not 0 <= run_id < self.runs:
            raise ScenarioError(
                f"run id: expected 0..{self.runs - 1} ({len(self.cases)} cases x {self.seeds} "
                f"seeds), got {run_id}"
            )
        return divmod(run_id, self.seeds)

    def steps(self, case: int) -> int:
        """Controller steps per run of ``case``."""
        cases = self.cases
        duration = cases.duration(case) if isinstance(cases, CaseTable) else cases[case].duration
        return round(duration * self.system.loop.controller.rate_hz)


def case_tilt(plan: Plan, case: int) -> Tilt | SignatureTilt | None:
    """The tilt of case ``case``'s runs (:attr:`Plan.sampling`), or None."""
    if plan.sampling is None:
        return None
    rate = plan.system.loop.controller.rate_hz
    miss = case_miss(plan, case) if plan.sampling.tilt == "cross-entropy" else None
    return plan.sampling.tilt_for(
        plan.steps(case), rate, plan.system.monitor, miss, pilot_entropy(plan)
    )


_PILOT_CHILD = 2**32 - 3
"""The spawn key of the cross-entropy tilt's pilot seeds (beside the runs' ``(case, run)``)."""


def pilot_entropy(plan: Plan) -> int:
    """The entropy of the cross-entropy tilt's pilot runs: a child of the campaign's entropy
    of its own, so no pilot run is a campaign run (cases with the same fault share the fit)."""
    seq = np.random.SeedSequence(plan.entropy, spawn_key=(_PILOT_CHILD,))
    return int(seq.generate_state(2, np.uint64)[0])


def case_miss(plan: Plan, case: int) -> SensorMiss:
    """The missed detection that ``tilt: cross-entropy`` aims case ``case``'s runs at."""
    rate = plan.system.loop.controller.rate_hz
    return _miss_of(plan.cases[case], rate, plan.steps(case), plan.summary.max_delay, plan.random)


def _miss_of(
    case: Case, rate: float, frames: int, max_delay: float | None, random: Sequence[RandomField]
) -> SensorMiss:
    """:func:`case_miss` from its parts (a :class:`ConfigError` on ``tilt`` if the case has no
    one fixed sensor bias or drift fault to aim at)."""
    sensor = [(j, f) for j, f in enumerate(case.faults) if f["plane"] == "sensor"]
    kinds = [f"sensor.{f['channel']}.{f['kind']}" for _, f in sensor]
    if len(sensor) != 1 or sensor[0][1]["kind"] not in ("bias", "drift"):
        raise ConfigError(
            f"tilt: cross-entropy expected one sensor bias or drift fault in each case, case "
            f"{case.label!r} has {kinds or 'none'}"
        )
    j, f = sensor[0]
    if f.get("every") is not None or f.get("width") is not None:
        raise ConfigError(
            f"tilt: cross-entropy expected a fault without bursts, faults[{j}] has every/width"
        )
    drawn = [rf.field for rf in random if rf.fault == j]
    if drawn:
        raise ConfigError(
            f"tilt: cross-entropy expected the fault's fields fixed in each case, "
            f"faults[{j}].{drawn[0]} is drawn at random"
        )
    at = float(f["at"])  # before the run's end: every case's onsets are checked so
    delay = max_delay if max_delay is not None else frames / rate - at
    amount = float(f["size"] if f["kind"] == "bias" else f["rate"])
    until = f.get("until")
    end = None if until is None else float(until)
    try:
        return SensorMiss(f["channel"], f["kind"], amount, at, end, float(delay), rate, frames)
    except ConfigError as e:  # an onset after the last frame: the fault is never on a frame
        raise ConfigError(f"tilt: cross-entropy expected faults[{j}] on a frame: {e}") from None


def sweep_where(plan: Plan) -> str:
    """``FILE:LINE`` of the campaign's ``sweep:`` (``FILE`` alone if the line is unknown)."""
    return f"{plan.source}:{plan.sweep_line}" if plan.sweep_line else plan.source


def run_seed(entropy: int, case: int, run: int) -> np.random.SeedSequence:
    """The noise seed of run ``run`` of case ``case``."""
    return np.random.SeedSequence(entropy, spawn_key=(case, run))


def run_inputs(
    plan: Plan, run_ids: Sequence[int]
) -> tuple[list[Fault], list[np.random.SeedSequence], dict[str, np.ndarray]]:
    """The faults, seeds and drawn values of the runs ``run_ids`` (of one group of cases).

    Each fault field is a scalar when every run has the same value, else an array over the
    runs (a random draw, or cases of one group that differ in it): a batch may hold runs of
    several cases, and each run gets exactly what it would get alone.
    """
    ids = [int(r) for r in run_ids]
    where = [plan.locate(r) for r in ids]
    groups = {plan.cases[c].group for c, _ in where}
    if len(groups) != 1:
        raise ValueError(f"run_inputs: runs of one group of cases expected, got groups {groups}")
    drawn = {rf.path: np.empty(len(ids)) for rf in plan.random}
    if plan.random:
        for i, (c, r) in enumerate(where):  # set-up: one generator per run, as noise streams
            rng = np.random.default_rng(
                np.random.SeedSequence(plan.entropy, spawn_key=(c, r, _SWEEP_CHILD))
            )
            for rf in plan.random:
                drawn[rf.path][i] = rf.draw(rng)
    first = plan.cases[where[0][0]]
    faults = []
    for j, spec in enumerate(first.faults):
        kw: dict[str, Any] = {k: spec[k] for k in ("plane", "channel", "kind")}
        for key in spec:
            if key in kw:
                continue
            vals = [plan.cases[c].faults[j][key] for c, _ in where]
            kw[key] = vals[0] if all(v == vals[0] for v in vals) else np.asarray(vals, float)
        for rf in plan.random:
            if rf.fault == j:
                kw[rf.field] = drawn[rf.path]
        faults.append(_fault(kw))
    seeds = [run_seed(plan.entropy, c, r) for c, r in where]
    return faults, seeds, drawn


def _fault(kw: Mapping[str, Any]) -> Fault:
    kw = dict(kw)
    return Fault(kw.pop("plane"), kw.pop("channel"), kw.pop("kind"), kw.pop("at"), **kw)


def _with_rate(system: SystemConfig, rate: float, source: str, lines: Lines) -> SystemConfig:
    """The system run at ``rate`` Hz: controller, sensor monitor and servovalve."""
    if math.isclose(rate, system.loop.controller.rate_hz, rel_tol=1e-12):
        return system
    dt = 1.0 / rate
    try:
        ctl = dataclasses.replace(system.loop.controller, rate_hz=rate)
        return dataclasses.replace(
            system,
            loop=dataclasses.replace(system.loop, controller=ctl),
            monitor=dataclasses.replace(system.monitor, dt=dt),
            servo=dataclasses.replace(system.servo, dt=dt),
        )
    except (ConfigError, ValueError) as e:
        raise _err(source, lines, ["sample_rate"], str(e)) from None


def _disturbance(specs: Sequence[HarmonicSpec | ManoeuvreSpec]) -> Disturbance:
    harmonics: list[Harmonic] = []
    manoeuvre: Manoeuvre | None = None
    for d in specs:
        if isinstance(d, HarmonicSpec):
            omega = d.omega if d.omega is not None else 2.0 * math.pi * float(d.frequency or 0)
            harmonics.append(Harmonic(d.amplitude, omega, d.phase))
        else:
            manoeuvre = Manoeuvre(d.g, d.ramp, d.start, d.mass)
    return Disturbance(harmonics=tuple(harmonics), manoeuvre=manoeuvre)


_GRID_FIELDS = ("duration",)


def _parse_sweep_path(key: str) -> list[Any]:
    out: list[Any] = []
    for part in key.split("."):
        out.append(int(part) if part.isdigit() else part)
    return out


def _exists(data: Any, path: Sequence[Any]) -> bool:
    if len(path) == 2 and path[0] == "faults":  # a whole fault: one of them, or one more
        return isinstance(path[1], int) and 0 <= path[1] <= len(data.get("faults", []))
    node = data
    for p in path[:-1]:
        if isinstance(node, dict) and p in node:
            node = node[p]
        elif isinstance(node, list) and isinstance(p, int) and 0 <= p < len(node):
            node = node[p]
        else:
            return False
    last = path[-1]
    if isinstance(node, list):
        return isinstance(last, int) and 0 <= last < len(node)
    return isinstance(node, dict)


def _check_case(
    data: dict[str, Any],
    lines: Lines,
    source: str,
    system: SystemConfig,
    prefix: str,
) -> tuple[Campaign, list[dict[str, Any]]]:
    """Validate one case's data as a whole campaign; its faults as keyword mappings."""
    try:
        camp = Campaign.model_validate(data)
    except ValidationError as e:
        _raise_validation(e, Campaign, data, lines, source, prefix)
    if sum(isinstance(d, ManoeuvreSpec) for d in camp.disturbance) > 1:
        raise _err(source, lines, ["disturbance"], f"{prefix}at most one manoeuvre")
    for i, d in enumerate(camp.disturbance):
        if isinstance(d, HarmonicSpec) and (d.omega is None) == (d.frequency is None):
            raise _err(
                source,
                lines,
                ["disturbance", i],
                f"{prefix}give one of omega (rad/s) or frequency (Hz)"
                + (", not both" if d.omega is not None else ""),
            )
    kws = []
    for i, f in enumerate(camp.faults):
        kw = {k: v for k, v in f.model_dump().items() if not (k == "until" and v is None)}
        if kw["at"] >= camp.duration:
            raise _err(
                source,
                lines,
                ["faults", i, "at"],
                f"{prefix}expected an onset before the end of the run ({camp.duration} s), got "
                f"{kw['at']}",
            )
        try:
            check_faults([_fault(kw)], system)
        except FaultError as e:
            msg = str(e).split("): ", 1)[-1]
            field = next((k for k in kw if msg.startswith(k)), None)
            path = ["faults", i, *([field] if field else [])]
            raise _err(source, lines, path, prefix + msg) from None
        kws.append(kw)
    return camp, kws


def _entropy(name: str) -> int:
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:8], "big") >> 1


def _canonical(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _canonical(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [_canonical(v) for v in obj]
    if isinstance(obj, float):
        return repr(obj)
    return obj


def load_plan(path: str | Path) -> Plan:
    """Read, check and expand a campaign file (:class:`~triplex.errors.ScenarioError`)."""
    path = Path(path)
    return plan_from_text(_read(path, "campaign file"), str(path), base_dir=path.parent)


def _resolve_system(
    base: Campaign,
    lines: Lines,
    source: str,
    base_dir: Path | None,
    system_text: str | None,
) -> tuple[SystemConfig, str | None]:
    """The campaign's system (``paper`` or its system file) at its sample rate, and the system
    file's text (None for ``paper``)."""
    if base.system == "paper":
        system, sys_text = reference_system(), None
    else:
        if system_text is None:
            sys_path = Path(base.system)
            if not sys_path.is_absolute():
                sys_path = (base_dir or Path(".")) / sys_path
            if not sys_path.is_file():
                why = "is a folder" if sys_path.is_dir() else "does not exist"
                raise _err(
                    source,
                    lines,
                    ["system"],
                    f"expected paper or the path of a system YAML, got {base.system!r} "
                    f"({sys_path} {why})",
                )
            sys_text = _read(sys_path, "system file")
            sys_source = str(sys_path)
        else:
            sys_text, sys_source = system_text, base.system
        system = system_from_text(sys_text, sys_source)
    if base.sample_rate is not None:
        system = _with_rate(system, base.sample_rate, source, lines)
    return system, sys_text


def _grid_paths(base: Campaign, data: dict[str, Any], lines: Lines, source: str) -> list[list[Any]]:
    """Each grid key as a path; it must name a field the campaign has (or a fault it adds)."""
    out: list[list[Any]] = []
    for key in base.sweep.grid:
        p = _parse_sweep_path(key)
        ok = (
            (len(p) == 1 and p[0] in _GRID_FIELDS)
            or (
                len(p) == 2
                and p[0] in ("faults", "disturbance")
                and isinstance(p[1], int)
                and _exists(data, p)
            )
            or (
                len(p) == 3
                and p[0] in ("faults", "disturbance")
                and isinstance(p[1], int)
                and isinstance(p[2], str)
                and isinstance(data.get(p[0]), list)
                and p[1] < len(data[p[0]])
            )
        )
        if not ok:
            raise _err(
                source,
                lines,
                ["sweep", "grid", key],
                "expected a path faults.N, faults.N.FIELD, disturbance.N, disturbance.N.FIELD "
                "or duration naming an entry of the file",
            )
        out.append(p)
    return out


class _Bad(Exception):
    """A swept value (or combination) that makes its case invalid (the message comes from
    checking that case in full: :meth:`_Expander.check_one`)."""


@dataclass(frozen=True)
class _Unit:
    """A part of a case that the grid keys ``keys`` (indices, in the grid's order) decide:
    ``("duration",)``, ``("fault", N)`` (its entry and the duration) or ``("disturbance",)``.
    A case is valid exactly when every unit is valid at the case's values of its keys."""

    what: tuple[Any, ...]
    keys: tuple[int, ...]


def _units(data: dict[str, Any], grid_paths: list[list[Any]]) -> list[_Unit]:
    dur = tuple(k for k, p in enumerate(grid_paths) if p[0] == "duration")
    n_faults = len(data.get("faults", []))
    if any(p[0] == "faults" and p[1] == n_faults for p in grid_paths):
        n_faults += 1  # the grid adds a fault (faults.N, N the number of faults)
    units = [_Unit(("duration",), dur)]
    for i in range(n_faults):
        mine = [k for k, p in enumerate(grid_paths) if p[0] == "faults" and p[1] == i]
        units.append(_Unit(("fault", i), tuple(sorted({*mine, *dur}))))
    dist = tuple(k for k, p in enumerate(grid_paths) if p[0] == "disturbance")
    units.append(_Unit(("disturbance",), dist))
    return units


def _put(node: Any, path: Sequence[Any], value: Any) -> Any:
    """``node`` (an entry, or a list of entries) with ``path`` set to ``value``; a grid's own
    values are never changed (a field set on a whole swept entry sets it on a copy)."""
    if not path:
        return value
    if isinstance(node, list):
        out = list(node)
        if path[0] == len(out):
            out.append(None)
        out[path[0]] = _put(out[path[0]], path[1:], value)
        return out
    if isinstance(node, dict):
        return {**node, path[0]: _put(node.get(path[0]), path[1:], value)}
    return node  # a field of something that is not a mapping: the entry stays as invalid


def _case_data(data: dict[str, Any], sets: Sequence[tuple[list[Any], Any]]) -> dict[str, Any]:
    """The data of one case: the file's, with each ``(path, value)`` of the grid set in order."""
    out = dict(data)
    out["sweep"] = {}
    for p, value in sets:
        if p[0] == "duration":
            out["duration"] = value
        else:
            out[p[0]] = _put(out.get(p[0], []), p[1:], value)
    return out


class _Expander:
    """The grid of one campaign, expanded unit by unit (:class:`_Unit`): each unit is checked
    once per combination of the values of its own keys (a size sweep of one fault: once per
    size, not once per case), then the cases are put together from the units' results."""

    def __init__(
        self,
        base: Campaign,
        data: dict[str, Any],
        lines: Lines,
        source: str,
        system: SystemConfig,
        grid_paths: list[list[Any]],
    ) -> None:
        self.base, self.data, self.lines, self.source = base, data, lines, source
        self.system, self.paths = system, grid_paths
        self.grid = base.sweep.grid
        self.keys = list(self.grid)
        self.sizes = [len(self.grid[k]) for k in self.keys]
        self.strides = [math.prod(self.sizes[k + 1 :]) for k in range(len(self.keys))]
        self.head = {"name": data["name"], "disturbance": [], "faults": []}
        self.rate = system.loop.controller.rate_hz

    def _value(self, k: int, j: int) -> Any:
        return self.grid[self.keys[k]][j]

    def _duration(self, sets: Sequence[tuple[list[Any], Any]]) -> dict[str, Any]:
        raw = {"duration": self.data["duration"]} if "duration" in self.data else {}
        for p, v in sets:
            if p[0] == "duration":
                raw = {"duration": v}
        return raw

    def _check(self, unit: _Unit, sets: list[tuple[list[Any], Any]]) -> Any:
        """The result of one unit at one combination of its keys' values (raises :class:`_Bad`)."""
        try:
            if unit.what[0] == "duration":
                camp = Campaign.model_validate({**self.head, **self._duration(sets)})
                if round(camp.duration * self.rate) < 2:
                    raise _Bad
                return camp.duration
            if unit.what[0] == "fault":
                i = unit.what[1]
                entries = _case_data(self.data, sets).get("faults", [])
                camp = Campaign.model_validate(
                    {**self.head, **self._duration(sets), "faults": [entries[i]]}
                )
                kw = {
                    k: v
                    for k, v in camp.faults[0].model_dump().items()
                    if not (k == "until" and v is None)
                }
                if kw["at"] >= camp.duration:
                    raise _Bad
                check_faults([_fault(kw)], self.system)
                return kw
            d = {k: v for k, v in _case_data(self.data, sets).items() if k == "disturbance"}
            camp = Campaign.model_validate({**self.head, **d} if d else {"name": self.data["name"]})
            if sum(isinstance(x, ManoeuvreSpec) for x in camp.disturbance) > 1:
                raise _Bad
            for x in camp.disturbance:
                if isinstance(x, HarmonicSpec) and (x.omega is None) == (x.frequency is None):
                    raise _Bad
            return _disturbance(camp.disturbance)
        except (ValidationError, FaultError, ScenarioError, ConfigError):
            raise _Bad from None

    def tables(self) -> tuple[list[list[Any]], int | None]:
        """Each unit's results over the combinations of its keys (mixed radix, the last key
        fastest), and the index of the first invalid case (None: every case is valid)."""
        out: list[list[Any]] = []
        first: int | None = None
        for unit in _units(self.data, self.paths):
            results: list[Any] = []
            for sub in itertools.product(*(range(self.sizes[k]) for k in unit.keys)):
                sets = [
                    (self.paths[k], self._value(k, j)) for k, j in zip(unit.keys, sub, strict=True)
                ]
                try:
                    results.append(self._check(unit, sets))
                except _Bad:
                    results.append(_BAD)
                    at = sum(j * self.strides[k] for k, j in zip(unit.keys, sub, strict=True))
                    first = at if first is None else min(first, at)
            out.append(results)
        return out, first

    def combo(self, index: int) -> tuple[int, ...]:
        return tuple(index // s % n for s, n in zip(self.strides, self.sizes, strict=True))

    def check_one(self, index: int) -> Case:
        """Case ``index`` checked as a campaign of its own, as every case once was: the one
        place a case's error is worded (an error in a swept value points at it in the grid)."""
        combo = self.combo(index)
        lines, source, keys, paths = self.lines, self.source, self.keys, self.paths
        values = [(key, self.grid[key][j]) for key, j in zip(keys, combo, strict=True)]
        case_data = _case_data(self.data, [(p, v) for p, (_, v) in zip(paths, values, strict=True)])
        case_lines = dict(lines)
        for key, p, j in zip(keys, paths, combo, strict=True):
            gline = line_of(lines, ("sweep", "grid", key, j))
            case_lines = {
                k: (gline if tuple(k[: len(p)]) == tuple(p) else v) for k, v in case_lines.items()
            }
            case_lines[tuple(p)] = gline
        shown = ", ".join(f"{k}={_short(v)}" for k, v in values)
        prefix = f"case {index} ({shown}): " if values else ""
        camp, kws = _check_case(case_data, case_lines, source, self.system, prefix)
        try:
            disturbance = _disturbance(camp.disturbance)
        except (ScenarioError, ConfigError) as e:
            raise _err(source, case_lines, ["disturbance"], prefix + str(e)) from None
        if round(camp.duration * self.rate) < 2:
            raise _err(source, lines, ["duration"], "expected at least 2 controller periods")
        return Case(index, tuple(values), camp.duration, disturbance, tuple(kws))


_BAD = object()


def _check_size(base: Campaign, lines: Lines, source: str, system: SystemConfig) -> None:
    """Refuse, before any case is built, a campaign of more than :data:`MAX_CASES` cases or
    :data:`MAX_RUN_STEPS` run-steps, or whose longest run alone needs more memory than a
    worker may use (:data:`triplex.campaign.estimate.MEMORY_LIMIT`)."""
    grid, seeds = base.sweep.grid, base.sweep.seeds
    rate = system.loop.controller.rate_hz
    sizes = [len(v) for v in grid.values()]
    cases = math.prod(sizes)
    swept = "duration" in grid
    durations = [d for d in grid["duration"] if _is_number(d)] if swept else [base.duration]
    steps = [round(float(d) * rate) for d in durations if math.isfinite(d) and d > 0]
    per_duration = cases // len(grid["duration"]) if swept else cases
    run_steps = seeds * per_duration * sum(steps)
    runs = cases * seeds
    where = f"{source}:{line_of(lines, ('sweep',))}"
    size = (
        f"{cases:,} case(s)"
        + (f" ({' x '.join(map(str, sizes))} grid values)" if sizes else "")
        + f" x {seeds:,} seed(s) = {runs:,} runs of {run_steps:,} run-steps in all (about "
        f"{duration_text(run_steps / RUN_STEPS_PER_S)} on one core)"
    )
    if cases > MAX_CASES:
        raise ScenarioError(
            f"{where}: sweep: {size}: more than the {MAX_CASES:,} cases a campaign may have; "
            "split the grid over several campaigns"
        )
    if run_steps > MAX_RUN_STEPS:
        raise ScenarioError(
            f"{where}: sweep: {size}: more than the {MAX_RUN_STEPS:,} run-steps a campaign may "
            "have; fewer seeds, cases or seconds"
        )
    longest = max(steps, default=0)
    if batch_bytes(1, longest) > MEMORY_LIMIT:
        line = line_of(lines, ("sweep", "grid", "duration") if swept else ("duration",))
        raise ScenarioError(
            f"{source}:{line}: duration: a run of {longest:,} steps ({longest / rate:g} s at "
            f"{rate:g} Hz) needs about {size_text(batch_bytes(1, longest))} on its own, more "
            f"than the {size_text(MEMORY_LIMIT)} a worker may use; shorten the runs"
        )


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _expand_cases(
    base: Campaign,
    data: dict[str, Any],
    lines: Lines,
    source: str,
    system: SystemConfig,
    grid_paths: list[list[Any]],
) -> CaseTable:
    """The grid's Cartesian product (the last key fastest), with its groups of cases.

    Every case is valid exactly when each of its units is (:class:`_Unit`), so the units are
    checked once per combination of their own keys; if one is invalid, the first case it makes
    invalid is checked in full (:meth:`_Expander.check_one`), and its error is the campaign's:
    the same message, at the same case, as checking every case in turn would give."""
    ex = _Expander(base, data, lines, source, system, grid_paths)
    tables, first = ex.tables()
    if first is not None:
        ex.check_one(first)  # raises: the first invalid case's own message
        raise RuntimeError(  # pragma: no cover - a unit and its case disagreed: a bug here
            f"{source}: case {first} failed a unit check but passed the case check"
        )
    units = _units(data, grid_paths)
    weights = [
        tuple((k, math.prod(ex.sizes[q] for q in u.keys[i + 1 :])) for i, k in enumerate(u.keys))
        for u in units
    ]
    pairs = [[(key, v) for v in ex.grid[key]] for key in ex.keys]
    return CaseTable(pairs, ex.strides, ex.sizes, weights, tables)


class CaseTable(Sequence[Case]):
    """The cases of a grid, each built when it is read (``plan.cases[i]``, iteration): a
    million-case campaign holds the units' results once and a group number per case, not a
    million objects. ``Plan.cases`` reads like the tuple of :class:`Case` it once was."""

    def __init__(
        self,
        pairs: list[list[tuple[str, Any]]],
        strides: list[int],
        sizes: list[int],
        weights: list[tuple[tuple[int, int], ...]],
        tables: list[list[Any]],
    ) -> None:
        self._pairs, self._strides, self._sizes = pairs, strides, sizes
        self._weights, self._tables = weights, tables
        self._n = math.prod(sizes)
        self.groups = _groups(self, tables)
        """Each case's group (int32 array): cases of one group share batches."""

    def __len__(self) -> int:
        return self._n

    @typing.overload
    def __getitem__(self, i: int) -> Case: ...

    @typing.overload
    def __getitem__(self, i: slice) -> tuple[Case, ...]: ...

    def __getitem__(self, i: int | slice) -> Case | tuple[Case, ...]:
        if isinstance(i, slice):
            return tuple(self._case(k) for k in range(*i.indices(self._n)))
        k = int(i) + self._n if int(i) < 0 else int(i)
        if not 0 <= k < self._n:
            raise IndexError(f"case {i}: the campaign has {self._n} case(s)")
        return self._case(k)

    def __iter__(self) -> Iterator[Case]:
        chunk = 65_536  # positions a chunk at a time: O(chunk) memory, numpy's speed
        t = self._tables
        values = itertools.product(*self._pairs)  # in case order, the last key fastest
        for a in range(0, self._n, chunk):
            b = min(self._n, a + chunk)
            at = [self.positions(u, a, b).tolist() for u in range(len(t))]
            faults = zip(
                *(map(tf.__getitem__, pos) for tf, pos in zip(t[1:-1], at[1:-1], strict=True)),
                strict=True,
            )
            groups = self.groups[a:b].tolist()
            for i, k in enumerate(range(a, b)):
                yield Case(
                    k,
                    next(values),
                    t[0][at[0][i]],
                    t[-1][at[-1][i]],
                    next(faults) if len(t) > 2 else (),
                    groups[i],
                )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CaseTable):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other, strict=True))

    __hash__ = None  # type: ignore[assignment]  # holds mappings, as the tuple did

    def __repr__(self) -> str:
        return f"CaseTable({self._n} case(s))"

    def duration(self, index: int) -> float:
        """Case ``index``'s duration (s), without building the case."""
        pos = sum(index // self._strides[k] % self._sizes[k] * w for k, w in self._weights[0])
        return float(self._tables[0][pos])

    def _case(self, index: int) -> Case:
        combo = [index // s % n for s, n in zip(self._strides, self._sizes, strict=True)]
        at = [sum(combo[k] * w for k, w in ws) for ws in self._weights]
        t = self._tables
        return Case(
            index,
            tuple(p[j] for p, j in zip(self._pairs, combo, strict=True)),
            t[0][at[0]],
            t[-1][at[-1]],
            tuple(tf[a] for tf, a in zip(t[1:-1], at[1:-1], strict=True)),
            int(self.groups[index]),
        )

    def positions(self, unit: int, start: int = 0, stop: int | None = None) -> np.ndarray:
        """Where cases ``start..stop`` find their result in unit ``unit``'s table (int64)."""
        index = np.arange(start, self._n if stop is None else stop, dtype=np.int64)
        pos = np.zeros(len(index), dtype=np.int64)
        for k, w in self._weights[unit]:
            pos += index // self._strides[k] % self._sizes[k] * w
        return pos

    def members(self) -> tuple[tuple[int, ...], ...]:
        """The cases of each group, in order."""
        order = np.argsort(self.groups, kind="stable")
        ends = np.cumsum(np.bincount(self.groups)).tolist()
        return tuple(tuple(order[a:b].tolist()) for a, b in zip([0, *ends[:-1]], ends, strict=True))

    def distinct(self, fault: int) -> list[int]:
        """The first case of each distinct (fault ``fault``'s mapping, duration), in order."""
        cols = [self.positions(0)]
        if fault < len(self._tables) - 2:
            cols.append(self.positions(1 + fault))
        return sorted(_first_rows(cols)[0].tolist())


def _first_rows(cols: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Of the rows of ``cols`` (columns of small ints): the first index of each distinct row,
    and each row's distinct-row number."""
    code = np.zeros(len(cols[0]), dtype=np.int64)
    span = 1
    for c in cols:
        top = int(c.max()) + 1 if len(c) else 1
        if span * top >= 2**62:
            _, first, inv = np.unique(
                np.stack(cols, axis=1), axis=0, return_index=True, return_inverse=True
            )
            return first, inv.reshape(-1)
        code = code * top + c
        span *= top
    _, first, inv = np.unique(code, return_index=True, return_inverse=True)
    return first, inv.reshape(-1)


def _groups(cases: CaseTable, tables: list[list[Any]]) -> np.ndarray:
    """Each case's group: cases of one duration, disturbance and set of fault kinds and fields
    (their fault values may differ) share batches; groups numbered in order of first case."""
    kinds: dict[str, int] = {}
    at = [cases.positions(u) for u in range(len(tables))]
    cols = [at[0], at[-1]]
    for t, pos in zip(tables[1:-1], at[1:-1], strict=True):
        ids = [kinds.setdefault(repr(_kind_sig(kw)), len(kinds)) for kw in t]
        cols.append(np.asarray(ids, dtype=np.int64)[pos])
    first, inverse = _first_rows(cols)
    sig_of: dict[str, int] = {}
    group_of_row = np.empty(len(first), dtype=np.int32)
    for r in np.argsort(first, kind="stable").tolist():
        c = int(first[r])  # the row's first case
        faults = [_kind_sig(t[int(pos[c])]) for t, pos in zip(tables[1:-1], at[1:-1], strict=True)]
        sig = repr((tables[0][int(at[0][c])], tables[-1][int(at[-1][c])], faults))
        group_of_row[r] = sig_of.setdefault(sig, len(sig_of))
    out: np.ndarray = group_of_row[inverse]
    return out


def _kind_sig(f: Mapping[str, Any]) -> tuple[Any, ...]:
    return (f["plane"], f["channel"], f["kind"], sorted(f))


def _random_fields(
    base: Campaign, lines: Lines, source: str, system: SystemConfig, cases: CaseTable
) -> list[RandomField]:
    """The per-run random fields: ``faults.N.FIELD`` of a fault every case has, every value a
    draw can take within the field's range (and an onset before the end of the run)."""
    out: list[RandomField] = []
    for key, dist in base.sweep.random.items():
        p = _parse_sweep_path(key)
        where = ["sweep", "random", key]
        if not (len(p) == 3 and p[0] == "faults" and isinstance(p[1], int)):
            raise _err(source, lines, where, "expected a path faults.N.FIELD (a fault's field)")
        name, args = next(iter(dist.model_dump().items()))
        rf = RandomField(key, p[1], str(p[2]), name, tuple(float(a) for a in args))
        if name in ("uniform", "loguniform", "integers") and not args[0] < args[1]:
            raise _err(source, lines, where, f"{name}: expected [low, high] with low < high")
        if name == "loguniform" and not (args[0] * args[1] > 0):
            raise _err(source, lines, where, "loguniform: expected low and high of one sign, != 0")
        lo, hi = rf.extremes()
        drawable = np.array(args if name == "choice" else [lo, hi], dtype=np.float64)
        for c in (cases[k] for k in cases.distinct(p[1])):
            if p[1] >= len(c.faults):
                raise _err(source, lines, where, f"case {c.index}: there is no faults.{p[1]}")
            kw = dict(c.faults[p[1]])
            fields = {"at", "until", "every", "width", *KINDS[kw["plane"]][kw["kind"]]}
            if rf.field not in fields:
                raise _err(
                    source,
                    lines,
                    where,
                    f"{kw['plane']}.{kw['kind']} has no field {rf.field!r}; expected one of "
                    f"{', '.join(sorted(fields))}",
                )
            spec = KINDS[kw["plane"]][kw["kind"]].get(rf.field)
            if spec is not None and spec.integer and name in ("uniform", "loguniform"):
                raise _err(
                    source,
                    lines,
                    where,
                    f"{rf.field} is a whole number ({spec.unit}): expected {{integers: [lo, hi]}} "
                    f"or {{choice: [...]}}, got {name}",
                )
            kw[rf.field] = drawable  # every value a choice can draw, the ends of a range
            try:
                check_faults([_fault(kw)], system)
            except FaultError as e:
                msg = str(e).split("): ", 1)[-1]
                what = f"{list(args)}" if name == "choice" else f"[{lo}, {hi}]"
                raise _err(
                    source, lines, where, f"draws in {what} would be invalid: {msg}"
                ) from None
            if rf.field == "at" and hi >= c.duration:
                raise _err(
                    source,
                    lines,
                    where,
                    f"expected onsets before the end of the run ({c.duration} s), the "
                    f"range reaches {hi}",
                )
        out.append(rf)
    return out


def _groups_of(cases: CaseTable, sampling: Sampling | None) -> tuple[tuple[int, ...], ...]:
    """The cases that share batches: a group's cases differ only in fault values, and run in
    one batch under one tilt; under ``tilt: cross-entropy`` each case has a tilt of its own
    (fitted to its own fault), so each case is a group."""
    if sampling is not None and sampling.tilt == "cross-entropy":
        return tuple((c,) for c in range(len(cases)))
    return cases.members()


_ONLY = {"signature": ("defensive",), "cross-entropy": ("defensive", "pilot_runs")}
"""The fields of ``sampling:`` that each tilt other than ``shift`` reads (besides the tilt)."""


def _sampling(
    base: Campaign, lines: Lines, source: str, system: SystemConfig, cases: Sequence[Case],
    random: Sequence[RandomField],
) -> SamplingOptions | None:  # fmt: skip
    """The ``sampling:`` block as :class:`SamplingOptions`, its window checked against every
    case's duration, and with ``tilt: cross-entropy`` every case's fault (None without one;
    the cross-entropy fit itself runs with the case's first batch, not here)."""
    if base.sampling is None:
        return None
    if base.sampling.tilt in _ONLY:
        reads = _ONLY[base.sampling.tilt]
        extra = sorted(base.sampling.model_fields_set - {"method", "tilt", *reads})
        if extra:
            raise _err(
                source, lines, ["sampling", extra[0]],
                f"sampling.{extra[0]}: does not apply with tilt {base.sampling.tilt} (it reads "
                f"{' and '.join(reads)})",
            )  # fmt: skip
    elif "pilot_runs" in base.sampling.model_fields_set:
        raise _err(source, lines, ["sampling", "pilot_runs"],
                   "sampling.pilot_runs: applies only with tilt cross-entropy")  # fmt: skip
    try:
        spec = base.sampling.model_dump()
        opts = SamplingOptions(**{**spec, "sensors": tuple(spec["sensors"])})
        rate = system.loop.controller.rate_hz
        if opts.tilt == "cross-entropy":
            delay = None if base.summary is None else base.summary.max_delay
            for c in cases:
                _miss_of(c, rate, round(c.duration * rate), delay, random)
        else:
            table = cases if isinstance(cases, CaseTable) else None
            durations = {
                table.duration(i) if table is not None else cases[i].duration
                for i in range(len(cases))
            }
            for d in sorted(durations):
                opts.tilt_for(round(d * rate), rate, system.monitor)
    except ConfigError as e:  # at the field the message names
        raise _err(source, lines, ["sampling", str(e).split(":", 1)[0]], str(e)) from None
    return opts


def _summary(base: Campaign, lines: Lines, source: str) -> SummaryOptions:
    """The ``summary:`` block as :class:`SummaryOptions` (the defaults without one)."""
    if base.summary is None:
        return SummaryOptions()
    try:
        return SummaryOptions(**base.summary.model_dump())
    except ConfigError as e:  # the schema checks the same ranges: a guard, not a path
        raise _err(source, lines, ["summary"], str(e)) from None


def plan_from_text(
    text: str,
    source: str,
    *,
    base_dir: Path | None = None,
    system_text: str | None = None,
) -> Plan:
    """A :class:`Plan` from a campaign's text; ``system_text`` replaces reading the system
    file it names (``replay`` uses the copy kept with the results)."""
    data, lines = load_yaml(text, source)
    data = _mapping(data, source, "campaign file")
    try:
        base = Campaign.model_validate(data)
    except ValidationError as e:
        _raise_validation(e, Campaign, data, lines, source)
    system, sys_text = _resolve_system(base, lines, source, base_dir, system_text)
    grid_paths = _grid_paths(base, data, lines, source)
    _check_size(base, lines, source, system)
    cases = _expand_cases(base, data, lines, source, system, grid_paths)
    randoms = _random_fields(base, lines, source, system, cases)
    # the summary block only says how the figures are stated: not part of what was run; a
    # campaign without sampling hashes as before the block existed (its results resume)
    skip: dict[str, Any] = {"summary": True}
    if base.sampling is None:
        skip["sampling"] = True
    elif base.sampling.tilt == "shift":  # a shift tilt hashes as before ``tilt:`` existed
        skip["sampling"] = {"tilt", "pilot_runs"}
    elif base.sampling.tilt == "signature":  # and a signature tilt as before ``pilot_runs``
        skip["sampling"] = {"pilot_runs"}
    payload = {
        "campaign": base.model_dump(mode="json", exclude=skip),
        "system": _canonical(system),
    }
    if base.sampling is not None and base.sampling.tilt == "cross-entropy":
        # the summary's max_delay is the window the tilt is fitted to: part of what runs
        payload["missed_within"] = None if base.summary is None else base.summary.max_delay
    digest = hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()
    entropy = base.sweep.entropy if base.sweep.entropy is not None else _entropy(base.name)
    return Plan(
        name=base.name,
        source=source,
        text=text,
        system_text=sys_text,
        campaign_hash=digest,
        entropy=entropy,
        seeds=base.sweep.seeds,
        system=system,
        cases=cases,
        random=tuple(randoms),
        expect=base.expect,
        grid_paths=tuple(base.sweep.grid),
        groups=_groups_of(cases, base.sampling),
        summary=_summary(base, lines, source),
        sweep_line=line_of(lines, ("sweep",)),
        sampling=_sampling(base, lines, source, system, cases, randoms),
    )

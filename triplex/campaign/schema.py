"""The campaign file's schema: pydantic models, one place, unknown keys forbidden.

A campaign (``scenarios/*.yaml``) names a system, a duration, the disturbance, the faults, a
sweep (Monte Carlo seeds per case, a grid of cases, per-run random draws) and what to expect.
The fault models are generated from :data:`faults.KINDS` (one per plane and kind, with each
parameter's unit, range and default from its :class:`faults.ParamSpec`), so the schema never
retypes the fault catalogue; ``triplex schema`` prints :func:`json_schema` for editors.

Every model is strict (a number is a number, not the string ``"3"``; ``true`` is not ``1``) and
forbids unknown keys. Cross-field rules (a fault after the end of the run, a sweep path that
names no field, a random range outside a parameter's legal range) are checked in
:mod:`triplex.campaign.plan`, which also reports every error with the file and line.

>>> c = Campaign.model_validate({"name": "x", "faults": [
...     {"plane": "sensor", "channel": 2, "kind": "bias", "at": 0.8, "size": 5e-4}]})
>>> c.faults[0].kind, c.faults[0].size, c.duration
('bias', 0.0005, 2.0)
"""

from __future__ import annotations

import dataclasses
import json
import math
import typing
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, create_model

from faults.model import KINDS, PLANES, ParamSpec
from triplex.actuators.servovalve import ServovalveConfig
from triplex.campaign.options import SIDES
from triplex.health import HealthConfig
from triplex.loop.config import (
    MAX_RATE_HZ,
    OMEGA_B,
    ControllerConfig,
    ConverterConfig,
    PlantConfig,
    SensorConfig,
)
from triplex.sensors.monitor import SensorMonitorConfig
from triplex.system.words import WORD_BITS

__all__ = [
    "HARMONIC_MAX",
    "LIMIT_LOAD_FACTOR",
    "PHYSICAL",
    "SYSTEM_SECTIONS",
    "Campaign",
    "Expect",
    "FaultSpec",
    "HarmonicSpec",
    "ManoeuvreSpec",
    "Summary",
    "Sweep",
    "SystemFile",
    "json_schema",
]


_create: Any = create_model  # models built from data: their fields are not known statically


class _Model(BaseModel):
    # no NaN or infinity anywhere: a fault that never happens is a fault not listed
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


# ---------------------------------------------------------------------------------------------
# physical ranges: what a campaign may ask of the reference system (faults.Fault itself takes
# any size, as a library call on toy signals may)

_ADC = ConverterConfig()
_PLANT = PlantConfig()
_RATE = ControllerConfig().rate_hz
_RANGE = _ADC.adc_full_scale  # m: the displacement sensors read +/-5 mm
_WORD_MAX = 2**WORD_BITS - 1  # LSB: the largest 12-bit word
_I_MAX = ServovalveConfig().i_max  # mA: the coil current limit
_BIAS_WHY = (
    f"|size| <= {_RANGE:g} m, the sensor's range (converters.adc_full_scale): a larger bias "
    "reads at the ADC's rail whatever the displacement, a stuck-at-rail fault, not a bias"
)

PHYSICAL: dict[tuple[str, str, str], tuple[float, float, bool, str]] = {
    ("sensor", "bias", "size"): (-_RANGE, _RANGE, False, _BIAS_WHY),
    ("sensor", "intermittent", "size"): (-_RANGE, _RANGE, False, _BIAS_WHY),
    ("sensor", "intermittent", "period"): (
        0.0,
        math.inf,
        True,
        "> 0 s: a period of 0 has no on and no off",
    ),
    ("sensor", "drift", "rate"): (
        -_RANGE * _RATE,
        _RANGE * _RATE,
        False,
        f"|rate| <= {_RANGE * _RATE:g} m/s, the sensor's range (converters.adc_full_scale) per "
        "controller period (1 / controller.rate_hz): a faster drift is a step",
    ),
    ("sensor", "noise", "std"): (
        0.0,
        _RANGE,
        True,
        f"0 < std <= {_RANGE:g} m: a std of 0 is no fault, and a noise beyond the sensor's range "
        "(converters.adc_full_scale) reads at the ADC's rails",
    ),
    ("controller", "offset", "size"): (
        -_WORD_MAX,
        _WORD_MAX,
        False,
        f"|size| <= {_WORD_MAX} LSB, the largest {WORD_BITS}-bit word: a larger offset puts "
        "every word at a rail",
    ),
    ("actuator", "drift", "rate"): (
        -_I_MAX * _RATE,
        _I_MAX * _RATE,
        False,
        f"|rate| <= {_I_MAX * _RATE:g} mA/s, the coil's current limit (servo.i_max) per "
        "controller period (1 / controller.rate_hz): a faster drift is a hardover",
    ),
}
"""The physical range of a fault parameter in a campaign file: ``(lo, hi, lo_excluded, why)``,
from the reference system's configuration (each entry says where its bound comes from)."""

HARMONIC_MAX = _RANGE * _PLANT.m_r * OMEGA_B**2
"""The largest harmonic disturbance amplitude (N): 2763 N.

Why: isolated, the transmitted force is nulled and the raft moves as a free mass (eq. 1 with
``F_t = 0``): ``|Delta| = F / (m_r omega^2)``; at the blade passing frequency the displacement
sensors' range (``converters.adc_full_scale``, 5 mm) is reached at
``adc_full_scale * m_r * omega_b^2`` (``plant.m_r`` 30 kg, ``OMEGA_B``). Beyond it the loop
cannot isolate without the sensors reading at their rails. (The claims search draws up to
2000 N, :data:`triplex.claims.space.DISTURBANCES`.)"""

LIMIT_LOAD_FACTOR = 3.5
"""The largest manoeuvre load (g), either sign: the rotorcraft limit manoeuvring load factor
of 14 CFR 27.337 and 29.337 (at least +3.5 g; the negative limit there is -1.0 g, but the claims
search draws signed loads up to 3 g, :data:`triplex.claims.space.DISTURBANCES`)."""


def _param_field(plane: str, kind: str, name: str, spec: ParamSpec) -> tuple[Any, Any]:
    typ: Any = int if spec.integer else float
    desc = f"{name} ({spec.unit})" + (", non-zero" if spec.nonzero else "")
    if spec.integer:
        typ = int | float  # 10 or 10.0; faults.Fault checks that it is whole
    lo, hi = spec.lo, spec.hi
    gt = None
    phys = PHYSICAL.get((plane, kind, name))
    if phys is not None:
        p_lo, p_hi, open_lo, why = phys
        lo = p_lo if lo is None else max(lo, p_lo)
        hi = (p_hi if math.isfinite(p_hi) else hi) if hi is None else min(hi, p_hi)
        gt = lo if open_lo else None
        desc += f"; {why}"
    field = Field(
        default=... if spec.default is None else spec.default,
        ge=lo,
        gt=gt,
        le=hi,
        description=desc,
    )
    return typ, field


def _fault_model(plane: str, kind: str, specs: typing.Mapping[str, ParamSpec]) -> type[BaseModel]:
    fields: dict[str, Any] = {
        "plane": (Literal[plane], Field(description="redundancy plane")),
        "channel": (Literal[1, 2, 3], Field(description="channel 1, 2 or 3")),
        "kind": (Literal[kind], Field(description="fault kind")),
        "at": (float, Field(ge=0.0, description="onset (s)")),
        "until": (float | None, Field(default=None, description="end (s); none: permanent")),
        "every": (
            float | None,
            Field(default=None, gt=0.0, description="s: bursts, one every this long (with width)"),
        ),
        "width": (
            float | None,
            Field(default=None, gt=0.0, description="s: each burst's length (with every)"),
        ),
    }
    for name, spec in specs.items():
        fields[name] = _param_field(plane, kind, name, spec)
    title = "".join(p.capitalize() for p in (plane, *kind.split("_"))) + "Fault"
    return typing.cast(
        "type[BaseModel]",
        _create(title, __base__=_Model, __doc__=f"A {plane} {kind} fault.", **fields),
    )


FAULT_MODELS: dict[tuple[str, str], type[BaseModel]] = {
    (plane, kind): _fault_model(plane, kind, specs)
    for plane, kinds in KINDS.items()
    for kind, specs in kinds.items()
}
"""The generated fault model of each (plane, kind)."""


def _plane_union(plane: str) -> Any:
    members = tuple(FAULT_MODELS[(plane, k)] for k in KINDS[plane])
    return Annotated[typing.Union[members], Field(discriminator="kind")]  # noqa: UP007


def _plane_of(v: Any) -> Any:
    return v.get("plane") if isinstance(v, dict) else getattr(v, "plane", None)


if TYPE_CHECKING:
    FaultSpec = BaseModel
else:
    FaultSpec = Annotated[
        typing.Union[tuple(Annotated[_plane_union(p), Tag(p)] for p in KINDS)],  # noqa: UP007
        Discriminator(
            _plane_of,
            custom_error_type="fault",
            custom_error_message="expected a fault: a mapping {plane, channel, kind, at, ...} "
            "with plane one of " + ", ".join(KINDS),
        ),
    ]
    """A fault: ``{plane, channel, kind, at, until?, every?, width?, <kind's parameters>}``."""


# ---------------------------------------------------------------------------------------------
# disturbance


class HarmonicSpec(_Model):
    """``amplitude sin(omega t + phase)``; give ``omega`` (rad/s) or ``frequency`` (Hz)."""

    kind: Literal["harmonic"]
    amplitude: float = Field(
        ge=0.0,
        le=HARMONIC_MAX,
        description=f"N, at most {HARMONIC_MAX:.0f}: the sensors' range times m_r omega_b^2 "
        "(the raft isolated moves as a free mass; HARMONIC_MAX)",
    )
    omega: float | None = Field(default=None, gt=0.0, description="rad/s")
    frequency: float | None = Field(default=None, gt=0.0, description="Hz")
    phase: float = Field(default=0.0, description="rad")


class ManoeuvreSpec(_Model):
    """A manoeuvre load of ``g`` g ramped linearly over ``ramp`` s from ``start`` s."""

    kind: Literal["manoeuvre"]
    g: float = Field(
        ge=-LIMIT_LOAD_FACTOR,
        le=LIMIT_LOAD_FACTOR,
        description=f"load factor (g), |g| <= {LIMIT_LOAD_FACTOR}: the rotorcraft limit "
        "manoeuvring load factor (14 CFR 27.337; LIMIT_LOAD_FACTOR)",
    )
    ramp: float = Field(default=1.0, gt=0.0, description="s")
    start: float = Field(default=0.0, ge=0.0, description="s")
    mass: float | None = Field(default=None, gt=0.0, description="kg (default: m_r)")


DisturbanceSpec = Annotated[HarmonicSpec | ManoeuvreSpec, Field(discriminator="kind")]


def _paper_disturbance() -> list[HarmonicSpec | ManoeuvreSpec]:
    return [HarmonicSpec(kind="harmonic", amplitude=1000.0, omega=OMEGA_B)]


# ---------------------------------------------------------------------------------------------
# sweep and expect


class Uniform(_Model):
    uniform: Annotated[list[float], Field(min_length=2, max_length=2)] = Field(
        description="[low, high): drawn uniformly"
    )


class LogUniform(_Model):
    loguniform: Annotated[list[float], Field(min_length=2, max_length=2)] = Field(
        description="[low, high), both > 0 (or both < 0): uniform in log |value|"
    )


class Integers(_Model):
    integers: Annotated[list[int], Field(min_length=2, max_length=2)] = Field(
        description="[low, high]: a whole number, both ends included"
    )


class Choice(_Model):
    choice: Annotated[list[float], Field(min_length=1)] = Field(
        description="one of these values, each equally likely"
    )


def _dist_of(v: Any) -> Any:
    if isinstance(v, dict):
        return next(iter(v)) if len(v) == 1 else None
    return next(iter(type(v).model_fields), None) if isinstance(v, BaseModel) else None


if TYPE_CHECKING:
    Distribution = BaseModel
else:
    Distribution = Annotated[
        Annotated[Uniform, Tag("uniform")]
        | Annotated[LogUniform, Tag("loguniform")]
        | Annotated[Integers, Tag("integers")]
        | Annotated[Choice, Tag("choice")],
        Discriminator(
            _dist_of,
            custom_error_type="distribution",
            custom_error_message="expected one of {uniform: [lo, hi]}, {loguniform: [lo, hi]}, "
            "{integers: [lo, hi]}, {choice: [values]}",
        ),
    ]


class Sweep(_Model):
    """Runs per case, the grid of cases and the per-run random draws."""

    seeds: int = Field(default=1, ge=1, le=10_000_000, description="Monte Carlo runs per case")
    entropy: int | None = Field(
        default=None,
        ge=0,
        description="root entropy of numpy.random.SeedSequence (default: from the name)",
    )
    grid: dict[str, Annotated[list[Any], Field(min_length=1)]] = Field(
        default_factory=dict,
        description="path -> values; the cases are their Cartesian product (paths: "
        "faults.N, faults.N.FIELD, disturbance.N, disturbance.N.FIELD, duration)",
    )
    random: dict[str, Distribution] = Field(
        default_factory=dict,
        description="faults.N.FIELD -> distribution, drawn per run from its own stream",
    )


_CHANNEL_REF = r"^(sensor|controller|actuator)\.[123]$"


class Expect(_Model):
    """What every run must show; a run that does not fails with the reason."""

    isolated: list[Annotated[str, Field(pattern=_CHANNEL_REF)]] = Field(
        default_factory=list, description="channels (plane.channel) isolated by the end"
    )
    not_isolated: list[Annotated[str, Field(pattern=_CHANNEL_REF)]] = Field(
        default_factory=list, description="channels (plane.channel) never isolated"
    )
    max_detection_delay: float | None = Field(
        default=None, gt=0.0, description="s: every fault that happens is detected within it"
    )
    min_isolation_db: float | None = Field(
        default=None, description="dB: isolation_db at the end of the run at least this"
    )
    max_false_alarms: int | None = Field(
        default=None, ge=0, description="false alarms per run, all planes, at most this"
    )
    no_failsafe: bool = Field(default=False, description="the system never goes fail-passive")
    min_recovered_db: float | None = Field(
        default=None,
        description="dB: isolation_db_recovered (0.75-1 s after the last isolation) at least "
        "this in every run where something was isolated in time to measure it",
    )


class Summary(_Model):
    """How the summary states its figures (:class:`triplex.campaign.options.SummaryOptions`)."""

    confidence: float = Field(default=0.95, gt=0.0, lt=1.0, description="the intervals' level")
    sided: Literal["two-sided", "lower", "upper"] = Field(
        default="two-sided", description="interval: " + ", ".join(SIDES)
    )
    detect_target: float = Field(
        default=0.9,
        gt=0.0,
        lt=1.0,
        description="a size is detectable when P(detect)'s lower end is at least this",
    )
    max_delay: float | None = Field(
        default=None,
        gt=0.0,
        description="s: only detections within this delay of the onset count (default: any)",
    )


class Sampling(_Model):
    """Importance sampling (:class:`triplex.campaign.options.SamplingOptions`)."""

    method: Literal["importance"] = Field(description="importance: the sensors' noise tilted")
    tilt: Literal["shift", "signature", "cross-entropy"] = Field(
        default="shift",
        description="shift: one window shifted (the fields below); signature: toward every GLR "
        "candidate of plane 1 (triplex.rare.SignatureTilt; only defensive applies); "
        "cross-entropy: toward each case's sensor fault missed within summary.max_delay, "
        "fitted on the system's sensor monitor (triplex.rare.missed; defensive and pilot_runs "
        "apply)",
    )
    sensors: list[Annotated[int, Field(ge=1, le=3)]] = Field(
        default_factory=lambda: [1], min_length=1, description="the sensors whose noise is shifted"
    )
    shift: float = Field(default=0.3, description="standard deviations (not 0; any sign)")
    window: float = Field(default=0.03, gt=0.0, description="s: the window's length")
    start: float | None = Field(
        default=None, ge=0.0, description="s into the run (default: the run's last window)"
    )
    mirrored: bool = Field(default=True, description="both signs, half the runs each")
    defensive: float = Field(
        default=0.2, ge=0.0, lt=1.0, description="the fraction of runs left untilted"
    )
    pilot_runs: int = Field(
        default=2000, ge=100, le=1_000_000,
        description="tilt cross-entropy: the pilot runs of each stage of the fit",
    )  # fmt: skip


class Campaign(_Model):
    """A fault-injection campaign (``scenarios/*.yaml``)."""

    name: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$", max_length=100)
    description: str | None = None
    system: str = Field(default="paper", description="paper, or a path to a system YAML")
    duration: float = Field(default=2.0, gt=0.0, le=3600.0, description="s")
    sample_rate: float | None = Field(
        default=None,
        gt=0.0,
        le=MAX_RATE_HZ,
        description=f"Hz (the controller's; default: the system's), at most {MAX_RATE_HZ:g} "
        "(triplex.loop.config.MAX_RATE_HZ)",
    )
    disturbance: list[DisturbanceSpec] = Field(default_factory=_paper_disturbance)
    faults: list[FaultSpec] = Field(default_factory=list)
    sweep: Sweep = Field(default_factory=Sweep)
    expect: Expect = Field(default_factory=Expect)
    summary: Summary | None = Field(
        default=None, description="how the summary states its figures (default: 95 % two-sided)"
    )
    sampling: Sampling | None = Field(
        default=None,
        description="importance sampling of the false alarms or a sensor fault's missed "
        "detections (default: none, brute force)",
    )


# ---------------------------------------------------------------------------------------------
# system files: overrides of the reference system, field by field


def _pyd_type(t: Any) -> Any:
    """A dataclass field type as a strict pydantic type (tuples read as YAML lists)."""
    origin = typing.get_origin(t)
    if origin is tuple:
        args = typing.get_args(t)
        if len(args) == 2 and args[1] is Ellipsis:
            return list[_pyd_type(args[0])]  # type: ignore[misc]
        return Annotated[
            list[_pyd_type(args[0])],  # type: ignore[misc]
            Field(min_length=len(args), max_length=len(args)),
        ]
    if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
        args = tuple(_pyd_type(a) for a in typing.get_args(t))
        return typing.Union[args]  # noqa: UP007
    return t


def _section_model(kind: type[Any], title: str, skip: tuple[str, ...] = ()) -> type[BaseModel]:
    hints = typing.get_type_hints(kind)
    fields = {
        f.name: (_pyd_type(hints[f.name]) | None, Field(default=None))
        for f in dataclasses.fields(kind)
        if f.name not in skip
    }
    doc = f"Overrides of {kind.__name__} (each field optional)."
    return typing.cast("type[BaseModel]", _create(title, __base__=_Model, __doc__=doc, **fields))


SYSTEM_SECTIONS: dict[str, type[Any]] = {
    "plant": PlantConfig,
    "controller": ControllerConfig,
    "converters": ConverterConfig,
    "sensors": SensorConfig,
    "monitor": SensorMonitorConfig,
    "servo": ServovalveConfig,
    "health": HealthConfig,
}
"""The system file's sections and the configuration each overrides."""

# dt follows the controller's rate; the servo's substeps set the plant's
_SKIP = {"monitor": ("dt",), "servo": ("dt",)}

SystemFile: type[BaseModel] = _create(
    "SystemFile",
    __base__=_Model,
    __doc__="A system YAML: the reference system (system: paper) with fields overridden.",
    system=(Literal["paper"], Field(default="paper")),
    voter_threshold=(float | None, Field(default=None, description="LSB")),
    voter_persistence=(int | None, Field(default=None, description="frames")),
    gain_bits=(int | None, None),
    gain_span=(float | None, None),
    identify=(bool | None, None),
    identify_after=(float | None, Field(default=None, description="s")),
    identify_hold=(float | None, Field(default=None, description="s")),
    identify_release=(float | None, Field(default=None, description="s")),
    failsafe_after=(float | None, Field(default=None, description="s")),
    stuck_frames=(int | None, Field(default=None, description="frames (0: no check)")),
    stuck_lsb=(int | None, Field(default=None, description="LSB")),
    wrap_frames=(int | None, Field(default=None, description="frames (0: no check)")),
    plausibility_limit=(float | None, Field(default=None, description="ratio (inf: no check)")),
    identified_limit=(float | None, Field(default=None, description="ratio (inf: no check)")),
    **{
        name: (
            _section_model(kind, name.capitalize() + "Overrides", _SKIP.get(name, ())) | None,
            None,
        )
        for name, kind in SYSTEM_SECTIONS.items()
    },
)


def json_schema() -> dict[str, Any]:
    """The campaign file's JSON Schema (``triplex schema``), with the system file's under
    ``$defs.SystemFile``."""
    schema = Campaign.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    system = SystemFile.model_json_schema()
    defs = schema.setdefault("$defs", {})
    defs.update(system.pop("$defs", {}))  # its references point at the root's $defs
    defs["SystemFile"] = system
    return schema


def schema_text() -> str:
    """:func:`json_schema` as indented JSON."""
    return json.dumps(json_schema(), indent=2, sort_keys=False) + "\n"


assert set(KINDS) >= set(PLANES)

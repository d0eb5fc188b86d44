"""Configuration of the vibration isolation loop (paper sections 3-6), loadable from YAML.

The paper gives no parameters. triplex ships a documented reference set for a 1/16 scale model
(:func:`reference_config`, also ``triplex/data/paper.yaml``); every value can be overridden.

* masses ``m_r = 30`` kg (gearbox and raft), ``m_f = 90`` kg (fuselage); ``m = 1 + m_r/m_f``;
* elastomeric unit with natural frequency ``sqrt(k_p m / m_r) / 2 pi = 10`` Hz and damping ratio
  0.05, i.e. ``k_p = 88 826`` N/m and ``c_p = 141.4`` N s/m (:meth:`PlantConfig.from_modal`);
* servovalve/actuator ``G11 = G21 = 1/(tau s + 1)``, ``tau = 1.5`` ms;
* blade passing frequency ``omega_b = 135.72`` rad/s with HDC branches at ``omega_b`` and
  ``2 omega_b``; each branch has a second-order band-pass filter of damping 0.1;
* CDC ``K_u / s``, ``K_u = 8e5`` N/(m s), on the relative displacement (not behind the BPF);
* ``G3``: relative-velocity feedback 600 N s/m with a 300 Hz roll-off; ``G0 = 0``;
* three displacement sensors with white noise of 5 micrometres (1 sigma) before 12-bit ADCs at
  +/-5 mm; a 12-bit DAC at +/-1000 N; controller rate 2 kHz, plant grid 10 substeps.

Each configuration is a frozen dataclass that checks itself in ``__post_init__``.
:func:`load_config` reads YAML (a path or a mapping); every error names the file, the line, the
field and what was expected.

>>> cfg = reference_config()
>>> round(cfg.plant.k_p), round(cfg.plant.c_p, 1), cfg.controller.rate_hz
(88826, 141.4, 2000.0)
>>> load_config({"controller": {"harmonics": [1, 2, 3]}}).controller.harmonics
(1, 2, 3)
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from triplex._arrays import check_int, check_number, check_positive
from triplex.errors import ConfigError, ScenarioError

OMEGA_B = 135.72
"""The blade passing frequency of the paper, 21.6 Hz (rad/s): the one definition in triplex."""

__all__ = [
    "MAX_RATE_HZ",
    "ControllerConfig",
    "ConverterConfig",
    "LoopConfig",
    "PlantConfig",
    "SensorConfig",
    "load_config",
    "reference_config",
]

MAX_RATE_HZ = 20_000.0
"""The fastest controller rate (Hz) a configuration may ask for: 10 times the reference 2 kHz.

Why: the fastest dynamics of the system is the servovalve's spool (``tau_v`` 0.2 ms, a corner
near 800 Hz; the measurement filter and the ``G3`` roll-off are at 300 Hz), so 20 kHz samples
it 25 times per time constant's corner already; and every count of frames the monitors were
tuned with (the voter's persistence of 4 frames, ``stuck_frames``, the sensor monitor's
windows) shrinks with the period, to a tenth of its reference time at 20 kHz. The slowest
rate is bounded by the checks that need it (the harmonics below the Nyquist frequency, the
servovalve's RK4 substeps). A sample rate of 1e9 Hz once grew a worker to 8 GB."""

GRAVITY = 9.80665
"""Standard gravity (m/s^2), used to turn a manoeuvre's load factor into a force."""

KNOWN_SYSTEMS = ("paper",)
_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")


def _nonneg(value: float, name: str) -> float:
    return check_number(value, name, lo=0.0)


def _finite(value: float, name: str) -> float:
    return check_number(value, name)


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


@dataclass(frozen=True)
class PlantConfig:
    """The two-mass plant of eq. 1-2 and its actuator and measurement chain.

    ``m_r``, ``m_f`` (kg), ``k_p`` (N/m), ``c_p`` (N s/m) are the masses and the elastomer;
    ``tau`` (s) is the time constant of the servovalve/actuator ``1/(tau s + 1)``
    (``G11 = G21``); ``measurement_filter_hz`` is the corner of the second-order Butterworth
    anti-aliasing filter on the transmitted-force measurement (used for harmonic fits and the
    identification: unfiltered, the DAC staircase images alias onto the harmonics).
    """

    m_r: float = 30.0
    m_f: float = 90.0
    k_p: float = (2.0 * math.pi * 10.0) ** 2 * 30.0 / (1.0 + 30.0 / 90.0)
    c_p: float = 2.0 * 0.05 * (2.0 * math.pi * 10.0) * 30.0 / (1.0 + 30.0 / 90.0)
    tau: float = 1.5e-3
    measurement_filter_hz: float = 300.0

    def __post_init__(self) -> None:
        for name in ("m_r", "m_f", "k_p", "tau", "measurement_filter_hz"):
            check_positive(getattr(self, name), f"plant.{name}")
        _nonneg(self.c_p, "plant.c_p")

    @classmethod
    def from_modal(
        cls,
        *,
        m_r: float = 30.0,
        m_f: float = 90.0,
        natural_frequency_hz: float = 10.0,
        damping_ratio: float = 0.05,
        tau: float = 1.5e-3,
        measurement_filter_hz: float = 300.0,
    ) -> PlantConfig:
        """Build from the isolator mode: ``sqrt(k_p m / m_r) = 2 pi f``, ``c_p = 2 zeta w m_r/m``.

        >>> p = PlantConfig.from_modal(natural_frequency_hz=10.0, damping_ratio=0.05)
        >>> round(p.natural_frequency_hz, 9), round(p.damping_ratio, 9)
        (10.0, 0.05)
        """
        check_positive(m_r, "m_r")
        check_positive(m_f, "m_f")
        check_positive(natural_frequency_hz, "natural_frequency_hz")
        _nonneg(damping_ratio, "damping_ratio")
        mr_eff = m_r / (1.0 + m_r / m_f)
        w = 2.0 * math.pi * natural_frequency_hz
        return cls(
            m_r=m_r,
            m_f=m_f,
            k_p=w * w * mr_eff,
            c_p=2.0 * damping_ratio * w * mr_eff,
            tau=tau,
            measurement_filter_hz=measurement_filter_hz,
        )

    @property
    def m(self) -> float:
        """The paper's dimensionless ``m = 1 + m_r / m_f``."""
        return 1.0 + self.m_r / self.m_f

    @property
    def m_eff(self) -> float:
        """The relative-motion mass ``m_r / m`` of eq. 1-2 (kg)."""
        return self.m_r / self.m

    @property
    def natural_frequency_hz(self) -> float:
        """``sqrt(k_p m / m_r) / 2 pi`` (Hz)."""
        return math.sqrt(self.k_p / self.m_eff) / (2.0 * math.pi)

    @property
    def damping_ratio(self) -> float:
        """``c_p / (2 sqrt(k_p m_r / m))``."""
        return self.c_p / (2.0 * math.sqrt(self.k_p * self.m_eff))


@dataclass(frozen=True)
class ControllerConfig:
    """The control law of section 4 as a sampled-data controller running at ``rate_hz``.

    ``omega_b`` (rad/s) is the blade passing frequency, ``harmonics`` the multiples of it that
    get an HDC branch (a band-pass filter of damping ``bpf_damping`` centred on ``n omega_b``
    followed by ``K_op + C_op s``, eq. 3). ``k_u`` is the CDC gain of ``K_u / s`` (eq. 4);
    ``cdc_through_bpf`` puts it behind the BPF bank as the paper's bracket reads (a counter-case:
    the BPF has no DC gain, so the integral action is lost). ``c3`` and ``g3_rolloff_hz`` define
    ``G3 = c3 s / (s / w_r + 1)``; ``g0`` is a constant behind the BPF bank (``G_BPF G0``).
    """

    rate_hz: float = 2000.0
    omega_b: float = OMEGA_B
    harmonics: tuple[int, ...] = (1, 2)
    bpf_damping: float = 0.1
    k_u: float = 8.0e5
    c3: float = 600.0
    g3_rolloff_hz: float = 300.0
    g0: float = 0.0
    cdc_through_bpf: bool = False

    def __post_init__(self) -> None:
        check_positive(self.rate_hz, "controller.rate_hz")
        if self.rate_hz > MAX_RATE_HZ:
            raise ConfigError(
                f"controller.rate_hz: expected at most {MAX_RATE_HZ:g} Hz (MAX_RATE_HZ: 10 "
                f"times the reference rate), got {self.rate_hz!r}"
            )
        check_positive(self.omega_b, "controller.omega_b")
        check_positive(self.bpf_damping, "controller.bpf_damping")
        check_positive(self.g3_rolloff_hz, "controller.g3_rolloff_hz")
        _nonneg(self.k_u, "controller.k_u")
        _nonneg(self.c3, "controller.c3")
        _finite(self.g0, "controller.g0")
        if not isinstance(self.cdc_through_bpf, bool):
            raise ConfigError(
                f"controller.cdc_through_bpf: expected true or false, got {self.cdc_through_bpf!r}"
            )
        h = self.harmonics
        if isinstance(h, str | bytes) or not hasattr(h, "__iter__"):
            raise ConfigError(f"controller.harmonics: expected a list of integers, got {h!r}")
        hs = tuple(h)
        for n in hs:
            check_int(n, "controller.harmonics", 1, 50)
        if not hs or len(set(hs)) != len(hs):
            raise ConfigError(
                f"controller.harmonics: expected a non-empty list of distinct integers, got {h!r}"
            )
        nyquist = math.pi * self.rate_hz
        if max(hs) * self.omega_b >= nyquist:
            raise ConfigError(
                f"controller.harmonics: {max(hs)} * omega_b = {max(hs) * self.omega_b:.1f} rad/s "
                f"is not below the Nyquist frequency {nyquist:.1f} rad/s"
            )
        object.__setattr__(self, "harmonics", tuple(int(n) for n in hs))

    @property
    def dt(self) -> float:
        """Controller sample period (s)."""
        return 1.0 / self.rate_hz

    @property
    def omegas(self) -> tuple[float, ...]:
        """The HDC branch frequencies ``n omega_b`` (rad/s)."""
        return tuple(n * self.omega_b for n in self.harmonics)


@dataclass(frozen=True)
class ConverterConfig:
    """The 12-bit converters: ADC on each displacement sensor, DAC on the command."""

    adc_bits: int = 12
    adc_full_scale: float = 5.0e-3
    dac_bits: int = 12
    dac_full_scale: float = 1000.0

    def __post_init__(self) -> None:
        check_int(self.adc_bits, "converters.adc_bits", 1, 16)
        check_int(self.dac_bits, "converters.dac_bits", 1, 16)
        check_positive(self.adc_full_scale, "converters.adc_full_scale")
        check_positive(self.dac_full_scale, "converters.dac_full_scale")


@dataclass(frozen=True)
class SensorConfig:
    """The displacement sensors: ``count`` lanes, each measuring Delta with white noise."""

    count: int = 3
    noise_std: float = 5.0e-6

    def __post_init__(self) -> None:
        check_int(self.count, "sensors.count", 1, 3)
        _nonneg(self.noise_std, "sensors.noise_std")


@dataclass(frozen=True)
class LoopConfig:
    """Everything the closed loop needs; ``plant_substeps`` plant steps per controller step."""

    plant: PlantConfig = field(default_factory=PlantConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    converters: ConverterConfig = field(default_factory=ConverterConfig)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    plant_substeps: int = 10

    def __post_init__(self) -> None:
        for name, kind in (
            ("plant", PlantConfig),
            ("controller", ControllerConfig),
            ("converters", ConverterConfig),
            ("sensors", SensorConfig),
        ):
            if not isinstance(getattr(self, name), kind):
                raise ConfigError(f"{name}: expected a {kind.__name__}")
        check_int(self.plant_substeps, "plant_substeps", 1, 1000)

    def replace(self, **changes: Any) -> LoopConfig:
        """A copy with sections or section fields replaced: ``replace(controller={"k_u": 0})``."""
        kw: dict[str, Any] = {}
        for key, value in changes.items():
            current = getattr(self, key, None)
            if dataclasses.is_dataclass(current) and isinstance(value, Mapping):
                kw[key] = dataclasses.replace(current, **value)  # type: ignore[type-var]
            else:
                kw[key] = value
        return dataclasses.replace(self, **kw)


def reference_config() -> LoopConfig:
    """The documented reference set (the module docstring lists it)."""
    return LoopConfig()


_SECTIONS: dict[str, type[Any]] = {
    "plant": PlantConfig,
    "controller": ControllerConfig,
    "converters": ConverterConfig,
    "sensors": SensorConfig,
}
_TOP_KEYS = ("system", *_SECTIONS, "plant_substeps")


class _Located:
    """A YAML value with the line it came from (1-based) and, for mappings, per-key children."""

    def __init__(self, node: yaml.Node | None, value: Any) -> None:
        self.line = node.start_mark.line + 1 if node is not None else 0
        self.value = value
        self.children: dict[str, _Located] = {}


def _locate(node: yaml.Node, source: str) -> _Located:
    constructor = yaml.constructor.SafeConstructor()
    if isinstance(node, yaml.MappingNode):
        loc = _Located(node, None)
        values: dict[str, Any] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                raise ScenarioError(
                    f"{source}:{key_node.start_mark.line + 1}: expected a plain key, got a "
                    f"{type(key_node).__name__}"
                )
            key = str(key_node.value)
            if key in loc.children:
                raise ScenarioError(
                    f"{source}:{key_node.start_mark.line + 1}: {key}: duplicate key (first "
                    f"given on line {loc.children[key].line}); give each field once"
                )
            child = _locate(value_node, source)
            child.line = key_node.start_mark.line + 1
            loc.children[key] = child
            values[key] = child.value
        loc.value = values
        return loc
    return _Located(node, constructor.construct_object(node, deep=True))


def _from_mapping(data: Mapping[str, Any]) -> _Located:
    loc = _Located(None, dict(data))
    for k, v in data.items():
        child = _from_mapping(v) if isinstance(v, Mapping) else _Located(None, v)
        loc.children[str(k)] = child
    return loc


def _where(source: str, line: int) -> str:
    return f"{source}:{line}" if line else source


def _check_scalar(kind: type[Any], name: str, value: Any, where: str) -> Any:
    """Check the YAML type of one field; the dataclass checks the range."""
    ftype = {f.name: f.type for f in dataclasses.fields(kind)}[name]
    section = {v: k for k, v in _SECTIONS.items()}[kind]
    label = f"{where}: {section}.{name}"
    if ftype in ("float", float):
        if isinstance(value, str) and _NUMBER.fullmatch(value.strip()):
            value = float(value)  # PyYAML reads 8.0e5 (no exponent sign) as a string
        if not _is_number(value):
            raise ScenarioError(f"{label}: expected a number, got {value!r}")
        return float(value)
    if ftype in ("int", int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{label}: expected an integer, got {value!r}")
        return value
    if ftype in ("bool", bool):
        if not isinstance(value, bool):
            raise ScenarioError(f"{label}: expected true or false, got {value!r}")
        return value
    if not isinstance(value, list | tuple) or not all(
        isinstance(v, int) and not isinstance(v, bool) for v in value
    ):
        raise ScenarioError(f"{label}: expected a list of integers, got {value!r}")
    return tuple(value)


def load_config(source: str | os.PathLike[str] | Mapping[str, Any]) -> LoopConfig:
    """Load a :class:`LoopConfig` from a YAML file (path) or an already parsed mapping.

    The document is a mapping with an optional ``system: paper`` (the reference set, the only
    known system) and optional sections ``plant``, ``controller``, ``converters``, ``sensors``
    and ``plant_substeps`` overriding it field by field. Unknown keys, wrong types and values out
    of range raise :class:`~triplex.errors.ScenarioError` or :class:`~triplex.errors.ConfigError`
    naming the file, the line, the field and what was expected.
    """
    if isinstance(source, Mapping):
        name = "<mapping>"
        root = _from_mapping(source)
    else:
        path = Path(source)
        name = str(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as e:
            raise ScenarioError(f"{name}: cannot read the configuration: {e}") from e
        try:
            node = yaml.compose(text, Loader=yaml.SafeLoader)
        except yaml.YAMLError as e:
            mark = getattr(e, "problem_mark", None)
            line = f":{mark.line + 1}" if mark is not None else ""
            problem = getattr(e, "problem", None) or str(e)
            raise ScenarioError(f"{name}{line}: invalid YAML: {problem}") from e
        if node is None:
            return reference_config()
        if not isinstance(node, yaml.MappingNode):
            raise ScenarioError(
                f"{name}:{node.start_mark.line + 1}: expected a mapping with keys "
                f"{', '.join(_TOP_KEYS)}"
            )
        root = _locate(node, name)
    return _build(root, name)


def _build(root: _Located, name: str) -> LoopConfig:
    for key, child in root.children.items():
        if key not in _TOP_KEYS:
            raise ScenarioError(
                f"{_where(name, child.line)}: unknown key {key!r}; known keys: "
                f"{', '.join(_TOP_KEYS)}"
            )
    system = root.children.get("system")
    if system is not None and system.value not in KNOWN_SYSTEMS:
        raise ScenarioError(
            f"{_where(name, system.line)}: system: unknown system {system.value!r}; known "
            f"systems: {', '.join(KNOWN_SYSTEMS)}"
        )
    base = reference_config()
    sections: dict[str, Any] = {}
    for section, kind in _SECTIONS.items():
        loc = root.children.get(section)
        current = getattr(base, section)
        if loc is None:
            sections[section] = current
            continue
        if not isinstance(loc.value, Mapping):
            raise ScenarioError(
                f"{_where(name, loc.line)}: {section}: expected a mapping of fields, got "
                f"{loc.value!r}"
            )
        known = [f.name for f in dataclasses.fields(kind)]
        overrides: dict[str, Any] = {}
        for key, child in loc.children.items():
            if key not in known:
                raise ScenarioError(
                    f"{_where(name, child.line)}: {section}: unknown key {key!r}; known keys: "
                    f"{', '.join(known)}"
                )
            overrides[key] = _check_scalar(kind, key, child.value, _where(name, child.line))
        try:
            sections[section] = dataclasses.replace(current, **overrides)
        except ConfigError as e:
            msg = str(e)
            line = loc.line
            for key, child in loc.children.items():
                if msg.startswith(f"{section}.{key}:"):
                    line = child.line
            raise type(e)(f"{_where(name, line)}: {msg}") from e
    substeps = root.children.get("plant_substeps")
    n_sub = base.plant_substeps
    if substeps is not None:
        if isinstance(substeps.value, bool) or not isinstance(substeps.value, int):
            raise ScenarioError(
                f"{_where(name, substeps.line)}: plant_substeps: expected an integer, got "
                f"{substeps.value!r}"
            )
        n_sub = substeps.value
    try:
        return LoopConfig(plant_substeps=n_sub, **sections)
    except ConfigError as e:
        line = substeps.line if substeps is not None else 0
        raise type(e)(f"{_where(name, line)}: {e}") from e

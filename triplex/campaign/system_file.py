"""A system file: the reference system with fields overridden, checked like a campaign.

:func:`system_from_text` validates the YAML against :class:`~triplex.campaign.schema.SystemFile`
and applies each section's overrides to :func:`triplex.system.config.reference_system` (the
sensor monitor and the servovalve follow the controller's rate); a value its configuration
refuses is one line naming the file, the YAML line and the field.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from triplex._yaml import load_yaml
from triplex.errors import ConfigError, ScenarioError
from triplex.system.config import SystemConfig, reference_system

from .messages import as_mapping as _mapping
from .messages import err as _err
from .messages import raise_validation as _raise_validation
from .messages import read_text as _read
from .schema import SYSTEM_SECTIONS, SystemFile

__all__ = ["load_system", "system_from_text"]


def load_system(path: str | Path) -> SystemConfig:
    """A system YAML (the reference system with fields overridden), checked like a campaign."""
    path = Path(path)
    return system_from_text(_read(path, "system file"), str(path))


def system_from_text(text: str, source: str) -> SystemConfig:
    """A :class:`SystemConfig` from the text of a system YAML (``source`` names it)."""
    data, lines = load_yaml(text, source)
    data = {} if data is None else _mapping(data, source, "system file")
    try:
        spec = SystemFile.model_validate(data)
    except ValidationError as e:
        _raise_validation(e, SystemFile, data, lines, source)
    system = reference_system()
    loop = system.loop
    try:
        for name in SYSTEM_SECTIONS:
            sec = getattr(spec, name)
            if sec is None:
                continue
            over = {k: _tuples(v) for k, v in sec.model_dump().items() if v is not None}
            try:
                if name in ("monitor", "servo", "health"):
                    system = dataclasses.replace(
                        system, **{name: dataclasses.replace(getattr(system, name), **over)}
                    )
                else:
                    loop = dataclasses.replace(
                        loop, **{name: dataclasses.replace(getattr(loop, name), **over)}
                    )
            except (ConfigError, ValueError) as e:
                raise _err(source, lines, _blame(name, over, str(e)), str(e)) from None
        servo: Any = getattr(spec, "servo", None)
        if servo is not None and servo.substeps is not None:
            loop = dataclasses.replace(loop, plant_substeps=servo.substeps)
        top = {
            k: v
            for k, v in spec.model_dump().items()
            if k not in SYSTEM_SECTIONS and k != "system" and v is not None
        }
        # the sensor monitor and the servovalve run at the controller's rate
        dt = loop.controller.dt
        if not math.isclose(dt, system.monitor.dt, rel_tol=1e-12):
            top["monitor"] = dataclasses.replace(system.monitor, dt=dt)
            top["servo"] = dataclasses.replace(system.servo, dt=dt)
        try:
            system = dataclasses.replace(system, loop=loop, **top)
        except (ConfigError, ValueError) as e:
            field = next((k for k in top if str(e).startswith(k)), None)
            path: list[Any] = [field] if field else []
            raise _err(source, lines, path, str(e)) from None
    except ScenarioError:
        raise
    return system


def _tuples(v: Any) -> Any:
    return tuple(v) if isinstance(v, list) else v


def _blame(section: str, over: Mapping[str, Any], msg: str) -> list[Any]:
    for k in over:
        if msg.startswith(k) or f"{section}.{k}" in msg or f" {k}:" in msg:
            return [section, k]
    return [section]

"""A campaign or system file's errors as one line: ``FILE:LINE: field.path: what was expected``.

:func:`raise_validation` turns pydantic's validation errors into that line (the field path as
the file spells it, the YAML line of the innermost key that exists, the expectation in words),
:func:`err` builds it for a check of triplex's own, :func:`read_text` and :func:`as_mapping` are
the two checks every file gets first (readable UTF-8 text; a mapping of fields).
"""

from __future__ import annotations

import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from faults.model import KINDS
from triplex._yaml import Lines, line_of
from triplex.errors import ScenarioError

from .schema import FAULT_MODELS, HarmonicSpec, ManoeuvreSpec

__all__ = ["as_mapping", "err", "fmt_path", "raise_validation", "read_text"]


def fmt_path(path: Sequence[Any]) -> str:
    return ".".join(str(p) for p in path) or "(top level)"


def _data_path(data: Any, loc: Sequence[Any]) -> list[Any]:
    """The path in the data of a pydantic error location (union tags dropped)."""
    out: list[Any] = []
    node = data
    for p in loc:
        if isinstance(node, Mapping) and p in node:
            out.append(p)
            node = node[p]
        elif isinstance(node, list) and isinstance(p, int) and 0 <= p < len(node):
            out.append(p)
            node = node[p]
        elif isinstance(node, Mapping | list):
            continue  # a union tag (the fault's plane and kind, a distribution's name)
        else:
            break
    return out


def _model_at(root: type[BaseModel], loc: Sequence[Any]) -> type[BaseModel] | None:
    """The model that holds the last element of ``loc`` (for the known keys of an extra)."""
    model: type[BaseModel] | None = root
    items = list(loc[:-1])
    i = 0
    while i < len(items) and model is not None:
        p = items[i]
        if isinstance(p, str) and (p, items[i + 1] if i + 1 < len(items) else None) in (
            FAULT_MODELS
        ):
            model = FAULT_MODELS[(p, items[i + 1])]
            i += 2
            continue
        if p == "harmonic":
            model = HarmonicSpec
        elif p == "manoeuvre":
            model = ManoeuvreSpec
        elif isinstance(p, str) and p in model.model_fields:
            ann = model.model_fields[p].annotation
            sub = [a for a in (ann, *typing.get_args(ann)) if _is_model(a)]
            if sub:
                model = sub[0]
        i += 1
    return model


def _is_model(a: Any) -> typing.TypeGuard[type[BaseModel]]:
    return isinstance(a, type) and issubclass(a, BaseModel)


def _message(err: Mapping[str, Any], root: type[BaseModel], data: Any) -> tuple[list[Any], str]:
    """``(data path, message)`` of one pydantic error."""
    loc = err["loc"]
    typ = err["type"]
    path = _data_path(data, loc)
    inp = err.get("input")
    if typ == "extra_forbidden":
        model = _model_at(root, loc)
        known = ", ".join(model.model_fields) if model is not None else "?"
        return path, f"unknown key {loc[-1]!r}; known keys: {known}"
    if typ == "missing":
        return [*path, loc[-1]], "required field is missing"
    if typ in ("union_tag_invalid", "union_tag_not_found", "fault"):
        node: Any = data
        for p in path:
            node = node[p]
        if not isinstance(node, Mapping):
            return path, f"{err['msg']}, got {node!r}"
        if (path and path[0] in ("faults",)) or (len(path) >= 2 and path[-2] == "grid"):
            plane = node.get("plane") if isinstance(node, Mapping) else None
            if plane not in KINDS:
                return [*path, "plane"], (
                    f"expected one of {', '.join(KINDS)}, got {plane!r}"
                    if plane is not None
                    else "required field is missing (sensor, controller, actuator or channel)"
                )
            kind = node.get("kind")
            if kind is None:
                return [*path, "kind"], "required field is missing"
            return [*path, "kind"], (
                f"unknown kind {kind!r} for plane {plane}; expected one of "
                f"{', '.join(KINDS[str(plane)])}"
            )
        if isinstance(node, Mapping) and "kind" in node:
            return [*path, "kind"], f"expected harmonic or manoeuvre, got {node['kind']!r}"
        return path, err["msg"]
    msg = str(err["msg"])
    for a, b in (
        ("Input should be a valid number", "expected a number"),
        ("Input should be a valid integer", "expected an integer"),
        ("Input should be a valid boolean", "expected true or false"),
        ("Input should be a valid string", "expected a string"),
        ("Input should be a valid list", "expected a list"),
        ("Input should be a valid dictionary", "expected a mapping"),
        ("Input should be ", "expected "),
        ("String should match pattern", "expected a string matching"),
        ("List should have", "expected"),
    ):
        if msg.startswith(a):
            msg = b + msg[len(a) :]
            break
    if typ == "string_pattern_mismatch" and "sensor|controller" in msg:
        msg = "expected plane.channel, e.g. sensor.2 (planes sensor, controller, actuator)"
    if inp is not None and not isinstance(inp, Mapping | list) and "got" not in msg:
        msg += f", got {inp!r}"
    return path, msg


def raise_validation(
    e: ValidationError,
    root: type[BaseModel],
    data: Any,
    lines: Lines,
    source: str,
    prefix: str = "",
) -> typing.NoReturn:
    errs = e.errors()
    # an unknown key first: a misspelt field also reads as a missing one
    errs.sort(key=lambda err: err["type"] != "extra_forbidden")
    path, msg = _message(errs[0], root, data)
    more = f" (and {len(errs) - 1} more error(s))" if len(errs) > 1 else ""
    line = line_of(lines, tuple(path))
    where = f"{source}:{line}" if line else source
    raise ScenarioError(f"{where}: {prefix}{fmt_path(path)}: {msg}{more}") from None


def err(source: str, lines: Lines, path: Sequence[Any], msg: str) -> ScenarioError:
    for head in (fmt_path(path), str(path[-1]) if path else ""):
        if head and msg.startswith(f"{head}: "):
            msg = msg[len(head) + 2 :]  # a configuration's message names its field already
            break
    line = line_of(lines, tuple(path))
    where = f"{source}:{line}" if line else source
    return ScenarioError(f"{where}: {fmt_path(path)}: {msg}")


def read_text(path: Path, what: str) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except OSError as e:
        raise ScenarioError(f"{path}: cannot read the {what}: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{path}: the {what} is not UTF-8 text") from None


def as_mapping(data: Any, source: str, what: str) -> dict[str, Any]:
    if data is None:
        raise ScenarioError(f"{source}: the {what} is empty; expected a mapping")
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}:1: expected a mapping of fields, got {type(data).__name__}")
    return data

"""Safe YAML with line numbers: plain data plus the line of every field, for error messages.

:func:`load_yaml` composes the document with PyYAML's safe loader (no tag other than the YAML
core schema's is ever constructed: ``!!python/object`` is an error, not an object), builds
plain Python data (dicts, lists, str, int, float, bool, None) and a map from each field's path
(``("faults", 0, "size")``) to its 1-based line. Duplicate keys are an error (PyYAML would keep
the last one silently), and so are aliases (``*name``): a campaign is plain data, and an alias
can loop or blow a small file up into gigabytes. A number written without a sign in its
exponent (``8.0e5``, which YAML 1.1 reads as a string) is read as a float, as YAML 1.2 does.

>>> data, lines = load_yaml("a: 1\\nb:\\n  - {c: 8.0e5}\\n", "x.yaml")
>>> data, lines[("b", 0, "c")]
({'a': 1, 'b': [{'c': 800000.0}]}, 3)
>>> try:
...     load_yaml("a: !!python/object:os.system {}\\n", "x.yaml")
... except ScenarioError as e:
...     print(e)
x.yaml:1: a: YAML tag !!python/object:os.system is not allowed (safe loader: plain values only)
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import yaml

from triplex.errors import ScenarioError

__all__ = ["Lines", "line_of", "load_yaml"]

Path = tuple[str | int, ...]
Lines = dict[Path, int]


class _Loader(yaml.SafeLoader):
    """The safe loader with YAML 1.2 floats (``1e5``, ``8.0e5``)."""


_FLOAT = re.compile(r"^[-+]?(?:\d[\d_]*(?:\.[\d_]*)?|\.\d[\d_]*)[eE][-+]?\d+$")
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))

_CORE_TAGS = {
    "tag:yaml.org,2002:" + t
    for t in ("null", "bool", "int", "float", "str", "map", "seq", "timestamp")
}


def _fmt(path: Path) -> str:
    return ".".join(str(p) for p in path) or "(top level)"


def _build(
    node: yaml.Node, path: Path, lines: Lines, source: str, seen: set[int] | None = None
) -> Any:
    line = node.start_mark.line + 1
    seen = set() if seen is None else seen
    if isinstance(node, yaml.MappingNode | yaml.SequenceNode):
        if id(node) in seen:  # composed once, referenced again: an alias
            raise ScenarioError(
                f"{source}:{lines.get(path, line)}: {_fmt(path)}: YAML aliases (*name) are "
                "not allowed; write the value out"
            )
        seen.add(id(node))
    lines.setdefault(path, line)
    if node.tag not in _CORE_TAGS:
        tag = node.tag.replace("tag:yaml.org,2002:", "!!")
        raise ScenarioError(
            f"{source}:{line}: {_fmt(path)}: YAML tag {tag} is not allowed (safe loader: "
            "plain values only)"
        )
    if isinstance(node, yaml.MappingNode):
        out: dict[str, Any] = {}
        for key_node, value_node in node.value:
            kline = key_node.start_mark.line + 1
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag not in _CORE_TAGS:
                raise ScenarioError(f"{source}:{kline}: {_fmt(path)}: expected a plain key")
            key = str(key_node.value)
            if key == "<<":
                raise ScenarioError(f"{source}:{kline}: {_fmt(path)}: merge keys are not allowed")
            if key in out:
                raise ScenarioError(
                    f"{source}:{kline}: {_fmt((*path, key))}: duplicate key (first given on "
                    f"line {lines[(*path, key)]}); give each field once"
                )
            lines[(*path, key)] = kline
            out[key] = _build(value_node, (*path, key), lines, source, seen)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_build(v, (*path, i), lines, source, seen) for i, v in enumerate(node.value)]
    try:
        return yaml.constructor.SafeConstructor.construct_object(_Loader(""), node)
    except yaml.YAMLError as e:  # e.g. a bad timestamp
        raise ScenarioError(f"{source}:{line}: {_fmt(path)}: {e}") from e


def load_yaml(text: str, source: str) -> tuple[Any, Lines]:
    """Parse ``text`` (named ``source`` in messages): ``(data, lines)``.

    Raises :class:`~triplex.errors.ScenarioError` ``"source:line: what"`` for a syntax error, a
    tag outside the YAML core schema, a complex or duplicate key, or an alias.
    """
    try:
        node = yaml.compose(text, Loader=_Loader)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = f":{mark.line + 1}" if mark is not None else ""
        problem = " ".join(str(getattr(e, "problem", None) or e).split())
        raise ScenarioError(f"{source}{line}: invalid YAML: {problem}") from e
    lines: Lines = {}
    if node is None:
        return None, lines
    return _build(node, (), lines, source), lines


def line_of(lines: Mapping[Path, int], path: Path) -> int:
    """The line of ``path``, or of its nearest parent that has one (0: unknown)."""
    p = tuple(path)
    while p:
        if p in lines:
            return lines[p]
        p = p[:-1]
    return lines.get((), 0)

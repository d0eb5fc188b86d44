"""mkdocs hook: the reference pages that are generated, never retyped.

A page that holds a marker line gets it replaced at build time (``on_page_markdown``):

- ``<!-- generated: campaign-schema -->``: every field of the campaign file and of the system
  file, from :func:`triplex.campaign.schema.json_schema` (the JSON Schema ``triplex schema``
  prints), with its type, range, default and description (units are in the descriptions);
- ``<!-- generated: exports PACKAGE -->``: a table of every name in ``PACKAGE.__all__`` (a
  package that re-exports), each linked to its entry in the module that defines it, with the
  first line of its docstring (read statically by Griffe, as mkdocstrings reads the code);
- ``<!-- generated: command-line -->``: every command and option of ``triplex``, from the
  argparse parser :func:`triplex.apps.cli._parser` (usage, description, each argument with its
  default and help, and the epilog, where examples and exit codes go).

So a field added to the schema or an option added to the parser is on the site at the next
build. The rest of each page (what surrounds the marker) is ordinary Markdown.
"""

from __future__ import annotations

import argparse
import json
import os
import re
from collections.abc import Iterator
from functools import cache
from pathlib import Path
from typing import Any

SCHEMA_MARKER = "<!-- generated: campaign-schema -->"
CLI_MARKER = "<!-- generated: command-line -->"
EXPORTS_MARKER = re.compile(r"<!-- generated: exports ([\w.]+) -->")
ROOT = Path(__file__).resolve().parents[2]

# ---------------------------------------------------------------------------------------------
# The campaign file, from its JSON Schema


_ROLE = re.compile(r":(?:py:)?[a-z]+:`~?([^`]+)`")
_CODE = re.compile(r"(`+[^`]*`+)")


def _cell(text: str) -> str:
    """``text`` safe in one Markdown table cell: one line, a reStructuredText role as code, a
    pipe escaped outside code spans (inside one, Python-Markdown keeps it in the cell)."""
    text = _ROLE.sub(lambda m: f"`{m.group(1)}`", text.replace("\n", " "))
    parts = _CODE.split(text)
    return "".join(p if i % 2 else p.replace("|", "\\|") for i, p in enumerate(parts))


def _anchor(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")


def _ref_name(ref: str) -> str:
    return ref.rsplit("/", 1)[-1]


def _type(s: dict[str, Any]) -> str:
    """The type of schema ``s`` in words, with links to the sections of referenced objects."""
    if "$ref" in s:
        name = _ref_name(s["$ref"])
        return f"[{name}](#{_anchor(name)})"
    if "const" in s:
        return f"`{json.dumps(s['const'])}`"
    if "enum" in s:
        values = [f"`{json.dumps(v)}`" for v in s["enum"]]
        return "one of " + ", ".join(values)
    for key in ("oneOf", "anyOf"):
        if key in s:
            options = [o for o in s[key] if o.get("type") != "null"]
            text = " or ".join(_type(o) for o in options)
            nullable = len(options) < len(s[key])
            return f"{text} or null" if nullable else text
    t = s.get("type")
    if t == "array":
        items = s.get("items", {})
        inner = _type(items) if items else "any"
        n_min, n_max = s.get("minItems"), s.get("maxItems")
        if n_min is not None and n_min == n_max:
            return f"list of {n_min} {inner}"
        return f"list of {inner}"
    if t == "object":
        extra = s.get("additionalProperties")
        if isinstance(extra, dict):
            return f"mapping of string to {_type(extra)}"
        return "mapping"
    if isinstance(t, list):
        return " or ".join(t)
    return str(t) if t else "any"


def _range(s: dict[str, Any]) -> str:
    """The bounds on schema ``s`` (and on the non-null branch of an optional value)."""
    parts: list[str] = []
    for key in ("anyOf", "oneOf"):
        for o in s.get(key, []):
            if o.get("type") != "null":
                parts.append(_range(o))
    marks = [
        ("minimum", ">="),
        ("exclusiveMinimum", ">"),
        ("maximum", "<="),
        ("exclusiveMaximum", "<"),
    ]
    for key, sign in marks:
        if key in s:
            parts.append(f"{sign} {s[key]:g}" if isinstance(s[key], float) else f"{sign} {s[key]}")
    if "minLength" in s:
        parts.append(f"length >= {s['minLength']}")
    if "maxLength" in s:
        parts.append(f"length <= {s['maxLength']}")
    if "pattern" in s:
        parts.append(f"matches `{s['pattern']}`")
    if "items" in s and isinstance(s["items"], dict):
        inner = _range(s["items"])
        if inner:
            parts.append(f"each {inner}")
    if s.get("type") == "array" and "minItems" in s and s.get("minItems") != s.get("maxItems"):
        parts.append(f"at least {s['minItems']} item(s)")
    if isinstance(s.get("additionalProperties"), dict):
        inner = _range(s["additionalProperties"])
        if inner:
            parts.append(f"each value {inner}")
    return ", ".join(p for p in parts if p)


def _default(name: str, s: dict[str, Any], required: set[str]) -> str:
    if name in required:
        return "required"
    if "default" in s:
        return f"`{json.dumps(s['default'])}`"
    return ""


def _refs(s: Any) -> Iterator[str]:
    """Every ``$ref`` in ``s``, in the order they appear."""
    if isinstance(s, dict):
        for k, v in s.items():
            if k == "$ref":
                yield _ref_name(v)
            else:
                yield from _refs(v)
    elif isinstance(s, list):
        for v in s:
            yield from _refs(v)


def _object_table(s: dict[str, Any]) -> list[str]:
    required = set(s.get("required", []))
    rows = [
        "| field | type | default | range | description |",
        "| --- | --- | --- | --- | --- |",
    ]
    for name, prop in s.get("properties", {}).items():
        cells = (
            f"`{name}`",
            _type(prop),
            _default(name, prop, required),
            _range(prop),
            prop.get("description", ""),
        )
        rows.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    if s.get("additionalProperties") is False:
        return [*rows, "", "Unknown keys are refused."]
    return rows


def _section(name: str, s: dict[str, Any], level: int) -> list[str]:
    title = s.get("title", name)
    out = [f"{'#' * level} {name} {{#{_anchor(name)}}}", ""]
    if title != name:
        out += [f"*{title}*", ""]
    if s.get("description"):
        out += [_ROLE.sub(lambda m: f"`{m.group(1)}`", s["description"]), ""]
    if "properties" in s:
        out += [*_object_table(s), ""]
    else:
        out += [f"Type: {_type(s)}.", ""]
    return out


def _reachable(start: Any, defs: dict[str, Any], seen: list[str]) -> list[str]:
    """Definitions reachable from ``start``, breadth first, that are not in ``seen`` yet."""
    order: list[str] = []
    queue = list(_refs(start))
    while queue:
        name = queue.pop(0)
        if name in seen or name in order or name not in defs:
            continue
        order.append(name)
        queue += list(_refs(defs[name]))
    return order


def schema_markdown(schema: dict[str, Any]) -> str:
    """The reference of the campaign file (and of the system file) from its JSON Schema.

    Objects come in the order a reader meets them: the campaign's fields, then each object they
    refer to (breadth first, in the order of the fields), then the system file and its objects,
    then anything defined but not referred to.
    """
    defs: dict[str, Any] = schema.get("$defs", {})
    out = _section("Campaign", schema, 2)
    seen = ["SystemFile"]
    for name in _reachable(schema.get("properties", {}), defs, seen):
        seen.append(name)
        out += _section(name, defs[name], 3)
    if "SystemFile" in defs:
        out += _section("SystemFile", defs["SystemFile"], 2)
        for name in _reachable(defs["SystemFile"], defs, seen):
            seen.append(name)
            out += _section(name, defs[name], 3)
    left = [k for k in defs if k not in seen]
    if left:
        out += ["## Other definitions", ""]
        for name in left:
            out += _section(name, defs[name], 3)
    return "\n".join(out).rstrip() + "\n"


# ---------------------------------------------------------------------------------------------
# The command line, from its argparse parser


def _subcommands(parser: argparse.ArgumentParser) -> list[tuple[str, str, argparse.ArgumentParser]]:
    """``(name, help, parser)`` of every subcommand, in the order they were added."""
    out = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help or "" for a in action._choices_actions}
            for name, sub in action.choices.items():
                out.append((name, helps.get(name, ""), sub))
    return out


def _argument_rows(parser: argparse.ArgumentParser) -> list[str]:
    rows = ["| argument | value | default | what |", "| --- | --- | --- | --- |"]
    n = 0
    for a in parser._actions:
        if isinstance(a, argparse._HelpAction | argparse._SubParsersAction):
            continue
        if a.help == argparse.SUPPRESS:
            continue
        names = ", ".join(f"`{o}`" for o in a.option_strings) or f"`{a.metavar or a.dest}`"
        if a.nargs == 0:
            value = ""
        elif a.choices is not None:
            value = " \\| ".join(f"`{c}`" for c in a.choices)
        else:
            value = f"`{a.metavar or a.dest.upper()}`" if a.option_strings else ""
            if a.nargs in ("+", "*"):
                value = (value + " " if value else "") + "one or more"
            elif a.nargs == argparse.REMAINDER:
                value = "the rest of the line"
        default = a.default
        if a.nargs == 0 or default is None or default == [] or not a.option_strings:
            shown = ""
        else:
            shown = f"`{default}`"
        rows.append("| " + " | ".join((names, value, _cell(shown), _cell(a.help or ""))) + " |")
        n += 1
    return rows if n else []


def _prose_or_text(text: str) -> list[str]:
    """A description as a paragraph, or as a text block if it is laid out in lines."""
    if "\n" in text.strip():
        return ["```text", text.strip("\n"), "```", ""]
    return [text, ""]


def cli_markdown(parser: argparse.ArgumentParser) -> str:
    """Every command of ``parser`` with its usage, arguments, description and epilog."""
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"  # the usage lines wrap the same on every machine
    try:
        out = [
            "## triplex {#the-triplex-command}",
            "",
            "```text",
            parser.format_usage().strip(),
            "```",
            "",
        ]
        if parser.description:
            out += _prose_or_text(parser.description)
        out += [*_argument_rows(parser), ""]
        if parser.epilog:
            out += ["```text", parser.epilog.strip(), "```", ""]
        for name, help_, sub in _subcommands(parser):
            out += [f"## triplex {name}", "", help_[:1].upper() + help_[1:] + ".", ""]
            out += ["```text", sub.format_usage().strip(), "```", ""]
            if sub.description and sub.description.strip(" .").lower() != help_.strip(" .").lower():
                out += _prose_or_text(sub.description)
            rows = _argument_rows(sub)
            if rows:
                out += [*rows, ""]
            if sub.epilog:
                out += ["```text", sub.epilog.strip(), "```", ""]
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old
    return "\n".join(out).rstrip() + "\n"


# ---------------------------------------------------------------------------------------------
# A package's re-exports


@cache
def _loader() -> Any:
    import griffe

    loader = griffe.GriffeLoader(search_paths=[str(ROOT)])
    for name in ("faults", "triplex"):
        loader.load(name)
    loader.resolve_aliases(external=False)
    return loader


def exports_markdown(package: str) -> str:
    """A table of ``package.__all__``: each name linked to where it is defined and documented.

    A name whose defining module does not export it (it is public only through ``package``) is
    rendered below the table, so that every public name has its entry.
    """
    loader = _loader()
    pkg = loader.modules_collection[package]
    rows = ["| name | defined in | what |", "| --- | --- | --- |"]
    here: list[str] = []
    for name in [str(n) for n in (pkg.exports or [])]:
        obj = pkg.members[name]
        target = obj.final_target if obj.is_alias else obj
        path, module = target.path, target.module
        private = any(p.startswith("_") and not p.startswith("__") for p in path.split("."))
        exported = target.name in [str(n) for n in (module.exports or [])]
        if name.startswith("__") or private:
            link = f"`{name}`"
        elif exported:
            link = f"[`{name}`][{path}]"
        else:
            link = f"[`{name}`][{path}] (below)"
            here.append(path)
        doc = target.docstring.value.strip().splitlines()[0] if target.docstring else ""
        rows.append(f"| {link} | `{module.path}` | {_cell(doc)} |")
    out = "\n".join(rows) + "\n"
    for path in here:
        out += (
            f"\n::: {path}\n    options:\n      heading_level: 3\n      show_root_full_path: true\n"
        )
    return out


# ---------------------------------------------------------------------------------------------
# The hook


def on_page_markdown(markdown: str, **kwargs: Any) -> str:
    """Replace each marker line by what it stands for."""
    if SCHEMA_MARKER in markdown:
        from triplex.campaign.schema import json_schema

        markdown = markdown.replace(SCHEMA_MARKER, schema_markdown(json_schema()))
    if CLI_MARKER in markdown:
        from triplex.apps.cli import _parser

        markdown = markdown.replace(CLI_MARKER, cli_markdown(_parser()))
    markdown = EXPORTS_MARKER.sub(lambda m: exports_markdown(m.group(1)), markdown)
    return markdown

r"""A Griffe extension: render triplex's prose docstrings as Markdown without editing them.

The docstrings are plain prose in reStructuredText habits (``double backticks``, ``:func:`name```
roles, ``::`` before an indented literal block, ``>>>`` doctests, and in four modules a title
underlined with dashes). No docstring style of mkdocstrings matches that (Google and NumPy look
for sections the docstrings do not have, Sphinx for ``:param:`` fields), so mkdocs.yml sets
``docstring_style: null`` (the docstring is one Markdown text) and this extension adapts the
RST habits to Markdown at load time, in memory: the source files are never touched.

- ``:func:`x```, ``:class:`x```, ... become links to ``x``'s entry: the name is resolved as
  Sphinx does (a member of the object or of one of its parents, else an absolute path) and
  written as an *optional* autorefs cross-reference, which renders as plain code, with no
  warning (``mkdocs build --strict`` fails on a warning), when ``x`` has no entry on the site
  (a private module, a name not exported); an unknown name stays code;
- a run of ``>>>``/``...`` lines and their output becomes a fenced ``pycon`` block;
- a paragraph ending in ``::`` ends in ``:`` (the indented block after it is already a Markdown
  code block);
- ``][`` in prose becomes ``]\[`` (``y[PAIRS[p][0]]`` is an index, not a Markdown reference
  link: read as one, it is an unresolved cross-reference);
- a title underlined with ``---`` or ``===`` becomes a bold line (a Markdown heading there would
  enter the page's table of contents beside the objects' own headings);
- a NumPy-style entry (a line ``name:`` or ``a, b:`` followed by lines indented under it, as
  under a ``Parameters`` title) becomes a list item ``- `name`: text`` (indented, Markdown would
  read its text as a code block).

And a name a module exports (``__all__``) that has no docstring gets a one-line one saying so,
so that mkdocs.yml can hide the undocumented attributes of classes (``show_if_no_docstring:
false``) while every public name still has its entry.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:py:)?(?:func|class|mod|meth|data|attr|exc|obj|const):`(~?)([^`]+)`")
_CODE_SPAN = re.compile(r"(``.*?``|`[^`]*`)")
_UNDERLINE = re.compile(r"^[ \t]*(-{3,}|={3,})[ \t]*$")
_ENTRY = re.compile(r"^([A-Za-z_][\w]*(?:, *[A-Za-z_][\w]*)*):\s*$")


def _doctests(lines: list[str]) -> list[str]:
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.lstrip().startswith(">>>"):
            indent = line[: len(line) - len(line.lstrip())]
            block = []
            while i < len(lines) and lines[i].strip() and lines[i].startswith(indent):
                block.append(lines[i][len(indent) :])
                i += 1
            if out and out[-1].strip():
                out.append("")
            out += [f"{indent}```pycon", *(indent + b for b in block), f"{indent}```"]
            if i < len(lines) and lines[i].strip():
                out.append("")
            continue
        out.append(line)
        i += 1
    return out


def _brackets(line: str) -> str:
    """``line`` with ``][`` outside code spans escaped."""
    parts = _CODE_SPAN.split(line)
    return "".join(p if i % 2 else p.replace("][", "]\\[") for i, p in enumerate(parts))


def _entries(lines: list[str]) -> list[str]:
    """NumPy-style ``name:`` entries with their indented text as list items."""
    out: list[str] = []
    i = 0
    while i < len(lines):
        m = _ENTRY.match(lines[i])
        if m and i + 1 < len(lines) and lines[i + 1].startswith("    "):
            body = []
            i += 1
            while i < len(lines) and lines[i].startswith("    "):
                body.append(lines[i].strip())
                i += 1
            names = ", ".join(f"``{n.strip()}``" for n in m.group(1).split(","))
            out.append(f"- {names}: " + " ".join(body))
            continue
        out.append(lines[i])
        i += 1
    return out


def _find(obj: Any, name: str) -> Any:
    """What ``name`` (as a role writes it) names, seen from ``obj``: a member of ``obj`` or of
    one of its parents (the way Sphinx resolves a relative name), or an absolute path; None."""
    name = name.removesuffix("()")
    scope = obj
    while scope is not None:
        try:
            return scope[name]
        except (KeyError, ValueError, AttributeError, griffe.GriffeError):
            scope = scope.parent
    try:
        return obj.modules_collection[name]
    except (KeyError, ValueError, AttributeError, griffe.GriffeError):
        return None


def _role(obj: Any, tilde: str, name: str) -> str:
    """A role as a link: an optional cross-reference (autorefs renders it as plain code, with no
    warning, when the target has no entry on the site), or code if the name is unknown."""
    shown = name.rsplit(".", 1)[-1] if tilde else name
    found = None if obj is None else _find(obj, name)
    if found is None:
        return f"``{shown}``"
    path = found.path
    if found.is_alias:
        try:
            path = found.final_target.path
        except (griffe.AliasResolutionError, griffe.CyclicAliasError):
            pass
    return f'<autoref identifier="{path}" optional><code>{shown}</code></autoref>'


def to_markdown(text: str, obj: Any = None) -> str:
    """The docstring ``text`` of ``obj`` with its reStructuredText habits in Markdown."""
    text = _ROLE.sub(lambda m: _role(obj, m.group(1), m.group(2)), text)
    lines = _entries(text.splitlines())
    out: list[str] = []
    for line in lines:
        if _UNDERLINE.match(line) and out and out[-1].strip():
            out[-1] = f"**{out[-1].strip()}**"
            continue
        if line.rstrip().endswith("::") and not line.strip() == "::":
            line = line.rstrip()[:-1]
        if not line.startswith("    ") and not line.lstrip().startswith(">>>"):
            line = _brackets(line)
        out.append(line)
    return "\n".join(_doctests(out))


def _objects(obj: Any) -> Any:
    """``obj`` and every object defined under it (aliases left out: they are rendered from
    their targets)."""
    yield obj
    for member in obj.members.values():
        if not member.is_alias:
            yield from _objects(member)


NO_DOCSTRING = "(No docstring yet: see the source of ``{module}``.)"


class ProseDocstrings(griffe.Extension):
    """Rewrite every docstring of a package with :func:`to_markdown` once the package is loaded
    (so that a role can name any object of it); give an exported name without a docstring the
    line :data:`NO_DOCSTRING`."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        for obj in _objects(pkg):
            if obj.docstring is not None:
                obj.docstring.value = to_markdown(obj.docstring.value, obj)

    def on_module_members(self, *, mod: griffe.Module, **kwargs: Any) -> None:
        for name in mod.exports or ():
            member = mod.members.get(str(name))
            if member is None or member.is_alias or member.docstring is not None:
                continue
            text = NO_DOCSTRING.format(module=mod.path)
            member.docstring = griffe.Docstring(text, parent=member)

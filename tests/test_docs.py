"""The documentation site (docs/, mkdocs.yml): every example on it runs and says what it prints.

- every ```python block of docs/**/*.md runs, each in a fresh namespace; where a ``print(...)``
  line is followed by a ``# `` line, the printed lines must be exactly those comments; every
  ``test_*`` function a block defines is then called (a tutorial's tests are run, not only
  defined);
- every ```yaml block is a campaign that :func:`triplex.campaign.plan.load_plan` accepts, or a
  system file (```yaml title="system file"```) that :func:`triplex.campaign.plan.load_system`
  accepts; no other kind of YAML block is allowed;
- every ``triplex ...`` command in a ```bash block parses with the real parser;
- every module of triplex and faults with an ``__all__`` (not private) has a ``::: module``
  directive on an API page, every package that re-exports has its exports table, and every API
  page is in the nav;
- the generated reference pages list every schema field and every command-line option.

The site itself is built with warnings as errors by ``.ci/run`` (``mkdocs build --strict``), not
here (10 s of CPU, 24-43 s wall on the shared 2-core machine). This file: 18.6 s of CPU, 72 s wall
at a load average of 12 on 2 cores (``time python -m pytest -q tests/test_docs.py``); most of it
is the simulations of the tutorials' blocks.
"""

from __future__ import annotations

import ast
import contextlib
import functools
import importlib.util
import io
import re
import shlex
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
FENCE = re.compile(r"^```([\w-]*)([^\n]*)\n(.*?)^```[ \t]*$", re.S | re.M)
SYSTEM_FILE = 'title="system file"'


def _blocks(lang: str) -> list[tuple[str, str, str]]:
    """``(id, info, body)`` of every fenced block of ``lang`` in the docs, ``id`` = file:line."""
    out = []
    for page in sorted(DOCS.rglob("*.md")):
        text = page.read_text()
        for m in FENCE.finditer(text):
            if m.group(1) == lang:
                line = text.count("\n", 0, m.start()) + 1
                out.append((f"{page.relative_to(DOCS)}:{line}", m.group(2).strip(), m.group(3)))
    return out


def _expected(code: str) -> list[str] | None:
    """The ``# `` lines right after each ``print(`` line (a print in a loop: one per pass), or
    None if the block states no output."""
    lines = code.splitlines()
    out = []
    for i, line in enumerate(lines):
        if line.lstrip().startswith("print("):
            j = i + 1
            while j < len(lines) and lines[j].startswith("# "):
                out.append(lines[j][2:])
                j += 1
    return out or None


PYTHON = _blocks("python")
YAML = _blocks("yaml")
BASH = _blocks("bash")


def test_the_docs_have_examples_of_each_kind() -> None:
    # the tutorials' blocks: if the extraction breaks, this fails rather than testing nothing
    assert len(PYTHON) >= 10 and len(YAML) >= 6 and len(BASH) >= 6


@pytest.mark.parametrize(("where", "info", "code"), PYTHON, ids=[b[0] for b in PYTHON])
def test_python_block_runs_and_prints_what_it_says(where: str, info: str, code: str) -> None:
    namespace: dict[str, Any] = {"__name__": "__docs__"}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, where, "exec"), namespace)
        for name, fn in list(namespace.items()):
            if name.startswith("test_") and callable(fn):
                fn()
    expected = _expected(code)
    if expected is not None:
        assert out.getvalue().splitlines() == expected


@pytest.mark.parametrize(("where", "info", "text"), YAML, ids=[b[0] for b in YAML])
def test_yaml_block_is_a_valid_campaign_or_system_file(
    where: str, info: str, text: str, tmp_path: Path
) -> None:
    from triplex.campaign.plan import load_plan, load_system

    f = tmp_path / "block.yaml"
    f.write_text(text)
    if info == SYSTEM_FILE:
        load_system(f)
    else:
        assert info == "", f"{where}: a yaml block is a campaign, or says {SYSTEM_FILE}"
        plan = load_plan(f)
        assert plan.runs >= 1


def _triplex_commands(body: str) -> list[list[str]]:
    """Every ``triplex ...`` command of a shell block (``&&``, ``|`` and ``;`` split it)."""
    out = []
    for raw in body.splitlines():
        line = raw.split(" #", 1)[0].strip().removeprefix("$ ")
        for part in re.split(r"&&|\|\||[|;]", line):
            words = shlex.split(part.strip())
            if words[:1] == ["triplex"]:
                out.append(words[1:])
    return out


def test_bash_blocks_name_triplex_commands() -> None:
    assert sum(len(_triplex_commands(b)) for _, _, b in BASH) >= 8


@pytest.mark.parametrize(("where", "info", "body"), BASH, ids=[b[0] for b in BASH])
def test_bash_block_triplex_commands_parse(where: str, info: str, body: str) -> None:
    from triplex.apps.cli import _parser

    for argv in _triplex_commands(body):
        if argv[:1] == ["bench"]:  # the benchmark suite parses its own arguments
            continue
        try:
            _parser().parse_args(argv)
        except SystemExit as e:
            pytest.fail(f"{where}: triplex {shlex.join(argv)}: exit {e.code}")


# ---------------------------------------------------------------------------------------------
# The API reference covers every public name


def _public_modules() -> dict[str, list[str]]:
    """``module -> __all__`` for every module of triplex and faults that has one and is not
    private (no path component starting with ``_``, ``__init__`` aside), read statically."""
    out = {}
    for pkg in ("triplex", "faults"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            if any(p.startswith("_") for p in parts):
                continue
            tree = ast.parse(path.read_text())
            for node in tree.body:
                targets = [node.target] if isinstance(node, ast.AnnAssign) else []
                targets += node.targets if isinstance(node, ast.Assign) else []
                if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
                    assert node.value is not None
                    out[".".join(parts)] = list(ast.literal_eval(node.value))
    return out


def _api_pages() -> dict[str, str]:
    return {str(p.relative_to(DOCS)): p.read_text() for p in sorted((DOCS / "api").glob("*.md"))}


def test_every_module_with_an_all_has_its_api_entry() -> None:
    modules = _public_modules()
    assert {"triplex", "faults", "triplex.sensors.glrt", "triplex.campaign.schema"} <= set(modules)
    pages = "\n".join(_api_pages().values())
    directives = set(re.findall(r"^::: ([\w.]+)", pages, re.M))
    missing = sorted(m for m in modules if m not in directives)
    assert missing == [], f"modules with __all__ but no ::: directive in docs/api/: {missing}"
    unknown = sorted(d for d in directives if importlib.util.find_spec(d) is None)
    assert unknown == []


def test_every_package_that_reexports_has_its_exports_table() -> None:
    pages = "\n".join(_api_pages().values())
    for module in _public_modules():
        init = ROOT / module.replace(".", "/") / "__init__.py"
        if init.exists():
            assert f"<!-- generated: exports {module} -->" in pages, module


def test_every_api_page_and_every_page_is_in_the_nav() -> None:
    import yaml

    nav = yaml.safe_load((ROOT / "mkdocs.yml").read_text())

    def files(entry: Any) -> list[str]:
        if isinstance(entry, str):
            return [entry]
        if isinstance(entry, list):
            return [f for e in entry for f in files(e)]
        return [f for v in entry.values() for f in files(v)]

    listed = files(nav["nav"])
    pages = sorted(str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md"))
    assert sorted(listed) == pages


def test_every_exported_name_has_a_docstring_to_render() -> None:
    # mkdocs.yml hides objects without a docstring (show_if_no_docstring: false, so that the
    # undocumented attributes of classes stay out); docs/hooks/griffe_prose.py gives every
    # exported name without one a line saying so. Load the code as the site does and check.
    import griffe

    extensions = griffe.load_extensions(f"{DOCS / 'hooks' / 'griffe_prose.py'}:ProseDocstrings")
    loader = griffe.GriffeLoader(search_paths=[str(ROOT)], extensions=extensions)
    for name in ("faults", "triplex"):
        loader.load(name)
    loader.resolve_aliases(external=False)
    undocumented = []
    for module, names in _public_modules().items():
        mod = loader.modules_collection[module]
        for name in names:
            obj = mod.members[name]
            target = obj.final_target if obj.is_alias else obj
            if target.docstring is None or not target.docstring.value.strip():
                undocumented.append(f"{module}.{name}")
    assert undocumented == []


def test_the_exports_tables_resolve_every_name() -> None:
    generate = _hook()
    for module, names in _public_modules().items():
        if not (ROOT / module.replace(".", "/") / "__init__.py").exists():
            continue
        table = generate.exports_markdown(module)
        for name in names:
            assert re.search(rf"^\| \[?`{re.escape(name)}`", table, re.M), (module, name)


# ---------------------------------------------------------------------------------------------
# The generated reference pages


@functools.cache
def _hook() -> Any:
    """docs/hooks/generate.py, loaded once (its Griffe loader is cached with it)."""
    spec = importlib.util.spec_from_file_location("docs_generate", DOCS / "hooks" / "generate.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_campaign_file_reference_lists_every_schema_field() -> None:
    from triplex.campaign.schema import json_schema

    schema = json_schema()
    text = _hook().schema_markdown(schema)
    sections = re.split(r"^#+ ", text, flags=re.M)
    by_name = {s.split(" ", 1)[0]: s for s in sections if s}
    objects = {"Campaign": schema, **schema["$defs"]}
    for name, obj in objects.items():
        assert name in by_name, name
        for field in obj.get("properties", {}):
            assert f"| `{field}` |" in by_name[name], (name, field)
    duration = re.search(r"^\| `duration` \|.*$", by_name["Campaign"], re.M)
    assert duration is not None
    assert duration.group(0) == "| `duration` | number | `2.0` | > 0, <= 3600 | s |"


def test_the_command_line_reference_lists_every_option() -> None:
    import argparse

    from triplex.apps.cli import _parser

    parser = _parser()
    text = _hook().cli_markdown(parser)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    top = text.split("\n## triplex ", 1)[0]  # the program's own section, before its commands
    sections = {"": top, **{n: text.split(f"## triplex {n}\n", 1)[1] for n in sub.choices}}
    for name, p in [("", parser), *sub.choices.items()]:
        section = sections[name].split("\n## ", 1)[0]
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                continue
            if isinstance(action, argparse._HelpAction) or action.help == argparse.SUPPRESS:
                continue
            shown = action.option_strings or [action.metavar or action.dest]
            for opt in shown:
                assert f"`{opt}`" in section, (name, opt)


def test_the_readme_builds_the_site_as_ci_does() -> None:
    readme = (ROOT / "README.md").read_text()
    command = "pip install '.[docs]' && mkdocs build --strict"
    assert f"```bash\n{command}\n```" in readme
    assert command in (ROOT / ".ci" / "run").read_text().splitlines()


def test_the_readme_links_to_pages_that_exist() -> None:
    readme = (ROOT / "README.md").read_text()
    links = re.findall(r"\(docs/([\w/.-]+\.md)(?:#[\w-]+)?\)", readme)
    assert len(links) >= 8
    for link in links:
        assert (DOCS / link).is_file(), link

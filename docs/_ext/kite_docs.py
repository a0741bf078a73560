"""Sphinx glue for kite_env's documentation.

Two things, both for kite_env's and agents' own names only:

* Gymnasium-style Markdown docstrings. Gymnasium writes an environment's class docstring in
  Markdown (``## Description``, ``## Action Space``, ... with pipe tables and single-backtick
  code), and ``TidalKiteEnv`` follows it. autodoc parses docstrings as reStructuredText, so a
  docstring with a ``## `` heading line is translated first (``autodoc-process-docstring``):
  ``## Title`` becomes a rubric, a pipe table a ``list-table``, ```code``` a literal, a ``|`` in
  prose an escaped bar. reST roles (``:func:`...```) and ````literals```` pass through. Other
  docstrings are reST already and are left alone.
* Re-exported names. Every object is documented once, in the module that defines it
  (``ignore-module-all``), but code and pages name many of them where users import them:
  ``kite_env.TidalKiteEnv``, ``kite_env.envs.TidalKiteEnv``, ``agents.FigureEightController``.
  ``missing-reference`` imports such a name and, if the object it is is documented under its
  defining module's name, links there. A name that imports nothing, or an object documented
  nowhere, still warns. A short name is tried as the module (or class) it is written in sees
  it, as Python would: ``:class:`Trajectory``` in a module that imports ``Trajectory``.
* Napoleon and prose. Napoleon reads the first line of a data, attribute or property docstring
  as ``type: description``; here those lines are prose with colons, so napoleon's version of
  those (and only those) is replaced by the docstring as written.
"""

from __future__ import annotations

import importlib
import re

from sphinx.util.nodes import make_refnode

OWN_PACKAGES = ("kite_env", "agents")

HEADING = re.compile(r"^#{2,6}\s+(.*?)\s*#*\s*$")
TABLE_RULE = re.compile(r"^\|?\s*:?-{3,}:?\s*(\|\s*:?-{3,}:?\s*)*\|?\s*$")
# reST role, reST literal, or a Markdown code span (in that order: the first two pass through)
INLINE = re.compile(r"(:[\w:.-]+:`[^`]*`)|(``.+?``)|`([^`]+)`", re.DOTALL)


def _inline(text: str) -> str:
    """Markdown code spans to reST literals; ``|`` outside code escaped (reST substitutions)."""
    out, pos = [], 0
    for m in INLINE.finditer(text):
        out.append(text[pos:m.start()].replace("|", r"\|"))
        if m.group(3) is not None:
            code = m.group(3).strip()
            out.append(f"``{code}``" if code else m.group(0))
        else:
            out.append(m.group(0))
        pos = m.end()
    out.append(text[pos:].replace("|", r"\|"))
    return "".join(out)


def _cells(line: str) -> list[str]:
    body = line.strip()
    if body.startswith("|"):
        body = body[1:]
    if body.endswith("|"):
        body = body[:-1]
    cells, current, in_code = [], [], False
    for ch in body:                                   # a | inside a code span is not a separator
        if ch == "`":
            in_code = not in_code
        if ch == "|" and not in_code:
            cells.append("".join(current).strip())
            current = []
        else:
            current.append(ch)
    cells.append("".join(current).strip())
    return cells


def _table(rows: list[list[str]], indent: str) -> list[str]:
    width = max(len(r) for r in rows)
    out = [f"{indent}.. list-table::", f"{indent}   :header-rows: 1", ""]
    for row in rows:
        row = row + [""] * (width - len(row))
        for j, cell in enumerate(row):
            text = _inline(cell) if cell else ""
            out.append(f"{indent}   {'* -' if j == 0 else '  -'} {text}".rstrip())
    out.append("")
    return out


def is_markdown(lines: list[str]) -> bool:
    return any(HEADING.match(line) for line in lines)


def markdown_to_rst(lines: list[str]) -> list[str]:
    """The Markdown subset of a Gymnasium env docstring as reST lines. Inline code is converted a
    paragraph at a time, as a code span may run over a line break."""
    out: list[str] = []
    prose: list[str] = []

    def flush():
        if prose:
            out.extend(_inline("\n".join(prose)).split("\n"))
            prose.clear()

    i = 0
    while i < len(lines):
        line = lines[i]
        heading = HEADING.match(line)
        stripped = line.lstrip()
        if heading:
            flush()
            out += [f".. rubric:: {_inline(heading.group(1))}", ""]
            i += 1
        elif stripped.startswith("|") and i + 1 < len(lines) and TABLE_RULE.match(lines[i + 1].strip()):
            flush()
            indent = line[: len(line) - len(stripped)]
            rows = [_cells(line)]
            i += 2
            while i < len(lines) and lines[i].lstrip().startswith("|"):
                rows.append(_cells(lines[i]))
                i += 1
            if out and out[-1].strip():
                out.append("")
            out += _table(rows, indent)
        elif not stripped:
            flush()
            out.append(line)
            i += 1
        else:
            prose.append(line)
            i += 1
    flush()
    return out


PROSE_KINDS = ("attribute", "data", "property")
_ORIGINAL: dict[tuple[str, str], list[str]] = {}


def process_docstring(app, what, name, obj, options, lines):
    """Before napoleon (priority 400 < its 500): Markdown to reST, and a copy of a data,
    attribute or property docstring for :func:`restore_prose`."""
    if name.split(".")[0] not in OWN_PACKAGES:
        return
    if is_markdown(lines):
        lines[:] = markdown_to_rst(lines)
    if what in PROSE_KINDS:
        _ORIGINAL[what, name] = list(lines)


def restore_prose(app, what, name, obj, options, lines):
    """After napoleon (priority 600): a data, attribute or property docstring as written.

    Napoleon reads such a docstring's first line as ``type: description``; here those lines are
    prose with colons ("The middle of the table's speed range: where ..."), which it would split
    into a bogus type and the rest. Class, function and module docstrings keep napoleon's
    sections ("Arguments:")."""
    original = _ORIGINAL.pop((what, name), None)
    if original is not None:
        lines[:] = original


def _candidates(node) -> list[str]:
    """The full names a reference may mean: itself, and a short name as the module (or class)
    it is written in sees it (``:class:`Trajectory``` in a module that imports ``Trajectory``)."""
    target = node.get("reftarget", "").lstrip(".~")
    module, cls = node.get("py:module"), node.get("py:class")
    out = [target]
    if module and module.split(".")[0] in OWN_PACKAGES and target.split(".")[0] not in OWN_PACKAGES:
        if cls:
            out.append(f"{module}.{cls}.{target}")
        out.append(f"{module}.{target}")
    return out


def _canonical(target: str) -> str | None:
    """``module.qualname`` of the object ``target`` names, if it is one of ours and imports."""
    parts = target.split(".")
    for i in range(len(parts) - 1, 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        if isinstance(obj, type(importlib)):
            return obj.__name__
        module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
        if module and qualname and module.split(".")[0] in OWN_PACKAGES:
            return f"{module}.{qualname}"
        return None
    return None


def resolve_reexport(app, env, node, contnode):
    if node.get("refdomain") != "py":
        return None
    domain = env.get_domain("py")
    for target in _candidates(node):
        if target.split(".")[0] not in OWN_PACKAGES:
            continue
        canonical = _canonical(target)
        entry = domain.objects.get(canonical) if canonical else None
        if entry is not None:
            return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode,
                                canonical)
    return None


def setup(app):
    app.connect("autodoc-process-docstring", process_docstring, priority=400)
    app.connect("autodoc-process-docstring", restore_prose, priority=600)
    app.connect("missing-reference", resolve_reexport)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}

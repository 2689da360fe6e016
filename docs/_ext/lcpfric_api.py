"""The API pages: one module per page, its ``__all__`` as the page's contents.

``.. api-module:: lcpfric.layout`` writes the module's docstring, a summary table of every
name in its ``__all__`` and the full description of each name the page is the home of. A
name's home is one API page (``conf.api_modules``): the page of the module that defines it,
or else of the nearest package above that module which exports it (``lcpfric.fem`` for
``lcpfric.fem.body.Body``). A name a module only re-exports (``lcpfric.LCP``) appears in its
table, linked to its home, and is described once. A reference to another name of a described
class or function (``lcpfric.LCP``, ``lcpfric.stepping.path.Path``) resolves to its
description.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import warnings
from functools import cache

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.ext import autosummary
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles


def _exports(modname: str) -> list[str]:
    return list(getattr(importlib.import_module(modname), "__all__", []))


@cache
def _assigns(modname: str) -> frozenset[str]:
    """The names a module's source assigns at top level (where a piece of data is defined)."""
    mod = importlib.import_module(modname)
    tree = ast.parse(inspect.getsource(mod))
    names = set()
    for node in tree.body:
        targets = node.targets if isinstance(node, ast.Assign) else (
            [node.target] if isinstance(node, ast.AnnAssign) else [])
        for t in targets:
            names.update(n.id for n in ast.walk(t) if isinstance(n, ast.Name))
    return frozenset(names)


def home(modname: str, name: str, pages: list[str]) -> str:
    """The API page (a module name) that describes ``modname.name``."""
    obj = getattr(importlib.import_module(modname), name)
    exporters = [p for p in pages
                 if name in _exports(p) and getattr(importlib.import_module(p), name) is obj]
    if inspect.isclass(obj) or inspect.isroutine(obj):
        defined = obj.__module__
    else:
        defined = next((p for p in exporters if name in _assigns(p)), max(exporters, key=len))
    above = [p for p in exporters if defined == p or defined.startswith(p + ".")]
    # the defining module, else the nearest package above it, else the exporter whose name
    # shares the longest prefix with the defining module
    if above:
        return max(above, key=len)
    return max(exporters, key=lambda p: (len(_common(p, defined)), -len(p), p))


def _common(a: str, b: str) -> list[str]:
    out = []
    for x, y in zip(a.split("."), b.split("."), strict=False):
        if x != y:
            break
        out.append(x)
    return out


def _relative(where: str, name: str, modname: str) -> str:
    """An autosummary entry for ``where.name`` on the page of ``modname`` (autosummary wants
    the names inside the current module relative to it)."""
    if where == modname:
        return name
    if where.startswith(modname + "."):
        return f"~{where.removeprefix(modname + '.')}.{name}"
    return f"~{where}.{name}"


def _directive(obj) -> str:
    if inspect.isclass(obj):
        return "autoexception" if issubclass(obj, BaseException) else "autoclass"
    if inspect.isroutine(obj):
        return "autofunction"
    return "autodata"


# a piece of data whose repr is longer is described without its value (a registry, a table)
MAX_VALUE = 100


class ApiModule(SphinxDirective):
    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        modname = self.arguments[0]
        pages = self.config.api_modules
        if modname not in pages:
            raise self.error(f"{modname} is not one of conf.api_modules")
        mod = importlib.import_module(modname)
        names = _exports(modname)
        lines = [f".. automodule:: {modname}", ""]
        if names:
            lines += [".. rubric:: Contents", "", ".. autosummary::", "   :nosignatures:", ""]
            lines += [f"   {_relative(home(modname, n, pages), n, modname)}" for n in names]
            lines.append("")
        for n in names:
            if home(modname, n, pages) != modname:
                continue
            obj = getattr(mod, n)
            kind = _directive(obj)
            lines += [f".. {kind}:: {modname}.{n}"]
            if kind in ("autoclass", "autoexception"):
                lines += ["   :members:"]
                if obj.__bases__ != (object,):
                    lines += ["   :show-inheritance:"]
            elif kind == "autodata" and len(repr(obj)) > MAX_VALUE:
                lines += ["   :no-value:"]
            lines.append("")
        node = nodes.container()
        nested_parse_with_titles(self.state, StringList(lines, source=modname), node)
        return node.children


@cache
def _described(pages: tuple[str, ...]) -> dict[int, str]:
    """The full name each described class and function is described under, by identity."""
    out = {}
    for p in pages:
        mod = importlib.import_module(p)
        for n in _exports(p):
            obj = getattr(mod, n)
            if inspect.isclass(obj) or inspect.isroutine(obj):
                out.setdefault(id(obj), f"{home(p, n, list(pages))}.{n}")
    return out


def _lookup(parts: list[str]):
    """The object a dotted name of lcpfric stands for, or None."""
    if parts[0] != "lcpfric":
        return None
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


@cache
def _by_short_name(pages: tuple[str, ...]) -> dict[str, list[str]]:
    out = {}
    for full in sorted(set(_described(pages).values())):
        out.setdefault(full.rsplit(".", 1)[-1], []).append(full)
    return out


def _resolve_alias(app, env, node, contnode):
    """Resolve a reference to another name of a described object: a re-export
    (``lcpfric.LCP``), the defining module's name (``lcpfric.stepping.path.Path``), a name
    the docstring's module imports (``LCP.passes``), or a short name only one described
    class or function has (``ModelError``)."""
    if node.get("refdomain") != "py":
        return None
    pages = tuple(app.config.api_modules)
    target = node["reftarget"].lstrip(".~")
    described = _described(pages)
    context = node.get("py:module")
    candidates = []
    for prefix in ([context] if context else []) + [None]:
        parts = ([*prefix.split(".")] if prefix else []) + target.split(".")
        for i in range(len(parts), 0, -1):
            name = described.get(id(_lookup(parts[:i])))
            if name is not None:
                candidates.append(".".join([name, *parts[i:]]))
                break
    head, _, rest = target.partition(".")
    short = _by_short_name(pages).get(head, [])
    if len(short) == 1:
        candidates.append(".".join([short[0], *([rest] if rest else [])]))
    domain = env.get_domain("py")
    for new in candidates:
        found = domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], new,
                                    node, contnode)
        if found is not None:
            return found
    return None


def _numpydoc_warnings_to_sphinx() -> None:
    """numpydoc reports a docstring it cannot parse (an unknown section, a bad underline) as a
    Python warning, once per line of numpydoc, which ``-W`` does not see: make each one a
    Sphinx warning."""
    log = logging.getLogger("numpydoc")
    warnings.filterwarnings("always", category=UserWarning, module=r"numpydoc(\.|$)")
    previous = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, UserWarning) and "numpydoc" in filename:
            log.warning("%s", message, type="numpydoc")
        else:
            previous(message, category, filename, lineno, file, line)

    warnings.showwarning = show


def setup(app):
    _numpydoc_warnings_to_sphinx()
    # a summary is a docstring's first sentence; the docstrings cite equations as
    # "eq. (43)", which does not end one
    autosummary.WELL_KNOWN_ABBREVIATIONS = (*autosummary.WELL_KNOWN_ABBREVIATIONS, "eq.")
    app.add_config_value("api_modules", [], "env")
    app.add_directive("api-module", ApiModule)
    app.connect("missing-reference", _resolve_alias)
    return {"parallel_read_safe": True, "parallel_write_safe": True}

"""The package's structure: every module imports on its own, no private name crosses a
package boundary, and the block layout of eq. (43) is written in one module only.

Checked from the source files (``ast``, ``re``) and, for the imports, in a fresh interpreter,
so that the result depends neither on what other tests imported nor on their order.
"""

from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PKG = ROOT / "lcpfric"
# modules that are scripts: importing them runs them (``python -m lcpfric``)
SCRIPTS = {"lcpfric.__main__"}


def _files() -> list[Path]:
    return sorted(p for p in PKG.rglob("*.py") if "__pycache__" not in p.parts)


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_package(module: str) -> bool:
    return (ROOT.joinpath(*module.split(".")) / "__init__.py").is_file()


def _package_of(path: Path) -> str:
    """The package a file belongs to: the directory holding it (an ``__init__.py`` belongs to
    its own package); lcpfric's top-level modules are the package ``lcpfric``."""
    return ".".join(path.parent.relative_to(ROOT).parts)


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _where(path: Path, node: ast.AST) -> str:
    return f"{path.relative_to(ROOT)}:{node.lineno}"


# --------------------------------------------------------------------------- imports
_IMPORT_EACH = """
import importlib, json, sys, traceback
out, missing = {}, {}
for name in json.loads(sys.argv[1]):
    for m in [m for m in sys.modules if m == "lcpfric" or m.startswith("lcpfric.")]:
        del sys.modules[m]
    try:
        importlib.import_module(name)
    except ModuleNotFoundError as e:
        if e.name and e.name.split(".")[0] != "lcpfric":  # an optional dependency
            missing[name] = e.name
            continue
        out[name] = f"ModuleNotFoundError: {e}"
    except BaseException as e:
        tb = traceback.extract_tb(e.__traceback__)
        frames = [f"{f.filename}:{f.lineno}" for f in tb if "/lcpfric/" in f.filename]
        out[name] = f"{type(e).__name__}: {e} (via {' -> '.join(frames[-4:])})"
print(json.dumps([out, missing]))
"""


def test_every_module_imports_on_its_own():
    """Each module imported first, in an interpreter where no lcpfric module is loaded yet
    (the package's modules are dropped from ``sys.modules`` before each): an import cycle
    shows up as an ImportError for the module that starts it. A module whose optional
    dependency is not installed here is left unchecked."""
    names = [m for m in map(_module, _files()) if m not in SCRIPTS]
    assert len(names) > 10
    proc = subprocess.run([sys.executable, "-c", _IMPORT_EACH, json.dumps(names)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    failed, missing = json.loads(proc.stdout.strip().splitlines()[-1])
    if missing:
        print("not checked, an optional dependency is missing:", missing)
    assert not failed, "modules that do not import on their own:\n" + "\n".join(
        f"  {name}: {msg}" for name, msg in failed.items())


# --------------------------------------------------------------------------- private names
def _imported(path: Path, node: ast.AST) -> list[tuple[str, str]]:
    """``(module, name)`` pairs an import statement takes, absolute (``name`` is ``""`` for
    a plain ``import a.b``)."""
    if isinstance(node, ast.Import):
        return [(a.name, "") for a in node.names]
    if node.level:
        base = _module(path).split(".")
        if path.name != "__init__.py":
            base = base[:-1]
        base = base[:len(base) - (node.level - 1)]
        module = ".".join(base + ([node.module] if node.module else []))
    else:
        module = node.module or ""
    return [(module, a.name) for a in node.names]


def _owner(module: str, name: str) -> tuple[str, list[str]]:
    """The package that owns what is imported, and the private parts of its path below it."""
    parts = module.split(".")
    owner = module if _is_package(module) else ".".join(parts[:-1])
    below = [] if owner == module else parts[-1:]
    if name:
        below.append(name)
    return owner, [p for p in below if _private(p)]


def test_no_private_name_crosses_a_package():
    """``from ..backends._qp_driver import x`` or ``from .._segment import y`` in another
    package than the one that owns them: a private module or name is that package's own."""
    bad = []
    for path in _files():
        mine = _package_of(path)
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, (ast.Import, ast.ImportFrom)):
                continue
            for module, name in _imported(path, node):
                if module != "lcpfric" and not module.startswith("lcpfric."):
                    continue
                owner, private = _owner(module, name)
                # a private package on the way down from the common parent (lcpfric._x.y
                # seen from lcpfric.fem) is private to that parent
                common = os.path.commonprefix([owner.split("."), mine.split(".")])
                private += [p for p in owner.split(".")[len(common):] if _private(p)]
                if owner != mine and private:
                    what = f"{module}{'.' + name if name else ''}"
                    bad.append(f"  {_where(path, node)}: {what} (package {mine} imports "
                               f"private {', '.join(private)} of package {owner})")
    assert not bad, "private names imported across packages:\n" + "\n".join(bad)


# --------------------------------------------------------------------------- block layout
LAYOUT_OWNER = PKG / "layout.py"
# 3 k / 2 k offsets into the blocks of eq. (43) (w = (P, T+, D_T−, ...)); not 0.2 * k or 12 * k
BLOCK_OFFSET = re.compile(r"(?<![\w.])(?:3 \* k|2 \* k)\b")


def test_block_offsets_are_written_only_in_the_layout_module():
    """``3 * k`` and ``2 * k`` (the offsets of the blocks of eq. (43)) occur only in
    ``lcpfric/layout.py``, the module that owns the layout."""
    bad = []
    for path in _files():
        if path == LAYOUT_OWNER:
            continue
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if BLOCK_OFFSET.search(line):
                bad.append(f"  {path.relative_to(ROOT)}:{i}: {line.strip()}")
    assert not bad, (f"{len(bad)} lines outside lcpfric/layout.py compute the block layout "
                     "(3 * k, 2 * k):\n" + "\n".join(bad))


# --------------------------------------------------------------------------- lazy imports
# optional packages that only their own backends, studies or figures use
HEAVY = ("qpsolvers", "osqp", "clarabel", "proxsuite", "cvxpy", "highspy", "pandas",
         "matplotlib", "dask", "distributed", "skfem", "meshio")

_LOADED_AFTER = """
import json, sys
exec(sys.argv[1])
print(json.dumps(sorted({m.split(".")[0] for m in sys.modules} & set(json.loads(sys.argv[2])))))
"""


def _heavy_loaded_after(code: str) -> list[str]:
    proc = subprocess.run([sys.executable, "-c", _LOADED_AFTER, code, json.dumps(HEAVY)],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_import_loads_no_optional_package():
    """``import lcpfric`` and ``import lcpfric.cli`` (what ``python -m lcpfric`` runs before
    any command) load none of the optional packages, each in a fresh interpreter."""
    for code in ("import lcpfric", "import lcpfric.cli"):
        assert _heavy_loaded_after(code) == [], code


def test_import_loads_no_lcpfric_module_before_use():
    """``import lcpfric`` loads no module of its own until a name is asked for; then the
    name's module comes in (and a submodule is reached as an attribute)."""
    code = ("import lcpfric, sys; before = sorted(m for m in sys.modules if "
            "m.startswith('lcpfric.')); lcpfric.Status; lcpfric.testing; "
            "assert 'lcpfric.solution' in sys.modules and 'lcpfric.testing' in sys.modules; "
            "assert before == [], before")
    assert _heavy_loaded_after(code) == []


def test_a_lemke_solve_loads_no_optional_package():
    """Checking a registry backend's name and solving with Lemke (what ``lcpfric run
    --backend lemke`` and ``lcpfric solve`` do) import no QP package: qpsolvers, which
    imports every solver it finds, is imported only to list or use its own solvers."""
    code = ("import lcpfric; from lcpfric.backends import require_backend; "
            "require_backend('lemke'); "
            "sol = lcpfric.solve(lcpfric.LCP([[2.0, 1.0], [1.0, 2.0]], [-5.0, -6.0])); "
            "assert sol.found")
    assert _heavy_loaded_after(code) == []

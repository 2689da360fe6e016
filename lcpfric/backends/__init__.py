"""The backend registry: one table from names to modules, imported lazily.

A backend is a module with one function::

    solve(lcp: LCP, *, tol: float, max_iter: int | None, warm_start, **native) -> BackendResult

(numbered contract)

1. It translates ``tol`` into its own settings and never decides ``found``: it reports the
   point it computed and its own claim (``Status``); :func:`solve` certifies it.
2. ``warm_start`` is ``None``, a previous :class:`~lcpfric.Solution` or whatever the backend
   documents (for Lemke, a boolean basis); a backend that cannot use it ignores it.
3. Native options (``**native``) pass through untouched.
4. It raises nothing for a failed solve (that is a ``Status``); exceptions are bugs.

Names of the form ``"qpsolvers:<solver>"`` reach any solver qpsolvers reports as installed.
A callable passed as ``backend`` is used as the backend function itself (the escape hatch).
"""

from __future__ import annotations

import importlib
import importlib.util
import time
from collections.abc import Callable
from dataclasses import dataclass

from ..errors import BackendNotFound, InputError
from ..lcp import LCP
from ..solution import BackendResult, Solution, certify

__all__ = ["available_backends", "solve", "backend_info", "BACKENDS"]


@dataclass(frozen=True)
class Entry:
    module: str
    requires: tuple[str, ...]  # importable top-level modules the backend needs
    extra: str | None  # the pip extra that brings them
    summary: str


BACKENDS: dict[str, Entry] = {
    "lemke": Entry("lcpfric.backends.lemke", (), None,
                   "complementary pivoting, lexicographic, warm-startable (numpy/scipy)"),
    "osqp": Entry("lcpfric.backends.osqp_", ("osqp",), "qp", "OSQP (ADMM) on QP formulations"),
    "clarabel": Entry("lcpfric.backends.clarabel_", ("clarabel",), "qp",
                      "Clarabel (interior point) on QP formulations"),
    "proxqp": Entry("lcpfric.backends.proxqp", ("proxsuite",), "qp",
                    "ProxSuite ProxQP (augmented Lagrangian) on QP formulations"),
    "cvxpy": Entry("lcpfric.backends.cvxpy_", ("cvxpy",), "cvxpy",
                   "cvxpy model of the same convex problems (reference)"),
}
QPSOLVERS_PREFIX = "qpsolvers:"
_QPSOLVERS_MODULE = "lcpfric.backends.qpsolvers_"


def _have(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def _installed(entry: Entry) -> bool:
    return _have(entry.module) and all(_have(m) for m in entry.requires)


def _qpsolvers_names() -> list[str]:
    if not (_have("qpsolvers") and _have(_QPSOLVERS_MODULE)):
        return []
    import qpsolvers

    return [QPSOLVERS_PREFIX + s for s in sorted(qpsolvers.available_solvers)]


def available_backends() -> list[str]:
    """Names of the backends that are installed here, ``"lemke"`` first."""
    return [n for n, e in BACKENDS.items() if _installed(e)] + _qpsolvers_names()


def backend_info() -> list[dict]:
    """One row per known backend: name, installed, extra, summary."""
    rows = [
        dict(name=n, installed=_installed(e), extra=e.extra, summary=e.summary)
        for n, e in BACKENDS.items()
    ]
    rows += [dict(name=n, installed=True, extra="qp", summary="through qpsolvers")
             for n in _qpsolvers_names()]
    return rows


def _resolve(name: str) -> tuple[Callable[..., BackendResult], dict]:
    if name.startswith(QPSOLVERS_PREFIX):
        solver = name[len(QPSOLVERS_PREFIX):]
        if name not in _qpsolvers_names():
            raise BackendNotFound(
                f"backend {name!r}: qpsolvers solver {solver!r} is not installed here; "
                f"installed backends: {available_backends()}; "
                "`pip install 'lcpfric[qp]'` brings qpsolvers and its solvers"
            )
        return importlib.import_module(_QPSOLVERS_MODULE).solve, {"solver": solver}
    entry = BACKENDS.get(name)
    if entry is None or not _installed(entry):
        why = "unknown" if entry is None else "not installed"
        hint = (f"; `pip install 'lcpfric[{entry.extra}]'` brings it"
                if entry is not None and entry.extra else "")
        raise BackendNotFound(
            f"backend {name!r} is {why}; installed backends: {available_backends()}{hint}"
        )
    return importlib.import_module(entry.module).solve, {}


def solve(
    lcp,
    backend: str | Callable[..., BackendResult] = "lemke",
    *,
    tol: float = 1e-10,
    max_iter: int | None = None,
    warm_start=None,
    **native,
) -> Solution:
    """Solve ``lcp`` with ``backend`` and certify the result.

    Parameters
    ----------
    lcp : LCP or ContactProblem
        A ``ContactProblem`` is turned into its LCP of eq. (43)–(44) first.
    backend : str or callable
        A name from :func:`available_backends`, or a backend function.
    tol : float
        The certificate's tolerance (``Solution.found`` iff the residuals pass it); each
        backend also translates it into its own stopping settings.
    max_iter, warm_start, **native
        See each backend's docstring.

    Returns
    -------
    Solution
        With ``found`` decided by the residuals, never by the backend's flag alone.
    """
    if not isinstance(lcp, LCP):
        if hasattr(lcp, "lcp") and callable(lcp.lcp):
            lcp = lcp.lcp()
        else:
            raise InputError(f"lcp: expected an LCP or a ContactProblem, got {type(lcp).__name__}")
    if not (tol > 0):
        raise InputError(f"tol: must be > 0, got {tol!r}")
    if max_iter is not None and max_iter < 1:
        raise InputError(f"max_iter: must be ≥ 1, got {max_iter!r}")
    if callable(backend):
        fn, fixed, label = backend, {}, getattr(backend, "__name__", "custom")
    else:
        fn, fixed = _resolve(backend)
        label = backend
    t0 = time.perf_counter()
    result = fn(lcp, tol=tol, max_iter=max_iter, warm_start=warm_start, **fixed, **native)
    wall = time.perf_counter() - t0
    sol = certify(lcp, result, tol=tol, backend=label)
    sol.extras.setdefault("wall_time", wall)
    return sol

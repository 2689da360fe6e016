"""The backend registry: one table from names to modules, imported lazily.

A backend is a module with one function::

    solve(lcp: LCP, *, tol: float, max_iter: int | None, warm_start,
          time_limit: float, **native) -> BackendResult

(numbered contract)

1. It translates ``tol`` into its own settings and never decides ``found``: it reports the
   point it computed and its own claim (``Status``); :func:`solve` certifies it.
2. ``warm_start`` is ``None``, a previous :class:`~lcpfric.Solution` or whatever the backend
   documents (for Lemke, a boolean basis); a backend that cannot use it ignores it.
3. Native options (``**native``) pass through untouched; an option the backend or its
   solver does not know raises :class:`~lcpfric.InputError` naming it.
4. It raises nothing for a failed solve (that is a ``Status``); exceptions are bugs.
5. It stops within about ``time_limit`` seconds (``math.inf``: no limit), returning
   ``Status.TIME_LIMIT`` with the best point it has; ``max_iter`` bounds its work.

Names of the form ``"qpsolvers:<solver>"`` reach any solver qpsolvers reports as installed.
A callable passed as ``backend`` is used as the backend function itself (the escape hatch).
"""

from __future__ import annotations

import functools
import importlib
import importlib.util
import inspect
import time
from collections.abc import Callable
from dataclasses import dataclass

from ..errors import BackendNotFound, InputError
from ..lcp import LCP
from ..solution import BackendResult, Solution, certify

__all__ = ["available_backends", "solve", "backend_info", "BACKENDS", "default_time_limit"]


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


def default_time_limit(n: int) -> float:
    """The time limit of a solve of size ``n`` when none is given: 10 s plus 2 µs per entry
    of ``M`` (12 s at n = 1000, 83 s at n = 6000). A solve that needs more is not an
    interactive call; one that makes no progress stops in seconds instead of running on."""
    return 10.0 + 2e-6 * float(n) ** 2


def _check_time_limit(time_limit, n: int) -> float:
    if time_limit is None:
        return default_time_limit(n)
    try:
        t = float(time_limit)
    except (TypeError, ValueError):
        raise InputError(f"time_limit: expected seconds (a number > 0), got {time_limit!r}") \
            from None
    if not t > 0:  # also rejects NaN
        raise InputError(f"time_limit: must be > 0 seconds (math.inf: no limit), got {t!r}")
    return t


@functools.lru_cache(maxsize=256)
def _signature(fn) -> tuple[frozenset, bool, tuple]:
    """``(names, takes **kwargs, keyword-only options)`` of a backend function (cached: an
    inspection costs 0.1 ms, as much as a warm re-solve of a small problem)."""
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return frozenset(), True, ()
    var = any(p.kind is p.VAR_KEYWORD for p in params.values())
    options = tuple(sorted(p for p, v in params.items() if v.kind is v.KEYWORD_ONLY
                           and p not in ("tol", "max_iter", "warm_start", "time_limit")))
    return frozenset(params), var, options


def _accepts(fn, name: str) -> bool:
    """Whether ``fn`` names the keyword ``name`` in its signature."""
    return name in _signature(fn)[0]


def _check_native(fn, label: str, native: dict) -> None:
    """Options a backend function names explicitly are checked here (a typo gets an
    InputError naming it and the valid ones); a backend that forwards ``**native`` to its
    solver checks them itself (contract item 3)."""
    names, var, options = _signature(fn)
    if var:
        return
    unknown = sorted(set(native) - names)
    if unknown:
        raise InputError(f"backend {label!r}: unknown option(s) {unknown}; its options are "
                         f"{list(options)}")


def solve(
    lcp,
    backend: str | Callable[..., BackendResult] = "lemke",
    *,
    tol: float = 1e-10,
    max_iter: int | None = None,
    warm_start=None,
    time_limit: float | None = None,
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
    time_limit : float, optional
        Seconds; the backend stops about then with ``Status.TIME_LIMIT`` and the best point
        it has. Default :func:`default_time_limit` of the size; ``math.inf`` for none.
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
    limit = _check_time_limit(time_limit, lcp.n)
    if callable(backend):
        fn, fixed, label = backend, {}, getattr(backend, "__name__", "custom")
    else:
        fn, fixed = _resolve(backend)
        label = backend
    _check_native(fn, label, native)
    if _accepts(fn, "time_limit"):  # a user's backend function may not know the limit
        fixed = dict(fixed, time_limit=limit)
    t0 = time.perf_counter()
    result = fn(lcp, tol=tol, max_iter=max_iter, warm_start=warm_start, **fixed, **native)
    wall = time.perf_counter() - t0
    sol = certify(lcp, result, tol=tol, backend=label)
    sol.extras.setdefault("wall_time", wall)
    return sol

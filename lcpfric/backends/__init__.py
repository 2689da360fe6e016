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

Each entry declares what its backend can do (:class:`Capabilities`, :func:`capabilities`), so
that callers decide by capability, not by name: e.g. the stepper predicts each step's basis
only for a backend whose solutions carry one to pivot from (``returns_basis``).
"""

from __future__ import annotations

import dataclasses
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
from ._inner import check_time_limit
from .native import tol_floor

__all__ = ["available_backends", "solve", "backend_info", "BACKENDS", "default_time_limit",
           "Capabilities", "capabilities", "require_backend", "Entry", "QPSOLVERS_PREFIX"]

BackendFunction = Callable[..., BackendResult]


@dataclass(frozen=True)
class Capabilities:
    """What a backend can do, declared by its registry entry (or by a backend function's
    ``capabilities`` attribute).

    Attributes
    ----------
    returns_basis : bool
        Its :class:`~lcpfric.Solution` carries a complementary basis (``sol.basis``) that a
        solve warm-started from it pivots from (Lemke). A QP backend's polished answer may
        also name a basis, but its warm start reuses the native solver, not that basis.
    needs_convex : bool
        It solves convex formulations only (a nonconvex QP is ``Status.NONCONVEX``).
    warm_start : bool
        It accepts a previous ``Solution`` as ``warm_start`` and uses it.
    accuracy : bool
        It takes the ``accuracy=`` setting (:data:`lcpfric.backends.qp.ACCURACY`).
    tol_floor : float or None
        The smallest inner tolerance its native settings are given
        (:mod:`lcpfric.backends.native`); a certificate ``tol`` below it is reached only
        through the polish. 0.0: no floor (pivoting, exact up to round-off); None: unknown
        (a solver run on its own defaults, or a backend function that does not say).
    """

    returns_basis: bool = False
    needs_convex: bool = False
    warm_start: bool = False
    accuracy: bool = False
    tol_floor: float | None = None

    def as_dict(self) -> dict[str, object]:
        return dataclasses.asdict(self)


def _qp(solver: str) -> Capabilities:
    """A QP backend whose inner tolerance reaches ``solver``'s floor."""
    return Capabilities(needs_convex=True, warm_start=True, accuracy=True,
                        tol_floor=tol_floor(solver))


LEMKE = Capabilities(returns_basis=True, warm_start=True, tol_floor=0.0)
#: What a backend function that declares nothing is assumed to do: return no basis to pivot
#: from, take no ``accuracy``, make no use of a warm start, at an unknown floor.
UNDECLARED = Capabilities()


@dataclass(frozen=True)
class Entry:
    module: str
    requires: tuple[str, ...]  # importable top-level modules the backend needs
    extra: str | None  # the pip extra that brings them
    summary: str
    capabilities: Capabilities = UNDECLARED


BACKENDS: dict[str, Entry] = {
    "lemke": Entry("lcpfric.backends.lemke", (), None,
                   "complementary pivoting, lexicographic, warm-startable (numpy/scipy)", LEMKE),
    "osqp": Entry("lcpfric.backends.osqp_", ("osqp",), "qp", "OSQP (ADMM) on QP formulations",
                  _qp("osqp")),
    "clarabel": Entry("lcpfric.backends.clarabel_", ("clarabel",), "qp",
                      "Clarabel (interior point) on QP formulations", _qp("clarabel")),
    "proxqp": Entry("lcpfric.backends.proxqp", ("proxsuite",), "qp",
                    "ProxSuite ProxQP (augmented Lagrangian) on QP formulations", _qp("proxqp")),
    "cvxpy": Entry("lcpfric.backends.cvxpy_", ("cvxpy",), "cvxpy",
                   "cvxpy model of the same convex problems (reference)",
                   _qp("clarabel")),  # its default solver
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


def capabilities(backend: str | BackendFunction) -> Capabilities:
    """What ``backend`` can do: a registry name, a ``"qpsolvers:<solver>"`` name (whether
    installed or not: the declaration does not import anything) or a backend function (its
    ``capabilities`` attribute, else :data:`UNDECLARED`). An unknown name raises
    :class:`~lcpfric.BackendNotFound`."""
    if callable(backend):
        caps = getattr(backend, "capabilities", None)
        return caps if isinstance(caps, Capabilities) else UNDECLARED
    if isinstance(backend, str) and backend.startswith(QPSOLVERS_PREFIX):
        return _qp(backend[len(QPSOLVERS_PREFIX):])
    entry = BACKENDS.get(backend) if isinstance(backend, str) else None
    if entry is None:
        raise _not_found(backend)
    return entry.capabilities


def backend_info() -> list[dict]:
    """One row per known backend: name, installed, extra, summary, and its
    :class:`Capabilities` (one key per field)."""
    rows = [
        dict(name=n, installed=_installed(e), extra=e.extra, summary=e.summary,
             **e.capabilities.as_dict())
        for n, e in BACKENDS.items()
    ]
    rows += [dict(name=n, installed=True, extra="qp", summary="through qpsolvers",
                  **capabilities(n).as_dict())
             for n in _qpsolvers_names()]
    return rows


def _not_found(name: object, what: str = "backend") -> BackendNotFound:
    """The one error for a backend that cannot be used here: unknown or not installed, the
    installed ones listed, and the pip extra that brings it where there is one."""
    entry = BACKENDS.get(name) if isinstance(name, str) else None
    qps = isinstance(name, str) and name.startswith(QPSOLVERS_PREFIX)
    if qps:
        why = f"not installed (qpsolvers solver {name[len(QPSOLVERS_PREFIX):]!r})"
        extra: str | None = "qp"
    else:
        why = "unknown" if entry is None else "not installed"
        extra = None if entry is None else entry.extra
    hint = f"; `pip install 'lcpfric[{extra}]'` brings it" if extra else ""
    return BackendNotFound(
        f"{what} {name!r} is {why}; installed backends: {available_backends()}{hint}")


def require_backend(name: str, what: str = "backend") -> None:
    """Raise :class:`~lcpfric.BackendNotFound` unless ``name`` is installed here (the message
    begins with ``what``, e.g. a command-line option's name)."""
    entry = BACKENDS.get(name) if isinstance(name, str) else None
    # a registry name is checked without listing qpsolvers' solvers: importing qpsolvers
    # imports every solver it finds, none of which a registry backend needs
    installed = _installed(entry) if entry is not None else name in _qpsolvers_names()
    if not installed:
        raise _not_found(name, what)


# backends that need nothing beyond the library (Lemke), once imported: (entry, function)
_RESOLVED: dict[str, tuple[Entry, BackendFunction]] = {}


def _resolve(name: str) -> tuple[BackendFunction, dict]:
    hit = _RESOLVED.get(name)
    if hit is not None and BACKENDS.get(name) is hit[0]:
        return hit[1], {}
    if name.startswith(QPSOLVERS_PREFIX):
        if name not in _qpsolvers_names():
            raise _not_found(name)
        solver = name[len(QPSOLVERS_PREFIX):]
        return importlib.import_module(_QPSOLVERS_MODULE).solve, {"solver": solver}
    entry = BACKENDS.get(name)
    if entry is None or not _installed(entry):
        raise _not_found(name)
    fn = importlib.import_module(entry.module).solve
    if not entry.requires:
        _RESOLVED[name] = (entry, fn)
    return fn, {}


def default_time_limit(n: int) -> float:
    """The time limit of a solve of size ``n`` when none is given: 10 s plus 2 µs per entry
    of ``M`` (12 s at n = 1000, 82 s at n = 6000). A solve that needs more is not an
    interactive call; one that makes no progress stops in seconds instead of running on."""
    return 10.0 + 2e-6 * float(n) ** 2


def _check_time_limit(time_limit: object, n: int) -> float:
    return default_time_limit(n) if time_limit is None else check_time_limit(time_limit)


@functools.lru_cache(maxsize=256)
def _signature(fn: BackendFunction) -> tuple[frozenset, bool, tuple]:
    """``(names, takes **kwargs, keyword-only options)`` of a backend function (cached: an
    inspection costs 0.07 ms, a tenth of a warm re-solve of a one-node problem)."""
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return frozenset(), True, ()
    var = any(p.kind is p.VAR_KEYWORD for p in params.values())
    options = tuple(sorted(p for p, v in params.items() if v.kind is v.KEYWORD_ONLY
                           and p not in ("tol", "max_iter", "warm_start", "time_limit")))
    return frozenset(params), var, options


def _accepts(fn: BackendFunction, name: str) -> bool:
    """Whether ``fn`` names the keyword ``name`` in its signature."""
    return name in _signature(fn)[0]


def _check_native(fn: BackendFunction, label: str, native: dict) -> None:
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
    lcp: object,
    backend: str | BackendFunction = "lemke",
    *,
    tol: float = 1e-10,
    max_iter: int | None = None,
    warm_start: object = None,
    time_limit: float | None = None,
    **native: object,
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
    if native:
        _check_native(fn, label, native)
    if _accepts(fn, "time_limit"):  # a user's backend function may not know the limit
        fixed = dict(fixed, time_limit=limit)
    t0 = time.perf_counter()
    result = fn(lcp, tol=tol, max_iter=max_iter, warm_start=warm_start, **fixed, **native)
    wall = time.perf_counter() - t0
    sol = certify(lcp, result, tol=tol, backend=label)
    sol.extras.setdefault("wall_time", wall)
    return sol

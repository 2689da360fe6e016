"""The result of one solve, certified by the library.

A backend reports what it computed as a :class:`BackendResult`; :func:`certify` turns that
into a :class:`Solution` whose ``found`` is decided by the residuals it achieved, never by the
solver's own flag alone.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from .lcp import LCP, Residuals

__all__ = ["Status", "Solution", "BackendResult", "certify", "made"]


class Status(enum.Enum):
    """Outcome of a solve."""

    SOLVED = "solved"
    RAY_TERMINATION = "ray termination"
    ITERATION_LIMIT = "iteration limit"  # the work limit (pivots, iterations) was reached
    TIME_LIMIT = "time limit"  # the time limit was reached (the best point found is returned)
    NOT_CONVERGED = "not converged"
    NUMERICAL_ERROR = "numerical error"
    INFEASIBLE = "infeasible"
    NONCONVEX = "nonconvex"
    CERTIFICATE_FAILED = "certificate failed"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class BackendResult:
    """What a backend hands back before certification.

    ``status`` is the backend's own claim (SOLVED or a failure); ``z`` may be omitted, in
    which case ``z = M w + r``. ``factor`` is an object the same backend can warm-start from
    (for Lemke, the factorization of the final basis).
    """

    w: np.ndarray
    status: Status
    z: np.ndarray | None = None
    iterations: int | dict = 0
    solve_time: float | dict = 0.0
    basis: np.ndarray | None = None
    extras: dict = field(default_factory=dict)
    message: str = ""
    factor: object | None = None


@dataclass(frozen=True, eq=False)
class Solution:
    """A certified answer to an :class:`~lcpfric.LCP`.

    Attributes
    ----------
    w, z : ndarray
        The candidate solution (``z`` as reported, or ``M w + r``).
    found : bool
        True iff the residuals pass the certificate at ``tol``.
    status : Status
        SOLVED when found; otherwise the backend's failure, or CERTIFICATE_FAILED when the
        backend claimed success but the residuals do not pass.
    residuals : Residuals
    iterations : int or dict
        Pivots (Lemke) or outer/inner iterations (QP backends).
    solve_time : float or dict
        Seconds spent in the backend (a dict separates setup and solve where it matters).
    basis : ndarray of bool or None
        ``basis[i]`` is True where ``w_i`` is basic (pivoting backends; None otherwise).
    extras : dict
        Native status and anything else the backend reports.
    """

    w: np.ndarray
    z: np.ndarray
    found: bool
    status: Status
    residuals: Residuals
    iterations: int | dict = 0
    solve_time: float | dict = 0.0
    basis: np.ndarray | None = None
    extras: dict = field(default_factory=dict)
    backend: str = ""
    tol: float = 0.0
    message: str = ""
    factor: object | None = field(default=None, repr=False)

    def __repr__(self) -> str:
        return (
            f"Solution(found={self.found}, status={self.status}, backend={self.backend!r}, "
            f"natural={self.residuals.natural:.3g}, iterations={self.iterations})"
        )

    def summary(self) -> str:
        """One readable paragraph: status, residuals, iterations, time."""
        res = ", ".join(f"{k} {v:.3g}" for k, v in self.residuals.as_dict().items())
        t = self.solve_time if isinstance(self.solve_time, float) else sum(
            self.solve_time.values()
        )
        return (
            f"{self.backend}: {self.status} (found={self.found}, tol={self.tol:g}); "
            f"residuals: {res}; iterations {self.iterations}; {t * 1e3:.2f} ms"
            + (f"; {self.message}" if self.message else "")
        )


class _Deferred:
    """A solution's :class:`~lcpfric.certificate.Residuals`, computed when first read: ``found`` is
    decided by the exact but cheaper test (:meth:`LCP.passes`, one product with ``M``
    where the answer is clear), the full report (four more passes over ``M``) only when
    someone looks at it. Reads as the Residuals it stands for."""

    __slots__ = ("_make", "_value")

    def __init__(self, make):
        self._make, self._value = make, None

    def _get(self) -> Residuals:
        if self._value is None:
            self._value = self._make()
            self._make = None
        return self._value

    def __getattr__(self, name):
        return getattr(self._get(), name)

    def __repr__(self) -> str:
        return repr(self._get())

    def __reduce__(self):
        # a pickled (or copied) solution carries its residuals computed, not the closure
        return _same, (self._get(),)


def _same(value):
    return value


def certify(lcp: LCP, result: BackendResult, *, tol: float, backend: str = "") -> Solution:
    """Decide ``found`` from the residuals ``result`` achieves on ``lcp``."""
    w = np.asarray(result.w, dtype=float)
    given = None if result.z is None else np.asarray(result.z, dtype=float)
    found, zc = lcp.check(w, given, tol)
    z = zc if given is None else given
    res = _Deferred(lambda: lcp.residuals(w, given))
    extras = dict(result.extras)
    extras.setdefault("backend_status", result.status.value)
    if found:
        status = Status.SOLVED
    elif result.status is Status.SOLVED:
        status = Status.CERTIFICATE_FAILED
    else:
        status = result.status
    w.setflags(write=False)
    z.setflags(write=False)
    return made(Solution, {
        "w": w, "z": z, "found": found, "status": status, "residuals": res,
        "iterations": result.iterations, "solve_time": result.solve_time,
        "basis": None if result.basis is None else np.asarray(result.basis, dtype=bool),
        "extras": extras, "backend": backend, "tol": tol, "message": result.message,
        "factor": result.factor})


def made(cls, fields: dict):
    """An instance of the frozen dataclass ``cls`` whose fields are ``fields`` (every one of
    them), made without its generated ``__init__``, which sets each field through
    ``object.__setattr__``: a :class:`Solution` of 13 fields takes 2.7 µs that way and
    0.4 µs here, and a tiny solve makes three such records (``tests/test_small_solves.py``
    checks that every field is set)."""
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj

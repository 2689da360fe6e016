"""The interface between the QP driver and the solvers it runs: the generic :class:`QP`, the
:class:`Inner` protocol every backend's inner solver follows, what one solve returns
(:class:`InnerResult`), what a solution carries for a warm start (:class:`QPState`), and the
checks of native options and time limits that every QP backend makes the same way."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..errors import InputError
from ..solution import Status

__all__ = ["QP", "InnerResult", "Inner", "InnerFactory", "QPState", "NonConvex",
           "BACKEND_OPTIONS", "check_native", "public_settings", "check_time_limit"]


@dataclass
class QP:
    """``min ½xᵀHx + gᵀx`` s.t. ``Ax = b``, ``l ≤ Cx ≤ u``, ``lb ≤ x ≤ ub`` (dense)."""

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    lb: np.ndarray
    ub: np.ndarray

    @property
    def n(self) -> int:
        return self.g.shape[0]

    def vectors(self) -> dict[str, np.ndarray]:
        """The data an inner solver may update in place."""
        return dict(g=self.g, b=self.b, l=self.l, u=self.u, lb=self.lb, ub=self.ub)

    def set(self, **vectors: np.ndarray) -> None:
        """Replace some of :meth:`vectors` (what an inner solver's ``update`` is given)."""
        for name, v in vectors.items():
            setattr(self, name, v)

    def finite(self) -> tuple[np.ndarray, ...]:
        """Where ``l, u, lb, ub`` are finite: the rows a solver without infinite bounds
        builds (it is rebuilt when they change)."""
        return tuple(np.isfinite(a) for a in (self.l, self.u, self.lb, self.ub))

    def same_finite(self, masks: tuple[np.ndarray, ...]) -> bool:
        """Whether :meth:`finite` is still ``masks``."""
        return all(np.array_equal(a, b) for a, b in zip(self.finite(), masks, strict=True))


@dataclass
class InnerResult:
    """One inner QP solve: primal ``x``, equality multipliers ``y``, the claim, timings."""

    x: np.ndarray
    y: np.ndarray
    status: Status
    native: str
    iterations: int = 0
    setup_time: float = 0.0
    solve_time: float = 0.0


class Inner(Protocol):
    """An inner solver: one native solver object for one :class:`QP`, whose matrices never
    change. The driver builds it once (``Inner(qp, eps, max_iter, native)``, see
    :data:`InnerFactory`) and then alternates :meth:`update` and :meth:`solve`."""

    def update(self, **vectors: np.ndarray) -> None:
        """Replace some of the vectors ``g, b, l, u, lb, ub`` (:meth:`QP.vectors`) in place;
        the next :meth:`solve` warm-starts from the previous iterate where the solver can."""

    def solve(self, time_limit: float = ...) -> InnerResult:
        """Solve the current QP within about ``time_limit`` seconds (the solver's own time
        limit where it has one); ``y`` in the sign convention of :class:`InnerResult`."""


class InnerFactory(Protocol):
    """A backend's constructor of inner solvers: ``(qp, eps, max_iter, native) -> Inner``, with
    ``eps`` the inner tolerance (the backend maps it to native settings through
    :func:`lcpfric.backends._native.tolerances`), ``max_iter`` the iteration limit per QP
    (None: the backend's own) and ``native`` the solver options the user gave (checked)."""

    def __call__(self, qp: QP, eps: float, max_iter: int | None, native: dict) -> Inner: ...


@dataclass
class QPState:
    """Carried in ``Solution.factor``: the native inner solver and what it was built for.

    Passing the previous :class:`~lcpfric.Solution` as ``warm_start`` reuses the inner
    solver (no new setup, warm-started iterates) when the LCP has the same matrix: the same
    ``ContactProblem`` object (or an equal ``M`` for a plain LCP), formulation and settings.
    """

    key: tuple
    layout: object
    M: np.ndarray
    inner: Inner
    extra: dict = field(default_factory=dict)


class NonConvex(Exception):
    """Raised by an inner solver's constructor when the solver rejects a nonconvex QP."""

    def __init__(self, message: str, native: str):
        super().__init__(message)
        self.native = native


# --------------------------------------------------------------------------- native options
#: The keyword options every QP backend takes itself (the rest are its solver's settings).
BACKEND_OPTIONS = ("tol", "max_iter", "warm_start", "time_limit", "formulation", "accuracy",
                   "relax", "outer_tol", "outer_max_iter", "polish")


def check_native(backend: str, native: dict, valid: Iterable[str] | None,
                 solver: str | None = None) -> None:
    """Contract item 3: every native option must be a setting of the solver (``valid``, read
    from the solver's own settings object where it has one), checked before anything is
    passed on; an unknown one raises :class:`~lcpfric.InputError` naming it and the valid
    ones. ``valid = None`` (a solver whose settings cannot be listed) passes everything."""
    if valid is None:
        return
    unknown = sorted(set(native) - set(valid))
    if unknown:
        raise InputError(
            f"backend {backend!r}: unknown option(s) {unknown}: not settings of "
            f"{solver or backend} (its settings: {sorted(valid)}; the backend's own options: "
            f"{list(BACKEND_OPTIONS)})")


def public_settings(obj: object) -> set[str]:
    """The settable attributes of a solver's settings object (public, not methods)."""
    return {a for a in dir(obj) if not a.startswith("_") and not callable(getattr(obj, a))}


def check_time_limit(time_limit: object) -> float:
    """``time_limit`` as seconds, a number > 0 (``math.inf``: no limit), else an
    :class:`~lcpfric.InputError`."""
    try:
        t = float(time_limit)
    except (TypeError, ValueError):
        raise InputError(f"time_limit: expected seconds (a number > 0), got {time_limit!r}") \
            from None
    if not t > 0:  # also rejects NaN
        raise InputError(f"time_limit: must be > 0 seconds (math.inf: no limit), got {t!r}")
    return t

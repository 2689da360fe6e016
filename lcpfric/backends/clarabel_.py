"""Clarabel (interior point, homogeneous embedding) on the QP formulations of
:mod:`lcpfric.backends.qp`.

Method: Goulart & Chen, "Clarabel: an interior-point solver for conic programs with quadratic
objectives" (2024). The QP becomes ``A x + s = b``, ``s`` in a zero cone (equilibrium rows)
and a nonnegative cone (only the finite bounds: a row for an infinite bound would be a slack
of size ∞). Clarabel reads **only the upper triangle** of ``P``: we pass ``triu(H)`` of the
symmetric Hessian explicitly (passing a nonsymmetric ``M`` for ``wᵀ M w``, or a lower
triangle, silently changes the problem). The native solver is kept and updated in place
(``update(q=…, b=…)``, which needs ``presolve_enable = False`` and
``input_sparse_dropzeros = False``) as long as the set of finite bounds stays the same; it is
rebuilt when that set changes (the first Tresca iterate has no slip bound). Interior-point
methods do not warm-start, so reuse saves the setup only.

Tolerances (:mod:`lcpfric.backends.native`): ``tol_gap_abs = tol_gap_rel = tol_feas =
tol_ktratio = eps``, floored at 1e-10 (at 1e-11 Clarabel was measured to stop with
``InsufficientProgress`` on an early iterate); ``AlmostSolved`` counts as the solver's claim
of success (the certificate decides).

Time limit: each solve gets the time left before the driver's deadline as Clarabel's
``time_limit`` (``MaxTime`` is :attr:`Status.TIME_LIMIT`).

Native options are set on ``DefaultSettings``, once checked against its attributes (an
unknown one is an ``InputError``). The ones that matter most (defaults: lcpfric's where it
sets them, else Clarabel's; `all settings
<https://clarabel.org/stable/api_settings/>`__):

===============================  =====  ====================  ==================================
name                             type   default               meaning
===============================  =====  ====================  ==================================
``tol_gap_abs``, ``tol_gap_rel``  float  ``max(eps, 1e-10)``   absolute and relative duality gap
``tol_feas``                     float  ``max(eps, 1e-10)``   primal and dual feasibility
``tol_ktratio``                  float  ``max(eps, 1e-10)``   κ/τ ratio (infeasibility checks)
``max_iter``                     int    200 (``max_iter``)    interior-point iterations per QP
``max_step_fraction``            float  0.99                  fraction of the step to the boundary
``equilibrate_enable``           bool   True                  Ruiz equilibration of the data
``direct_solve_method``          str    ``"auto"``            the sparse LDL solver (``"qdldl"``…)
``static_regularization_enable``  bool   True                  regularize the KKT system
``verbose``                      bool   False                 Clarabel's iteration log
``presolve_enable``              bool   False                 must stay False (in-place updates)
``input_sparse_dropzeros``       bool   False                 must stay False (in-place updates)
===============================  =====  ====================  ==================================

``time_limit`` is set by the driver (the time left); pass the backend's ``time_limit``
instead.
"""

from __future__ import annotations

import functools
import math
import time

import clarabel
import numpy as np
import scipy.sparse as sp

from ..solution import Status
from ._inner import QP, InnerResult, check_native, public_settings
from ._qp_driver import qp_backend
from .native import tolerances

__all__ = ["solve", "settings_names", "check", "Inner"]

_STATUS = {
    "Solved": Status.SOLVED,
    "AlmostSolved": Status.SOLVED,
    "MaxIterations": Status.ITERATION_LIMIT,
    "MaxTime": Status.TIME_LIMIT,
    "PrimalInfeasible": Status.INFEASIBLE,
    "AlmostPrimalInfeasible": Status.INFEASIBLE,
    "DualInfeasible": Status.INFEASIBLE,
    "AlmostDualInfeasible": Status.INFEASIBLE,
    "InsufficientProgress": Status.NOT_CONVERGED,
}


@functools.cache
def settings_names() -> frozenset[str]:
    """The settable attributes of ``clarabel.DefaultSettings``."""
    return frozenset(public_settings(clarabel.DefaultSettings()))


class Inner:
    """A Clarabel solver for one :class:`QP`, rebuilt when the set of finite bounds changes."""

    def __init__(self, qp: QP, eps: float, max_iter: int | None, native: dict):
        self.qp = qp
        self.n_eq = qp.A.shape[0]
        self.P = sp.triu(sp.csc_matrix(qp.H), format="csc")
        s = clarabel.DefaultSettings()
        s.verbose = False
        s.presolve_enable = False
        s.input_sparse_dropzeros = False
        for k, v in {**tolerances("clarabel", eps, max_iter), **native}.items():
            setattr(s, k, v)
        self.settings = s
        self.setup_time = 0.0
        self._build()

    def _rows(self):
        """``A_cl x + s = b_cl``: equality rows, then ``−C x ≥ −l``, ``C x ≤ u``, bounds."""
        q, (ml, mu_, mlb, mub) = self.qp, self.masks
        n = q.n
        I = sp.eye(n, format="csr")
        C = sp.csr_matrix(q.C)
        A = sp.vstack([sp.csr_matrix(q.A), -C[ml], C[mu_], -I[mlb], I[mub]], format="csc")
        b = np.concatenate([q.b, -q.l[ml], q.u[mu_], -q.lb[mlb], q.ub[mub]])
        return A, b

    def _build(self):
        t0 = time.perf_counter()
        self.masks = self.qp.finite()
        A, b = self._rows()
        cones = [clarabel.ZeroConeT(self.n_eq), clarabel.NonnegativeConeT(A.shape[0] - self.n_eq)]
        self.solver = clarabel.DefaultSolver(self.P, self.qp.g, A, b, cones, self.settings)
        self.setup_time += time.perf_counter() - t0

    def update(self, **vectors: np.ndarray) -> None:
        self.qp.set(**vectors)
        if not self.qp.same_finite(self.masks):
            self._build()
            return
        kw = {"q": self.qp.g} if "g" in vectors else {}
        if set(vectors) - {"g"}:
            kw["b"] = self._rows()[1]
        self.solver.update(**kw)

    def solve(self, time_limit: float = math.inf) -> InnerResult:
        t0 = time.perf_counter()
        limit = float(time_limit)
        if limit != self.settings.time_limit:
            self.settings.time_limit = limit
            self.solver.update(settings=self.settings)
        sol = self.solver.solve()
        t = time.perf_counter() - t0
        setup, self.setup_time = self.setup_time, 0.0
        native = str(sol.status)
        status = _STATUS.get(native, Status.NUMERICAL_ERROR)
        z = np.array(sol.z)
        return InnerResult(x=np.array(sol.x), y=z[: self.n_eq], status=status, native=native,
                           iterations=int(sol.iterations), setup_time=setup, solve_time=t)


def check(native: dict) -> None:
    """Every native option must be a setting of ``clarabel.DefaultSettings``."""
    check_native("clarabel", native, settings_names(), "clarabel.DefaultSettings")


solve = qp_backend("clarabel", Inner, check, doc=(
    "``max_iter`` limits Clarabel's iterations per QP; ``native`` sets "
    "``clarabel.DefaultSettings`` (checked against it first; the table in "
    ":mod:`lcpfric.backends.clarabel_`)."))

"""OSQP (operator splitting, ADMM) on the QP formulations of :mod:`lcpfric.backends.qp`.

Method: Stellato et al., "OSQP: an operator splitting solver for quadratic programs",
Math. Prog. Comp. 12 (2020). One native ``osqp.OSQP`` object is set up per formulation and
kept: across fixed-point iterations only ``q`` (de Saxcé) or the bounds ``l, u`` (Tresca) are
updated, and OSQP warm-starts from its previous iterate; across load steps the object travels
in ``Solution.factor`` (pass the previous solution as ``warm_start``).

Tolerances (:mod:`lcpfric.backends.native`): ``eps_abs = eps_rel = eps`` with ``eps`` from
``accuracy`` (see :data:`~lcpfric.backends.qp.ACCURACY`) or ``tol``, floored at 1e-9 (ADMM's
iterations grow like 1/eps; below that OSQP rarely terminates) and always with solution
polishing, which solves the KKT system of the identified active set and so reaches near
machine precision when the active set is right. A nonconvex QP (``direct`` at μ > 0) makes
OSQP's setup raise ``OSQPException(OSQP_NONCVX_ERROR)``, or its solve report ``non convex``:
both are reported as :attr:`Status.NONCONVEX`.

Time limit: each solve gets the time left before the driver's deadline as OSQP's own
``time_limit`` (seconds, checked every ADMM iteration; ``OSQP_TIME_LIMIT_REACHED`` is
:attr:`Status.TIME_LIMIT`).

Native options pass through to ``OSQP.setup``, once checked against OSQP's settings object
(:func:`settings_names`): an unknown one is an ``InputError`` here, not OSQP's bare
``ValueError``. The ones that matter most (defaults: lcpfric's where it sets them, else
OSQP's; `all settings <https://osqp.org/docs/interfaces/solver_settings.html>`__):

======================  =======  ======================  =====================================
name                    type     default                 meaning
======================  =======  ======================  =====================================
``eps_abs``             float    ``max(eps, 1e-9)``      absolute tolerance of the residuals
``eps_rel``             float    ``max(eps, 1e-9)``      relative tolerance of the residuals
``max_iter``            int      100 000 (``max_iter``)  ADMM iterations per QP
``polishing``           bool     True                    solve the KKT system of the active set
``polish_refine_iter``  int      10                      refinement steps of the polish
``warm_starting``       bool     True                    start from the previous iterate
``rho``                 float    0.1                     initial ADMM step size
``sigma``               float    1e-6                    regularization of the KKT matrix
``alpha``               float    1.6                     over-relaxation
``adaptive_rho``        bool     True                    adapt ``rho`` during the iterations
``scaling``             int      10                      Ruiz equilibration steps
``eps_prim_inf``        float    1e-4                    primal infeasibility tolerance
``eps_dual_inf``        float    1e-4                    dual infeasibility tolerance
``verbose``             bool     False                   OSQP's iteration log
======================  =======  ======================  =====================================

``time_limit`` is set by the driver (the time left); pass the backend's ``time_limit``
instead.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np
import osqp
import scipy.sparse as sp
from osqp.interface import OSQPException, SolverError, SolverStatus

from ..solution import Status
from ._inner import QP, InnerResult, NonConvex, check_native
from ._qp_driver import qp_backend
from ._quiet import muted
from .native import tolerances

__all__ = ["solve", "settings_names", "check", "Inner"]

NO_LIMIT = 1e10  # OSQP's own default time_limit (it must be a positive number)

_STATUS = {
    SolverStatus.OSQP_SOLVED: Status.SOLVED,
    SolverStatus.OSQP_SOLVED_INACCURATE: Status.SOLVED,  # the certificate decides
    SolverStatus.OSQP_MAX_ITER_REACHED: Status.ITERATION_LIMIT,
    SolverStatus.OSQP_TIME_LIMIT_REACHED: Status.TIME_LIMIT,
    SolverStatus.OSQP_PRIMAL_INFEASIBLE: Status.INFEASIBLE,
    SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE: Status.INFEASIBLE,
    SolverStatus.OSQP_DUAL_INFEASIBLE: Status.INFEASIBLE,
    SolverStatus.OSQP_DUAL_INFEASIBLE_INACCURATE: Status.INFEASIBLE,
    SolverStatus.OSQP_NON_CVX: Status.NONCONVEX,
}


@functools.cache
def settings_names() -> frozenset[str]:
    """What ``OSQP.setup`` accepts: the fields of its settings object (the list
    ``OSQP.update_settings`` checks against) and the names it translates itself."""
    fields = {k for k in osqp.OSQP().ext.OSQPSettings.__dict__ if not k.startswith("_")}
    return frozenset(fields | {"polish", "warm_start", "rho", "solver_type",
                               "cg_preconditioner"})


class Inner:
    """One OSQP object for one :class:`QP`: constraints ``[A; C; I] x`` in ``[l, u]``."""

    def __init__(self, qp: QP, eps: float, max_iter: int | None, native: dict):
        n = qp.n
        self.n_eq = qp.A.shape[0]
        self.vec = qp.vectors()
        P = sp.csc_matrix(np.triu(qp.H))
        A = sp.vstack([sp.csc_matrix(qp.A), sp.csc_matrix(qp.C), sp.eye(n)], format="csc")
        settings = dict(tolerances("osqp", eps, max_iter), polishing=True,
                        polish_refine_iter=10, warm_starting=True, verbose=False)
        settings.update(native)
        self.solver = osqp.OSQP()
        self.time_limit = NO_LIMIT
        # OSQP prints some messages whatever ``verbose`` says (:mod:`._quiet`)
        self.quiet = not settings["verbose"]
        t0 = time.perf_counter()
        try:
            with muted(self.quiet):
                self.solver.setup(P, qp.g, A, *self._lu(), **settings)
        except OSQPException as exc:
            if exc == SolverError.OSQP_NONCVX_ERROR:
                raise NonConvex("OSQP setup: the QP is nonconvex (KKT factorization failed)",
                                "OSQP_NONCVX_ERROR") from None
            raise
        self.setup_time = time.perf_counter() - t0

    def _lu(self) -> tuple[np.ndarray, np.ndarray]:
        v = self.vec
        return (np.concatenate([v["b"], v["l"], v["lb"]]),
                np.concatenate([v["b"], v["u"], v["ub"]]))

    def update(self, **vectors: np.ndarray) -> None:
        self.vec.update(vectors)
        kw = {}
        if "g" in vectors:
            kw["q"] = vectors["g"]
        if set(vectors) - {"g"}:
            kw["l"], kw["u"] = self._lu()
        with muted(self.quiet):
            self.solver.update(**kw)

    def solve(self, time_limit: float = math.inf) -> InnerResult:
        t0 = time.perf_counter()
        limit = min(float(time_limit), NO_LIMIT)
        with muted(self.quiet):
            if limit != self.time_limit:
                self.solver.update_settings(time_limit=limit)
                self.time_limit = limit
            res = self.solver.solve(raise_error=False)
        t = time.perf_counter() - t0
        setup, self.setup_time = self.setup_time, 0.0
        info = res.info
        status = _STATUS.get(info.status_val, Status.NUMERICAL_ERROR)
        return InnerResult(x=np.array(res.x), y=np.array(res.y[: self.n_eq]), status=status,
                           native=f"{info.status} (polish {info.status_polish})",
                           iterations=int(info.iter), setup_time=setup, solve_time=t)


def check(native: dict) -> None:
    """Every native option must be an OSQP setting (contract item 3)."""
    check_native("osqp", native, settings_names(), "OSQP")


solve = qp_backend("osqp", Inner, check, doc=(
    "``max_iter`` limits OSQP's ADMM iterations per QP; ``native`` goes to ``OSQP.setup`` "
    "(checked against its settings first; the table in :mod:`lcpfric.backends.osqp_`)."))

"""Any solver that qpsolvers reports as installed (``"qpsolvers:<name>"``), on the QP
formulations of :mod:`lcpfric.backends.qp`.

qpsolvers (Caron et al., https://github.com/qpsolvers/qpsolvers) gives one call for many
solvers, at a price: the solver is built anew on every call (setup is never reused, so the
``setup`` time is reported as 0 and everything as ``solve``); the warm start is the primal
``initvals`` only. The dedicated ``osqp``, ``clarabel`` and ``proxqp`` backends keep the
native objects and are the ones to time.

Tolerances: :data:`TOLERANCES` says which native options carry ``eps`` for the solvers it
knows; any other solver runs with its own defaults (``extras["tolerances"]`` says so).
Exceptions that a solver raises through qpsolvers for a problem it rejects are reported as
a status, not raised: OSQP's ``OSQPException`` (its nonconvexity error escapes qpsolvers:
:attr:`Status.NONCONVEX`), qpsolvers' ``SolverError``/``ProblemError`` and the solvers'
``ValueError`` (:attr:`Status.NUMERICAL_ERROR`).
"""

from __future__ import annotations

import time

import numpy as np
import qpsolvers
import scipy.sparse as sp

from ..solution import BackendResult, Status
from .qp import QP, InnerResult, solve_with

__all__ = ["solve", "TOLERANCES"]


def _osqp(e):
    e = max(e, 1e-9)  # see lcpfric.backends.osqp_
    return dict(eps_abs=e, eps_rel=e, polishing=True, max_iter=100_000)


#: Native options carrying the inner tolerance ``eps``, per qpsolvers solver name.
TOLERANCES = {
    "osqp": _osqp,
    "clarabel": lambda e: dict(tol_gap_abs=max(e, 1e-10), tol_gap_rel=max(e, 1e-10),
                               tol_feas=max(e, 1e-10)),  # see lcpfric.backends.clarabel_
    "proxqp": lambda e: dict(eps_abs=max(e, 1e-12), eps_rel=0.0, check_duality_gap=True,
                             eps_duality_gap_abs=max(e, 1e-12), eps_duality_gap_rel=0.0),
    "scs": lambda e: dict(eps_abs=max(e, 1e-9), eps_rel=max(e, 1e-9), max_iters=200_000),
    # HiGHS regularizes the Hessian by 1e-7 by default: in the scaled QPs, whose Hessian
    # diagonal can be 4e-5 (the layer scene: diag(B) / ‖B‖∞), that moved the answer by 1e-7
    # and the fixed point stalled at 1.8e-7; at the feasibility tolerance it converges
    "highs": lambda e: dict(primal_feasibility_tolerance=max(e, 1e-10),
                            dual_feasibility_tolerance=max(e, 1e-10),
                            qp_regularization_value=max(e, 1e-10)),
}
_SPARSE = {"osqp", "clarabel", "scs", "highs"}  # solvers that want sparse matrices


def _rejections():
    """Exception types by which solvers reject a problem (looked up lazily)."""
    out = [qpsolvers.SolverError, qpsolvers.ProblemError, ValueError]
    try:
        from osqp.interface import OSQPException

        out.insert(0, OSQPException)
    except ImportError:
        pass
    return tuple(out)


def _osqp_noncvx():
    from osqp.interface import SolverError

    return SolverError.OSQP_NONCVX_ERROR


class Inner:
    """One qpsolvers call per solve, the previous ``x`` as ``initvals``."""

    def __init__(self, qp: QP, eps: float, max_iter: int | None, native: dict, solver: str):
        self.qp, self.solver = qp, solver
        self.opts = dict(TOLERANCES[solver](eps)) if solver in TOLERANCES else {}
        self.opts.update(native)
        self.n_eq = qp.A.shape[0]
        self.x = None
        mat = sp.csc_matrix if solver in _SPARSE else np.asarray
        self.mat = mat
        self.H = mat(qp.H)

    def update(self, **vectors):
        for k, v in vectors.items():
            setattr(self.qp, k, v)

    def _problem(self):
        q, mat = self.qp, self.mat
        ml, mu_ = np.isfinite(q.l), np.isfinite(q.u)
        G = np.vstack([-q.C[ml], q.C[mu_]])
        h = np.concatenate([-q.l[ml], q.u[mu_]])
        lb = q.lb if np.isfinite(q.lb).any() else None
        ub = q.ub if np.isfinite(q.ub).any() else None
        eq = (mat(q.A), q.b) if self.n_eq else (None, None)
        ineq = (mat(G), h) if G.shape[0] else (None, None)
        return qpsolvers.Problem(self.H, q.g, *ineq, *eq, lb, ub)

    def solve(self) -> InnerResult:
        n = self.qp.n
        t0 = time.perf_counter()
        try:
            sol = qpsolvers.solve_problem(self._problem(), self.solver, initvals=self.x,
                                          **self.opts)
        except _rejections() as exc:
            t = time.perf_counter() - t0
            nonconvex = type(exc).__name__ == "OSQPException" and exc == _osqp_noncvx()
            native = f"{type(exc).__name__}: {exc}"
            return InnerResult(x=np.full(n, np.nan), y=np.zeros(self.n_eq),
                               status=Status.NONCONVEX if nonconvex else Status.NUMERICAL_ERROR,
                               native=native, solve_time=t)
        t = time.perf_counter() - t0
        found = bool(sol.found) and sol.x is not None
        x = np.asarray(sol.x, dtype=float) if sol.x is not None else np.full(n, np.nan)
        y = (np.asarray(sol.y, dtype=float) if self.n_eq and sol.y is not None
             else np.zeros(self.n_eq))
        if found:
            self.x = x
        ex = sol.extras or {}
        it = ex.get("iter") or ex.get("iterations") or 0
        native = "found" if found else "not found"
        return InnerResult(x=x, y=y, status=Status.SOLVED if found else Status.NOT_CONVERGED,
                           native=native, iterations=int(it) if np.isscalar(it) else 0,
                           solve_time=t)


def solve(lcp, *, tol, max_iter=None, warm_start=None, solver: str, formulation=None,
          accuracy=None, relax=1.0, outer_tol=None, outer_max_iter=200,
          polish=True, **native) -> BackendResult:
    """Solve ``lcp`` with qpsolvers' ``solver`` on ``formulation``.

    ``solver`` is set by the registry from the backend name ``"qpsolvers:<solver>"``;
    ``native`` goes to ``qpsolvers.solve_problem`` (the solver's own options).
    """
    result = solve_with(
        lambda qp, eps, mi: Inner(qp, eps, mi, native, solver), lcp,
        backend=f"qpsolvers:{solver}", tol=tol, max_iter=max_iter, warm_start=warm_start,
        formulation=formulation, accuracy=accuracy, relax=relax, outer_tol=outer_tol,
        outer_max_iter=outer_max_iter, polish=polish,
        settings_key=(repr(sorted(native.items())),),
    )
    result.extras["tolerances"] = ("translated" if solver in TOLERANCES
                                   else "solver defaults (no translation known)")
    result.extras["qpsolvers_version"] = qpsolvers.__version__
    return result

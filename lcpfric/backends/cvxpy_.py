"""cvxpy models of the same QPs (:mod:`lcpfric.backends.qp`), as an independent reference.

Each QP is written as a cvxpy problem (``0.5 * quad_form(x, H) + g @ x``, the equilibrium as
an equality constraint, the finite bounds as inequalities) with the vectors that change
between iterations as ``cp.Parameter``s, so re-solving reuses cvxpy's canonicalization.
The default solver is Clarabel (``solver=`` picks another one). cvxpy's disciplined convex
programming check rejects ``direct`` at μ > 0 (``M + Mᵀ`` is indefinite): that is reported
as :attr:`Status.NONCONVEX` before any solver runs, which is the point of a modelling layer.

Tolerances and limits (:mod:`lcpfric.backends.native`): the solver gets the settings that
table lists for it (for Clarabel ``tol_gap_abs = tol_gap_rel = tol_feas = tol_ktratio = eps``,
floored at 1e-10; likewise OSQP, SCS and HiGHS), ``max_iter`` where it has one, and the time
left before the driver's deadline as its time-limit option; a solver the table does not know
runs on its defaults. cvxpy reports a solver stopped by its limit as ``USER_LIMIT``, which is
:attr:`Status.TIME_LIMIT` when the time was used up (else :attr:`Status.ITERATION_LIMIT`).

Native options go to ``Problem.solve``: cvxpy's own keywords (its ``solve`` signature) and,
for Clarabel, OSQP, SCS and HiGHS, the solver's settings, each checked against the solver (as
in the dedicated backends) before anything is solved; an unknown one is an ``InputError``.
Other solvers' options pass unchecked. A setting given here wins over the table's.

==============  =====  ==============  ===================================================
name            type   default         meaning
==============  =====  ==============  ===================================================
``solver``      str    ``"CLARABEL"``  cvxpy's solver (one of ``cp.installed_solvers()``)
``verbose``     bool   False           cvxpy's and the solver's log
``ignore_dpp``  bool   False           canonicalize anew instead of reusing the parameters
(the solver's)  –      the table       any setting of the solver named (checked)
==============  =====  ==============  ===================================================

The equality constraint's ``dual_value`` is ``y`` in the convention of
:class:`~lcpfric.backends.qp.InnerResult` (cvxpy's Lagrangian adds ``+νᵀ(Ax − b)``); the
tests check the sign through the certificate, which fails at once if ``q`` has the wrong one.
"""

from __future__ import annotations

import functools
import inspect
import math
import time

import cvxpy as cp
import numpy as np
from scipy.sparse.linalg import ArpackNoConvergence

from ..errors import InputError
from ..solution import Status
from ._inner import QP, InnerResult, NonConvex, check_native
from ._qp_driver import qp_backend
from ._quiet import noted, quiet
from .native import SCS_SETTINGS, SOLVERS, highs_knows, tolerances

__all__ = ["solve", "check", "Inner"]

_STATUS = {
    cp.OPTIMAL: Status.SOLVED,
    cp.OPTIMAL_INACCURATE: Status.SOLVED,  # the certificate decides
    cp.INFEASIBLE: Status.INFEASIBLE,
    cp.INFEASIBLE_INACCURATE: Status.INFEASIBLE,
    cp.UNBOUNDED: Status.INFEASIBLE,
    cp.UNBOUNDED_INACCURATE: Status.INFEASIBLE,
    cp.USER_LIMIT: Status.ITERATION_LIMIT,
}
@functools.cache
def _cvxpy_keywords() -> frozenset[str]:
    """``Problem.solve``'s own keywords (those of the default solve method)."""
    try:
        params = inspect.signature(cp.Problem._solve).parameters
    except (AttributeError, TypeError, ValueError):
        return frozenset({"warm_start", "verbose", "ignore_dpp", "canon_backend",
                          "enforce_dpp"})
    return frozenset(p for p, v in params.items()
                     if v.kind is v.POSITIONAL_OR_KEYWORD and p not in ("self", "solver"))


def _solver_settings(solver: str):
    """The settings of cvxpy's ``solver`` as the solver itself lists them (plus what
    cvxpy's interface takes for it), or None when this backend cannot list them."""
    if solver == cp.CLARABEL:
        from .clarabel_ import settings_names

        return settings_names() | {"use_quad_obj", "accept_unknown"}
    if solver == cp.OSQP:
        from .osqp_ import settings_names

        return settings_names() | {"use_quad_obj"}
    if solver == cp.SCS:
        return SCS_SETTINGS | {"use_quad_obj", "use_indirect", "eps"}
    return None


def check(native: dict) -> None:
    """Native options: cvxpy's keywords and the settings of the solver it calls."""
    solver = native.get("solver", cp.CLARABEL)
    opts = {k: v for k, v in native.items() if k != "solver" and k not in _cvxpy_keywords()}
    if solver == cp.HIGHS:
        bad = sorted(k for k in opts if not highs_knows(k))
        if bad:
            raise InputError(f"backend 'cvxpy': unknown option(s) {bad}: neither cvxpy's "
                             f"solve keywords {sorted(_cvxpy_keywords())} nor HiGHS options")
        return
    valid = _solver_settings(solver)
    if valid is not None:
        check_native("cvxpy", opts, valid | _cvxpy_keywords(), f"cvxpy with {solver}")


class Inner:
    """A parametrised cvxpy problem for one :class:`QP`; rebuilt if the finite bounds change."""

    def __init__(self, qp: QP, eps: float, max_iter: int | None, native: dict):
        self.qp = qp
        native = dict(native)
        self.solver = native.pop("solver", cp.CLARABEL)
        self.opts = {**tolerances(self.solver, eps, max_iter), **native}
        entry = SOLVERS.get(self.solver.lower())
        self.time_option = None if entry is None else entry.time_limit
        self.setup_time = 0.0
        self._build()

    def _build(self):
        t0 = time.perf_counter()
        q = self.qp
        self.masks = ml, mu_, mlb, mub = self.qp.finite()
        x = cp.Variable(q.n)
        self.par = {nm: cp.Parameter(int(np.count_nonzero(m)) if m is not None else q.n)
                    for nm, m in (("g", None), ("l", ml), ("u", mu_), ("lb", mlb), ("ub", mub))}
        self.par["b"] = cp.Parameter(q.A.shape[0])
        H = 0.5 * (q.H + q.H.T)
        obj = 0.5 * cp.quad_form(x, H) + self.par["g"] @ x
        cons = []
        self.eq = None
        if q.A.shape[0]:
            self.eq = q.A @ x == self.par["b"]
            cons.append(self.eq)
        if ml.any():
            cons.append(q.C[ml] @ x >= self.par["l"])
        if mu_.any():
            cons.append(q.C[mu_] @ x <= self.par["u"])
        if mlb.any():
            cons.append(x[np.flatnonzero(mlb)] >= self.par["lb"])
        if mub.any():
            cons.append(x[np.flatnonzero(mub)] <= self.par["ub"])
        self.x = x
        self.problem = cp.Problem(cp.Minimize(obj), cons)
        try:
            dcp = self.problem.is_dcp()
        except ArpackNoConvergence:  # cvxpy's test of H ≥ 0 could not decide
            raise NonConvex("cvxpy: could not decide whether the Hessian is positive "
                            "semidefinite (ARPACK did not converge), so no solver is called",
                            "ArpackNoConvergence") from None
        if not dcp:
            raise NonConvex("cvxpy: the QP is not DCP (its Hessian is not positive "
                            "semidefinite), so no solver is called", "DCPError")
        self._set()
        self.setup_time += time.perf_counter() - t0

    def _set(self):
        q, (ml, mu_, mlb, mub) = self.qp, self.masks
        self.par["g"].value = q.g
        self.par["b"].value = q.b
        for nm, m, v in (("l", ml, q.l), ("u", mu_, q.u), ("lb", mlb, q.lb), ("ub", mub, q.ub)):
            self.par[nm].value = v[m]

    def update(self, **vectors: np.ndarray) -> None:
        self.qp.set(**vectors)
        if not self.qp.same_finite(self.masks):
            self._build()
        else:
            self._set()

    def solve(self, time_limit: float = math.inf) -> InnerResult:
        opts = self.opts
        timed = math.isfinite(time_limit) and self.time_option is not None
        if timed:
            opts = dict(opts, **{self.time_option: float(time_limit)})
        t0 = time.perf_counter()
        # cvxpy warns "Solution may be inaccurate" where its status says so: kept as a note
        with quiet(not opts.get("verbose", False)) as notes:
            try:
                self.problem.solve(solver=self.solver, **opts)
                native = str(self.problem.status)
            except cp.error.SolverError as exc:
                native = f"SolverError: {exc}"
        t = time.perf_counter() - t0
        setup, self.setup_time = self.setup_time, 0.0
        status = _STATUS.get(native, Status.NUMERICAL_ERROR)
        native = noted(native, notes)
        if timed and status is not Status.SOLVED and t >= time_limit:
            status = Status.TIME_LIMIT
        n = self.qp.n
        x = self.x.value if self.x.value is not None else np.full(n, np.nan)
        y = (np.asarray(self.eq.dual_value, dtype=float)
             if self.eq is not None and self.eq.dual_value is not None
             else np.zeros(self.qp.A.shape[0]))
        stats = self.problem.solver_stats
        it = int(stats.num_iters or 0) if stats is not None else 0
        return InnerResult(x=np.asarray(x, dtype=float), y=y, status=status, native=native,
                           iterations=it, setup_time=setup, solve_time=t)


solve = qp_backend("cvxpy", Inner, check, doc=(
    "``solver=`` (native) picks cvxpy's solver (default Clarabel); other native options go "
    "to ``Problem.solve`` (checked first; the table in :mod:`lcpfric.backends.cvxpy_`)."))

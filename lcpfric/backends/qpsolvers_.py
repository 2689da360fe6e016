"""Any solver that qpsolvers reports as installed (``"qpsolvers:<name>"``), on the QP
formulations of :mod:`lcpfric.backends.qp`.

qpsolvers (Caron et al., https://github.com/qpsolvers/qpsolvers) gives one call for many
solvers, at a price: the solver is built anew on every call (setup is never reused, so the
``setup`` time is reported as 0 and everything as ``solve``); the warm start is the primal
``initvals`` only. The dedicated ``osqp``, ``clarabel`` and ``proxqp`` backends keep the
native objects and are the ones to time.

Tolerances and limits: :data:`lcpfric.backends.native.SOLVERS` says which native options
carry ``eps``, ``max_iter`` and the time left before the driver's deadline for the solvers it
knows (OSQP, Clarabel, ProxQP, SCS, HiGHS, CVXOPT); any other solver runs with its own defaults
(``extras["tolerances"]`` says so). ProxQP has no time limit, and through qpsolvers not even
its inner iteration limit can be set, so its outer one is the table's (100) and the deadline
is checked between QPs only: use the dedicated ``proxqp`` backend, which bounds both and
splits a QP to fit the time left; a solve that fails once the time is used up is
:attr:`Status.TIME_LIMIT`.

Native options: for the solvers named in :func:`settings_names` each is checked against
the solver's own settings (OSQP's and Clarabel's settings objects, ProxQP's ``dense.solve``
signature, HiGHS' option table, SCS' and CVXOPT's documented keywords) before anything is called; an
unknown one is an ``InputError``. Options of other solvers pass through unchecked.
Exceptions that a solver raises through qpsolvers for a problem it rejects are reported as
a status, not raised: OSQP's ``OSQPException`` (its nonconvexity error escapes qpsolvers:
:attr:`Status.NONCONVEX`), qpsolvers' ``SolverError``/``ProblemError`` and the solvers'
``ValueError`` (:attr:`Status.NUMERICAL_ERROR`).

======================  =====  ============  =================================================
name                    type   default       meaning
======================  =====  ============  =================================================
``solver``              str    –             set by the registry from ``"qpsolvers:<solver>"``
``verbose``             bool   False         the solver's log
(the solver's)          –      the table     any option of that solver (checked where it can)
======================  =====  ============  =================================================
"""

from __future__ import annotations

import functools
import math
import re
import time

import numpy as np
import qpsolvers
import scipy.sparse as sp

from ..errors import InputError
from ..solution import BackendResult, Status
from ._inner import QP, InnerResult, check_native
from ._qp_driver import qp_backend
from ._quiet import noted, quiet
from .native import CVXOPT_SETTINGS, SCS_SETTINGS, SOLVERS, highs_knows, tolerances

__all__ = ["solve", "settings_names", "check", "Inner"]

# ProxQP through qpsolvers: no time limit, and its inner limit (1500 Newton steps per outer
# iteration) cannot be passed. Measured through qpsolvers: the QPs of random problems (k ≤ 100)
# converge in ≤ 7 outer iterations, those of Siconos fc2d 00000 … 00667 in ≤ 11, the layer
# scene's (accuracy "high") in ≤ 31; on the unbounded first QP of fc2d 02020 (n = 4040) one
# cold call of 10 outer iterations takes 11 s, of 20 17 s. So a QP is solved in calls of
# PROXQP_CHUNK outer iterations, each from the last one's (x, y, z), up to the table's
# max_iter in all (the dedicated backend's limit) or the deadline, which is checked between
# calls: a call's cost is bounded by its chunk.
PROXQP_CHUNK = 15
_SPARSE = {"osqp", "clarabel", "scs", "highs"}  # solvers that want sparse matrices
# Solvers that ignore qpsolvers' ``initvals`` (HiGHS warns that it does; Clarabel does when
# verbose): they are not given a warm start they would not use.
_COLD = {"highs", "clarabel"}
_FINITE_ROWS = {"cvxopt"}  # solvers given their finite bounds as rows of G (see _problem)
_PROXQP_DATA = {"H", "g", "A", "b", "C", "l", "u", "l_box", "u_box", "x"}  # passed by qpsolvers


@functools.cache
def settings_names(solver: str) -> frozenset[str] | None:
    """The native options qpsolvers' ``solver`` accepts, read from the solver itself, or
    None for a solver this backend cannot list (its options pass unchecked; HiGHS is
    checked name by name instead, :func:`~lcpfric.backends.native.highs_knows`)."""
    if solver == "osqp":
        from .osqp_ import settings_names as osqp_names

        return osqp_names() | {"verbose", "raise_error"}
    if solver == "clarabel":
        from .clarabel_ import settings_names as clarabel_names

        return clarabel_names()
    if solver == "proxqp":
        from proxsuite import proxqp

        sig = getattr(proxqp.dense.solve, "__nb_signature__", None)
        if not sig:
            return None
        names = set()
        for overload in sig:
            names |= set(re.findall(r"[(,]\s*(\w+)\s*:", overload[0]))
        return frozenset(names - _PROXQP_DATA | {"verbose", "backend"}) if names else None
    if solver == "scs":
        return SCS_SETTINGS
    if solver == "cvxopt":
        return CVXOPT_SETTINGS | {"verbose"}
    return None


def check(native: dict) -> None:
    """The native options of qpsolvers' ``native["solver"]``, checked where they can be."""
    solver = native["solver"]
    native = {k: v for k, v in native.items() if k != "solver"}
    label = f"qpsolvers:{solver}"
    if solver == "highs":
        import highspy  # noqa: F401  (qpsolvers lists highs only when it imports)

        bad = sorted(k for k in native if k != "verbose" and not highs_knows(k))
        if bad:
            raise InputError(f"backend {label!r}: unknown option(s) {bad}: not options of "
                             "HiGHS (Highs.getOptionType does not know them; its options are "
                             "listed at https://ergo-code.github.io/HiGHS/stable/options/"
                             "definitions/)")
        return
    check_native(label, native, settings_names(solver), solver)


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
    """One qpsolvers call per solve, the previous ``x`` as ``initvals`` (for a solver that uses
    them)."""

    def __init__(self, qp: QP, eps: float, max_iter: int | None, native: dict):
        native = dict(native)
        solver = native.pop("solver")
        self.qp, self.solver = qp, solver
        self.opts = {**tolerances(solver, eps, max_iter), **native}
        if solver == "osqp":
            self.opts.setdefault("polishing", True)
            # passed on to OSQP's solve() (qpsolvers ≥ 4.13), whose default warns otherwise
            self.opts.setdefault("raise_error", False)
        self.verbose = bool(self.opts.get("verbose", False))
        self.notes: list[str] = []
        entry = SOLVERS.get(solver)
        self.time_option = None if entry is None else entry.time_limit
        self.n_eq = qp.A.shape[0]
        self.x = None
        mat = sp.csc_matrix if solver in _SPARSE else np.asarray
        self.mat = mat
        self.H = mat(qp.H)

    def update(self, **vectors: np.ndarray) -> None:
        self.qp.set(**vectors)

    def _problem(self):
        q, mat = self.qp, self.mat
        ml, mu_ = np.isfinite(q.l), np.isfinite(q.u)
        G = np.vstack([-q.C[ml], q.C[mu_]])
        h = np.concatenate([-q.l[ml], q.u[mu_]])
        lb = q.lb if np.isfinite(q.lb).any() else None
        ub = q.ub if np.isfinite(q.ub).any() else None
        if self.solver in _FINITE_ROWS and (lb is not None or ub is not None):
            # qpsolvers turns the bounds into rows of G for CVXOPT, infinite ones included,
            # and CVXOPT stops with status "unknown" on an infinite h: the finite ones only
            eye = np.eye(q.lb.size)
            lo, hi = np.isfinite(q.lb), np.isfinite(q.ub)
            G = np.vstack([G, -eye[lo], eye[hi]])
            h = np.concatenate([h, -q.lb[lo], q.ub[hi]])
            lb = ub = None
        eq = (mat(q.A), q.b) if self.n_eq else (None, None)
        ineq = (mat(G), h) if G.shape[0] else (None, None)
        return qpsolvers.Problem(self.H, q.g, *ineq, *eq, lb, ub)

    def _call(self, problem, solver: str, **kwargs):
        """``qpsolvers.solve_problem``, quiet unless ``verbose`` (:func:`._quiet.quiet`:
        qpsolvers' notices, such as "OSQP exited with status ...", go to :attr:`notes`)."""
        notes: list[str] = []
        try:
            with quiet(not self.verbose) as notes:
                return qpsolvers.solve_problem(problem, solver, **kwargs)
        finally:
            self.notes += notes  # filled as the quiet block ends

    def _proxqp(self, problem, opts, deadline):
        """ProxQP in calls of :data:`PROXQP_CHUNK` outer iterations, each warm-started from
        the previous one's primal and dual values, until it stops for another reason, the
        budget is spent or the deadline has passed. Returns the last solution, the Newton
        steps in all and whether the deadline (not the budget) ended it."""
        from proxsuite import proxqp

        opts = dict(opts)
        budget = int(opts.pop("max_iter"))
        done = steps = 0
        x0, warm = self.x, {}
        box = problem.lb is not None or problem.ub is not None
        while True:
            chunk = min(PROXQP_CHUNK, budget - done)
            sol = self._call(problem, "proxqp", initvals=x0, max_iter=chunk, **opts, **warm)
            info = sol.extras["info"]
            steps += int(info.iter)
            stopped = info.status == proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED
            done += chunk if stopped else int(info.iter_ext)
            finite = sol.x is not None and bool(np.all(np.isfinite(sol.x)))
            if not stopped or done >= budget or not finite or time.perf_counter() >= deadline:
                return sol, steps, stopped and done < budget
            x0 = sol.x
            z = np.concatenate([sol.z, sol.z_box]) if box else sol.z
            warm = dict(z=z, initial_guess=proxqp.InitialGuess.WARM_START)
            if self.n_eq:
                warm["y"] = sol.y

    def solve(self, time_limit: float = math.inf) -> InnerResult:
        n = self.qp.n
        opts = self.opts
        timed = math.isfinite(time_limit) and self.time_option is not None
        if timed:
            opts = dict(opts, **{self.time_option: float(time_limit)})
        t0 = time.perf_counter()
        it, out_of_time = 0, False
        self.notes = []
        try:
            problem = self._problem()
            if self.solver == "proxqp":
                sol, it, out_of_time = self._proxqp(problem, opts, t0 + time_limit)
            else:
                x0 = None if self.solver in _COLD else self.x
                sol = self._call(problem, self.solver, initvals=x0, **opts)
        except _rejections() as exc:
            t = time.perf_counter() - t0
            nonconvex = type(exc).__name__ == "OSQPException" and exc == _osqp_noncvx()
            native = noted(f"{type(exc).__name__}: {exc}", self.notes)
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
        if not it:
            ex = sol.extras if isinstance(sol.extras, dict) else {}
            it = ex.get("iter") or ex.get("iterations") or 0
            it = int(it) if np.isscalar(it) else 0
        native = "found" if found else "not found"
        status = Status.SOLVED if found else Status.NOT_CONVERGED
        if not found and (out_of_time or (timed and t >= time_limit)):
            status, native = Status.TIME_LIMIT, f"not found in the time left ({time_limit:.3g} s)"
        return InnerResult(x=x, y=y, status=status, native=noted(native, self.notes),
                           iterations=it, solve_time=t)


def _finish(result: BackendResult, native: dict) -> None:
    result.extras["tolerances"] = ("translated" if native["solver"] in SOLVERS
                                   else "solver defaults (no translation known)")
    result.extras["qpsolvers_version"] = qpsolvers.__version__


solve = qp_backend("qpsolvers", Inner, check, label=lambda native: f"qpsolvers:{native['solver']}",
                   finish=_finish, doc=(
    "``solver`` is set by the registry from the backend name ``\"qpsolvers:<solver>\"``; "
    "``native`` goes to ``qpsolvers.solve_problem`` (the solver's own options, checked first "
    "where it can be; the table in :mod:`lcpfric.backends.qpsolvers_`)."))

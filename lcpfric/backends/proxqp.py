"""ProxSuite's ProxQP (primal-dual proximal augmented Lagrangian) on the QP formulations of
:mod:`lcpfric.backends.qp`.

Method: Bambade et al., "PROX-QP: Yet another quadratic programming solver for robotics and
beyond", RSS 2022. The dense backend is used (the condensed flexibility ``B`` is dense), with
native box constraints; the object is kept across fixed-point iterations and load steps
(``Solution.factor``), and only ``g`` or the bounds are updated.

Two traps of proxsuite 0.8, both guarded here:

* ``update()`` before the first ``solve()`` followed by a solve with
  ``InitialGuess.WARM_START_WITH_PREVIOUS_RESULT`` crashes the interpreter (there is no
  previous result yet). This backend uses that mode only after a successful solve of the
  same model, and an update that comes before any solve re-initialises the model instead.
  (Warm starting with explicit ``InitialGuess.WARM_START`` is no alternative with box
  constraints: the ``z`` it accepts has ``n_in`` entries, without the box multipliers, and
  the solve it starts was measured here to diverge to NaN.)
* After a bound update, a warm start from the previous answer can terminate as SOLVED in
  0 iterations with the stale answer (the primal/dual residuals it checks can be met while
  the duality gap is not). ``check_duality_gap = True`` is always set.

Tolerances: ``eps_abs = eps`` (floored at 1e-12), ``eps_rel = 0``, duality gap
``eps_duality_gap_abs = eps``; ``max_iter`` defaults to :data:`MAX_ITER`. A warm-started
solve that fails is retried once cold. ``PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE`` counts as a
claim of success (the certificate decides). Native options are set on ``QP.settings``.
"""

from __future__ import annotations

import time

import numpy as np
from proxsuite import proxqp

from ..solution import BackendResult, Status
from .qp import QP, InnerResult, solve_with

__all__ = ["solve"]

EPS_FLOOR = 1e-12
# the QPs here take < 100 ProxQP iterations; one that does not converge was measured to run
# for minutes under the native limit of 10⁴ (each with up to 1500 inner iterations)
MAX_ITER = 1000
INFEASIBILITY_TOL = 1e-6  # eps_primal_inf and eps_dual_inf (ProxQP's default: 1e-4)
_OUT = proxqp.QPSolverOutput
_STATUS = {
    _OUT.PROXQP_SOLVED: Status.SOLVED,
    _OUT.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE: Status.SOLVED,
    _OUT.PROXQP_MAX_ITER_REACHED: Status.ITERATION_LIMIT,
    _OUT.PROXQP_PRIMAL_INFEASIBLE: Status.INFEASIBLE,
    _OUT.PROXQP_DUAL_INFEASIBLE: Status.INFEASIBLE,
}


class Inner:
    """A dense ProxQP model for one :class:`QP` (box constraints native)."""

    def __init__(self, qp: QP, eps: float, max_iter: int | None, native: dict):
        self.qp = qp
        self.eps, self.max_iter, self.native = max(eps, EPS_FLOOR), max_iter, native
        self.n_eq, self.n_in = qp.A.shape[0], qp.C.shape[0]
        self.setup_time = 0.0
        self._init()

    def _init(self):
        q = self.qp
        t0 = time.perf_counter()
        m = proxqp.dense.QP(q.n, self.n_eq, self.n_in, True)
        s = m.settings
        s.eps_abs, s.eps_rel = self.eps, 0.0
        s.check_duality_gap = True  # the stale-warm-start guard
        s.eps_duality_gap_abs, s.eps_duality_gap_rel = self.eps, 0.0
        s.verbose = False
        s.max_iter = int(self.max_iter or MAX_ITER)
        # the default 1e-4 declared a feasible scaled direct QP (random k = 3, m = 1, an open
        # gap 2.7e3 times the others in r̂) primal infeasible after 9 iterations; 1e-6 solves
        s.eps_primal_inf = s.eps_dual_inf = INFEASIBILITY_TOL
        for k, v in self.native.items():
            setattr(s, k, v)
        eq = (q.A, q.b) if self.n_eq else (None, None)
        ineq = (q.C, q.l, q.u) if self.n_in else (None, None, None)
        m.init(q.H, q.g, *eq, *ineq, q.lb, q.ub)
        self.model = m
        self.solved_once = False
        self.setup_time += time.perf_counter() - t0

    def update(self, **vectors):
        for k, v in vectors.items():
            setattr(self.qp, k, v)
        if not self.solved_once:  # trap 1: never update a model that has not solved yet
            self._init()
            return
        kw = {}
        names = dict(g="g", b="b", l="l", u="u", lb="l_box", ub="u_box")
        for k, v in vectors.items():
            if (k in ("b",) and not self.n_eq) or (k in ("l", "u") and not self.n_in):
                continue
            kw[names[k]] = v
        self.model.update(**kw)

    def _solve_once(self):
        m = self.model
        # trap 1: WARM_START_WITH_PREVIOUS_RESULT only once there is a previous result
        m.settings.initial_guess = (proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
                                    if self.solved_once else proxqp.InitialGuess.NO_INITIAL_GUESS)
        m.solve()
        r = m.results
        x = np.array(r.x)
        status = _STATUS.get(r.info.status, Status.NUMERICAL_ERROR)
        # a failed solve leaves no usable previous result: start the next one cold
        self.solved_once = status is Status.SOLVED and bool(np.all(np.isfinite(x)))
        return r, status

    def solve(self) -> InnerResult:
        t0 = time.perf_counter()
        warm = self.solved_once
        r, status = self._solve_once()
        it = int(r.info.iter)
        if warm and status is not Status.SOLVED:
            # a warm start from far away (the bounds moved a lot) was measured to hit the
            # iteration limit where a cold start converges: retry once from scratch
            self._init()
            r, status = self._solve_once()
            it += int(r.info.iter)
        t = time.perf_counter() - t0
        x, y = np.array(r.x), np.array(r.y)
        setup, self.setup_time = self.setup_time, 0.0
        return InnerResult(x=x, y=y, status=status, native=str(r.info.status).split(".")[-1],
                           iterations=it, setup_time=setup, solve_time=t)


def solve(lcp, *, tol, max_iter=None, warm_start=None, formulation=None, accuracy=None,
          relax=1.0, outer_tol=None, outer_max_iter=200, polish=True, **native) -> BackendResult:
    """Solve ``lcp`` with ProxQP on ``formulation`` (see :mod:`lcpfric.backends.qp`).

    ``max_iter`` limits ProxQP's iterations per QP; ``outer_tol``/``outer_max_iter`` and
    ``relax`` (ω) control the fixed point; ``native`` sets ``QP.settings`` attributes.
    """
    return solve_with(
        lambda qp, eps, mi: Inner(qp, eps, mi, native), lcp, backend="proxqp", tol=tol,
        max_iter=max_iter, warm_start=warm_start, formulation=formulation, accuracy=accuracy,
        relax=relax, outer_tol=outer_tol, outer_max_iter=outer_max_iter, polish=polish,
        settings_key=(repr(sorted(native.items())),),
    )

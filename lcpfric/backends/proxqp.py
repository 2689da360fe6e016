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

Tolerances (:mod:`lcpfric.backends.native`): ``eps_abs = eps`` (floored at 1e-12),
``eps_rel = 0``, duality gap ``eps_duality_gap_abs = eps``. A warm-started solve that fails
is retried once cold (if time is left). ``PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE`` counts as a
claim of success (the certificate decides).

Native options are set on ``QP.settings``, once checked against the attributes of
``proxqp.Settings`` (an unknown one is an ``InputError``). The ones that matter most
(defaults: lcpfric's where it sets them, else ProxQP's; `all settings
<https://simple-robotics.github.io/proxsuite/>`__):

===========================  =====  =======================  ===================================
name                         type   default                  meaning
===========================  =====  =======================  ===================================
``eps_abs``                  float  ``max(eps, 1e-12)``      absolute tolerance of the residuals
``eps_rel``                  float  0                        relative tolerance
``eps_duality_gap_abs``      float  ``max(eps, 1e-12)``      absolute duality gap
``check_duality_gap``        bool   True                     also stop on the gap (must stay on)
``max_iter``                 int    100 (``max_iter``)       outer iterations per QP
``max_iter_in``              int    100                      Newton steps per outer iteration
``eps_primal_inf``           float  1e-6                     primal infeasibility tolerance
``eps_dual_inf``             float  1e-6                     dual infeasibility tolerance
``default_rho``              float  1e-6                     proximal parameter
``default_mu_eq``            float  1e-3                     penalty of the equality rows
``default_mu_in``            float  0.1                      penalty of the inequality rows
``verbose``                  bool   False                    ProxQP's iteration log
===========================  =====  =======================  ===================================

Work limits. ProxQP 0.8 has no time limit, and its native limits (``max_iter = 10⁴`` outer
augmented-Lagrangian iterations, each with up to ``max_iter_in = 1500`` semi-smooth Newton
steps) let a QP that has no solution run on: the first Tresca QP of Siconos' fc2d problem
00727 (all stick, unbounded below because ``B`` is singular, λ_min = −5e-8) may take
1.5·10⁷ Newton steps under them, about 9 h at the 2.2 ms per step measured on it. Measured
on the QPs of random problems (k = 10 … 300 with m = 0, 1, 2; Tresca, de Saxcé, and direct
at μ = 0) and of the Siconos fc2d problems 00000 … 00667: at most 11 outer iterations and
46 Newton steps in all per QP that converges. :data:`MAX_ITER` = 100 outer (9× that) and
:data:`MAX_ITER_IN` = 100 inner (2× the largest total) bound one QP at 10 100 Newton steps
(≈ 22 s at n = 734 at that rate); 00727 now stops at ``PROXQP_MAX_ITER_REACHED`` after 126
steps, 0.3 s. ``max_iter`` and the native ``max_iter_in`` override them. Within a QP the
time limit is kept by running it in chunks of outer iterations that fit the time left.
"""

from __future__ import annotations

import functools
import math
import time

import numpy as np
from proxsuite import proxqp

from ..solution import Status
from ._inner import QP, InnerResult, check_native, public_settings
from ._qp_driver import qp_backend
from .native import SOLVERS, tolerances

__all__ = ["solve", "settings_names", "check", "Inner", "MAX_ITER", "MAX_ITER_IN"]

#: outer (augmented-Lagrangian) iterations per QP: see the module docstring
MAX_ITER: int = SOLVERS["proxqp"].max_iter_default
MAX_ITER_IN = 100  # inner (semi-smooth Newton) iterations per outer iteration
INFEASIBILITY_TOL = 1e-6  # eps_primal_inf and eps_dual_inf (ProxQP's default: 1e-4)
_OUT = proxqp.QPSolverOutput
_STATUS = {
    _OUT.PROXQP_SOLVED: Status.SOLVED,
    _OUT.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE: Status.SOLVED,
    _OUT.PROXQP_MAX_ITER_REACHED: Status.ITERATION_LIMIT,
    _OUT.PROXQP_PRIMAL_INFEASIBLE: Status.INFEASIBLE,
    _OUT.PROXQP_DUAL_INFEASIBLE: Status.INFEASIBLE,
}


@functools.cache
def settings_names() -> frozenset[str]:
    """The settable attributes of ``proxqp.Settings``."""
    return frozenset(public_settings(proxqp.Settings()))


class Inner:
    """A dense ProxQP model for one :class:`QP` (box constraints native)."""

    def __init__(self, qp: QP, eps: float, max_iter: int | None, native: dict):
        self.qp = qp
        # eps_abs, eps_rel, the duality gap's (the stale-warm-start guard) and max_iter
        self.tolerances, self.native = tolerances("proxqp", eps, max_iter), native
        self.n_eq, self.n_in = qp.A.shape[0], qp.C.shape[0]
        self.setup_time = 0.0
        self.step_time = None
        self._init()

    def _init(self):
        q = self.qp
        t0 = time.perf_counter()
        m = proxqp.dense.QP(q.n, self.n_eq, self.n_in, True)
        s = m.settings
        s.verbose = False
        s.max_iter_in = MAX_ITER_IN
        # the default 1e-4 declared a feasible scaled direct QP (random k = 3, m = 1, an open
        # gap 2.7e3 times the others in r̂) primal infeasible after 9 iterations; 1e-6 solves
        s.eps_primal_inf = s.eps_dual_inf = INFEASIBILITY_TOL
        for k, v in {**self.tolerances, **self.native}.items():
            setattr(s, k, v)
        eq = (q.A, q.b) if self.n_eq else (None, None)
        ineq = (q.C, q.l, q.u) if self.n_in else (None, None, None)
        m.init(q.H, q.g, *eq, *ineq, q.lb, q.ub)
        self.model = m
        self.solved_once = False
        dt = time.perf_counter() - t0
        self.setup_time += dt
        if self.step_time is None:  # the estimate of a Newton step until one is measured
            self.step_time = dt

    def update(self, **vectors: np.ndarray) -> None:
        self.qp.set(**vectors)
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

    def _solve_once(self, deadline: float) -> tuple[object, Status, int]:
        """One QP solve, in chunks of outer iterations that fit before ``deadline``.

        ProxQP has no time limit: a chunk is as many outer iterations as the time left
        affords at the worst case of ``max_iter_in + 1`` Newton steps each (at least one),
        and the next chunk continues from the previous result
        (``WARM_START_WITH_PREVIOUS_RESULT`` keeps the iterates, penalties and factorization:
        a continuation). The cost of a Newton step is the last chunk's, before the first the
        model's setup time (a step was measured at 0.3 … 0.7 of it, n = 120 … 4040). Without
        a deadline, or when the whole budget fits, it is one solve as before.
        """
        m = self.model
        budget = int(self.tolerances["max_iter"])
        done = it = 0
        warm = self.solved_once
        while True:
            chunk = budget - done
            left = deadline - time.perf_counter()
            if math.isfinite(left):
                worst = self.step_time * (int(m.settings.max_iter_in) + 1)  # one outer it.
                if chunk * worst > left:
                    chunk = max(1, min(chunk, int(left / worst)))
            m.settings.max_iter = chunk
            # trap 1: WARM_START_WITH_PREVIOUS_RESULT only once there is a previous result
            m.settings.initial_guess = (proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
                                        if warm else proxqp.InitialGuess.NO_INITIAL_GUESS)
            t0 = time.perf_counter()
            m.solve()
            dt = time.perf_counter() - t0
            r = m.results
            steps = int(r.info.iter)
            it += steps
            if steps:
                self.step_time = dt / steps
            stopped = r.info.status == _OUT.PROXQP_MAX_ITER_REACHED
            done += chunk if stopped else int(r.info.iter_ext)
            finite = bool(np.all(np.isfinite(np.array(r.x))))
            if not stopped or done >= budget or not finite or time.perf_counter() >= deadline:
                break
            warm = True  # a result to continue from (finite, checked above)
        status = _STATUS.get(r.info.status, Status.NUMERICAL_ERROR)
        if stopped and done < budget:
            status = Status.TIME_LIMIT  # the deadline, not the work limit, ended it
        # a failed solve leaves no usable previous result: start the next one cold
        self.solved_once = status is Status.SOLVED and finite
        return r, status, it

    def solve(self, time_limit: float = math.inf) -> InnerResult:
        t0 = time.perf_counter()
        deadline = t0 + time_limit
        warm = self.solved_once
        r, status, it = self._solve_once(deadline)
        if warm and status not in (Status.SOLVED, Status.TIME_LIMIT) and \
                time.perf_counter() < deadline:
            # a warm start from far away (the bounds moved a lot) was measured to hit the
            # iteration limit where a cold start converges: retry once from scratch
            self._init()
            r, status, it2 = self._solve_once(deadline)
            it += it2
        t = time.perf_counter() - t0
        x, y = np.array(r.x), np.array(r.y)
        setup, self.setup_time = self.setup_time, 0.0
        return InnerResult(x=x, y=y, status=status, native=str(r.info.status).split(".")[-1],
                           iterations=it, setup_time=setup, solve_time=t)


def check(native: dict) -> None:
    """Every native option must be a setting of ``proxqp.Settings``."""
    check_native("proxqp", native, settings_names(), "proxqp.Settings")


solve = qp_backend("proxqp", Inner, check, doc=(
    "``max_iter`` limits ProxQP's outer iterations per QP (default :data:`MAX_ITER`; the "
    "inner ones are ``max_iter_in``, default :data:`MAX_ITER_IN`, a native option); the time "
    "limit is checked between chunks of outer iterations; ``native`` sets ``QP.settings`` "
    "attributes (checked against ``proxqp.Settings`` first; the table in "
    ":mod:`lcpfric.backends.proxqp`)."))

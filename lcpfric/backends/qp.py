"""QP formulations of the contact LCP, shared by the QP backends (FORMULATION.md §4).

Every backend solves the same generic QP::

    min ½ xᵀ H x + gᵀ x   s.t.   A x = b,   l ≤ C x ≤ u,   lb ≤ x ≤ ub        (bounds may be ±∞)

through an *inner solver*: an object built from a :class:`QP` that can ``update`` the vectors
``g, b, l, u, lb, ub`` in place (the matrices never change) and ``solve()`` warm-started from
its previous iterate, returning an :class:`InnerResult` whose ``y`` are the multipliers of
``A x = b`` in the convention ``H x + g + Aᵀ y + (inequality terms) = 0``.

Formulations (``formulation=``):

``"direct"``
    The QP (45)–(47): ``min wᵀ(M w + r)`` s.t. ``M w + r ≥ 0``, ``w ≥ 0``, i.e.
    ``H = M + Mᵀ``, ``g = r``, ``C = M``, ``l = −r``. Convex only for μ = 0.
``"tresca"``
    The fixed point on the slip bound ``g = μ P``: each iteration the convex QP in
    ``F = (P, S_T)``::

        min ½ Fᵀ B F + Fᵀ [r_n; r_t]   s.t.   P ≥ 0,   |S_T| ≤ μ P^(k),   A_nᵀP + A_tᵀS_T + HF = 0

    with ``r_n, r_t, HF`` the P, T+ and V+ blocks of the LCP's ``r`` (so any increment of
    :meth:`ContactProblem.rhs` works). Its KKT conditions are ``D = B F + r_F − [A_n; A_t] q``
    with ``q = −y``, ``D_n ≥ 0 ⊥ P ≥ 0`` and the Tresca law on ``S_T``: at the fixed point
    ``P^(k+1) = P^(k)`` they are eq. (43) with Coulomb's law. The first iterate has no slip
    bound (all stick), unless a warm start gives ``P``.
``"saxce"``
    The modified-gap (de Saxcé) fixed point: fix ``s = μ |D_T^(k)|``; each iteration the
    convex QP over the friction cone ``T+ = S_T + μP ≥ 0``, ``T− = μP − S_T ≥ 0`` with the
    linear term ``[r_n + s; r_t]``. Its KKT conditions give ``D_n + s = μ(λ₊ + λ₋)``,
    ``D_T = λ₊ − λ₋``; at ``s = μ|D_T|`` that is Coulomb's law. Only ``g`` changes between
    iterations.

Both fixed points relax with ``F ← (1 − ω) F + ω F_QP`` (``relax=ω``; for saxce on ``s``) and
stop when the mapped ``(w, z)`` passes the certificate at ``outer_tol``, or stall when its
residual has not improved for :data:`STALL` iterations. When the active set the iterates
point to repeats, or at a stall, the LCP is solved on that basis (:func:`polish`, on by
default) and accepted if it passes. The last QP's ``(F, q)`` is projected onto its own
feasible set and mapped to the LCP variables (:func:`contact_point`) so that the library's
certificate and the stepper apply unchanged.

Options every QP backend takes (keyword): ``formulation`` (default ``"tresca"`` for a
``ContactProblem`` with some μ > 0, else ``"direct"``); ``accuracy`` (a name of
:data:`ACCURACY`, else the inner tolerance is ``tol``); ``max_iter`` (the inner solver's
iteration limit per QP); ``outer_tol`` (default ``max(tol, eps)``) and ``outer_max_iter``
(200) for the fixed point; ``relax`` (ω, 1); ``polish`` (True); ``warm_start``: a previous
``Solution`` of the same backend reuses its native solver (``Solution.factor`` carries it,
so the reuse is explicit and nothing is cached behind the caller's back); any other
``Solution`` of the same LCP size seeds the fixed point (``P`` for Tresca, ``s`` for saxce).
"""

from __future__ import annotations

import time
from contextlib import nullcontext
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..lcp import LCP
from ..solution import BackendResult, Status

try:
    from threadpoolctl import threadpool_limits
except ImportError:  # pragma: no cover - optional
    threadpool_limits = None

__all__ = ["QP", "InnerResult", "QPState", "NonConvex", "ACCURACY", "FORMULATIONS", "solve_with",
           "contact_point", "project_cone"]

#: Named accuracy settings: the inner solvers' tolerance (absolute and relative, each
#: backend translating it into its own options). ``None`` means "derived from ``tol``".
ACCURACY: dict[str, float] = {
    "low": 1e-5,  # quick look: forces to about 4 digits
    "default": 1e-8,  # what most first-order solvers reach in reasonable time
    "high": 1e-11,  # close to double precision on well-scaled problems
}

FORMULATIONS = ("direct", "tresca", "saxce")
STALL = 10  # outer iterations without progress after which a fixed point is declared stalled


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


@dataclass
class QPState:
    """Carried in ``Solution.factor``: the native inner solver and what it was built for.

    Passing the previous :class:`~lcpfric.Solution` as ``warm_start`` reuses the inner
    solver (no new setup, warm-started iterates) when the LCP has the same matrix: the same
    ``ContactProblem`` object (or an equal ``M`` for a plain LCP), formulation and settings.
    """

    key: tuple
    problem: object
    M: np.ndarray
    inner: object
    extra: dict = field(default_factory=dict)


class NonConvex(Exception):
    """Raised by an inner solver's constructor when the solver rejects a nonconvex QP."""

    def __init__(self, message: str, native: str):
        super().__init__(message)
        self.native = native


# --------------------------------------------------------------------------- formulations
def _check_structured(lcp: LCP):
    prob = lcp.problem
    if prob is None or lcp.blocks is None:
        raise InputError("formulation: 'tresca' and 'saxce' need an LCP built by a ContactProblem")
    b = lcp.blocks
    if (b.k, b.m) != (prob.k, prob.m):
        raise InputError(f"lcp.blocks: k={b.k}, m={b.m} do not match the problem's "
                         f"k={prob.k}, m={prob.m}")
    r = lcp.r
    scale = max(1.0, float(np.max(np.abs(r))))
    if np.max(np.abs(r[b.slice(2)]), initial=0.0) > 1e-14 * scale or np.max(
        np.abs(r[b.slice(3)] + r[b.slice(4)]), initial=0.0
    ) > 1e-14 * scale:
        raise InputError("lcp.r: the convex formulations need r of the form of eq. (44) "
                         "(zero T− block, V− block = −V+ block)")
    return prob


class _Contact:
    """Data common to the Tresca and de Saxcé QPs: ``B``, ``r_F``, the equilibrium rows."""

    def __init__(self, lcp: LCP):
        prob = _check_structured(lcp)
        b = lcp.blocks
        self.lcp, self.k, self.m, self.mu = lcp, b.k, b.m, prob.mu
        self.B = prob.B
        self.rF = np.concatenate([lcp.r[b.slice(0)], lcp.r[b.slice(1)]])
        self.HF = lcp.r[b.slice(3)].copy()
        self.An, self.At = prob.A_n, prob.A_t
        self.Aeq = np.hstack([self.An.T, self.At.T])  # (m, 2k)

    def gaps(self, F: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``D = B F + r_F − [A_n; A_t] q`` (eq. (25)–(28))."""
        D = self.B @ F + self.rF
        if self.m:
            D -= np.concatenate([self.An @ q, self.At @ q])
        return D


class Tresca(_Contact):
    name = "tresca"

    def __init__(self, lcp: LCP, P0: np.ndarray | None = None):
        super().__init__(lcp)
        k = self.k
        self.F = None if P0 is None else np.concatenate([P0, np.zeros(k)])
        self.bound = self._bound(P0)

    def _bound(self, P):
        if P is None:  # first iterate: stick everywhere friction can act
            return np.where(self.mu > 0, np.inf, 0.0)
        return self.mu * np.maximum(P, 0.0)

    def qp(self) -> QP:
        k, g = self.k, self.bound
        return QP(H=self.B, g=self.rF.copy(), A=self.Aeq, b=-self.HF, C=np.zeros((0, 2 * k)),
                  l=np.zeros(0), u=np.zeros(0),
                  lb=np.concatenate([np.zeros(k), -g]), ub=np.concatenate([np.full(k, np.inf), g]))

    def advance(self, x, q, omega):
        self.F = x.copy() if self.F is None or omega == 1.0 else (1 - omega) * self.F + omega * x
        self.bound = self._bound(self.F[: self.k])
        return dict(lb=np.concatenate([np.zeros(self.k), -self.bound]),
                    ub=np.concatenate([np.full(self.k, np.inf), self.bound]))

    def point(self, x, q):
        k = self.k
        P = np.maximum(x[:k], 0.0)
        S = np.clip(x[k:], -self.bound, self.bound)
        return contact_point(self, P, S, q)


class Saxce(_Contact):
    name = "saxce"

    def __init__(self, lcp: LCP, s0: np.ndarray | None = None):
        super().__init__(lcp)
        self.s = np.zeros(self.k) if s0 is None else s0.copy()

    def qp(self) -> QP:
        k, mu = self.k, self.mu
        I, Dm = np.eye(k), np.diag(mu)
        C = np.block([[Dm, I], [Dm, -I]])  # rows T+ = S + μP ≥ 0 and T− = μP − S ≥ 0
        lbP = np.where(mu > 0, -np.inf, 0.0)  # P ≥ 0 follows from the cone where μ > 0
        return QP(H=self.B, g=self._g(), A=self.Aeq, b=-self.HF, C=C, l=np.zeros(2 * k),
                  u=np.full(2 * k, np.inf), lb=np.concatenate([lbP, np.full(k, -np.inf)]),
                  ub=np.full(2 * k, np.inf))

    def _g(self):
        return self.rF + np.concatenate([self.s, np.zeros(self.k)])

    def advance(self, x, q, omega):
        D_T = self.gaps(x, q)[self.k:]
        s_new = self.mu * np.abs(D_T)
        self.s = s_new if omega == 1.0 else (1 - omega) * self.s + omega * s_new
        return dict(g=self._g())

    def point(self, x, q):
        P, S = project_cone(x[: self.k], x[self.k:], self.mu)
        return contact_point(self, P, S, q)


def project_cone(P, S, mu):
    """Projection of each ``(P_i, S_i)`` onto the cone ``|S| ≤ μ P`` (2D, closed form)."""
    inside = np.abs(S) <= mu * P
    polar = mu * np.abs(S) <= -P
    t = (P + mu * np.abs(S)) / (1.0 + mu**2)
    P2 = np.where(inside, P, np.where(polar, 0.0, t))
    S2 = np.where(inside, S, np.where(polar, 0.0, mu * t * np.sign(S)))
    return P2, S2


def contact_point(c: _Contact, P, S, q) -> tuple[np.ndarray, np.ndarray]:
    """``(w, z)`` of eq. (43) from forces ``(P, S_T)`` and rigid-body increments ``q``.

    ``w = [P, S_T + μP, max(−D_T, 0), max(q, 0), max(−q, 0)]`` and ``z`` from the same
    quantities (``D_n``, ``D_T+ = D_T + D_T−``, ``T− = μP − S_T``, ``V± = ±(A_nᵀP + A_tᵀS_T +
    HF)``), so that ``z = M w + r`` holds to rounding (the certificate checks it).
    """
    k, mu = c.k, c.mu
    D = c.gaps(np.concatenate([P, S]), q)
    Dn, DT = D[:k], D[k:]
    DTm = np.maximum(-DT, 0.0)
    V = c.Aeq @ np.concatenate([P, S]) + c.HF
    w = np.concatenate([P, S + mu * P, DTm, np.maximum(q, 0.0), np.maximum(-q, 0.0)])
    z = np.concatenate([Dn, DT + DTm, mu * P - S, V, -V])
    return w, z


class Direct:
    name = "direct"

    def __init__(self, lcp: LCP):
        self.lcp = lcp

    def qp(self) -> QP:
        M, r, n = self.lcp.M, self.lcp.r, self.lcp.n
        return QP(H=M + M.T, g=r.copy(), A=np.zeros((0, n)), b=np.zeros(0), C=M, l=-r,
                  u=np.full(n, np.inf), lb=np.zeros(n), ub=np.full(n, np.inf))

    def point(self, x, q):
        w = np.maximum(x, 0.0)
        return w, self.lcp.M @ w + self.lcp.r


# --------------------------------------------------------------------------- polishing
def guess_basis(lcp: LCP, w: np.ndarray, z: np.ndarray) -> np.ndarray:
    """The complementary basis an approximate ``(w, z)`` points to (``True``: ``w_i`` basic).

    Decided per node, not per pair, so that the basis matrix stays nonsingular at open nodes
    (FORMULATION.md §5): contact if ``P > D_n``; slip one way if ``D_T+ − T+ > 0`` (then
    ``D_T+`` and ``T−`` are basic), the other way if ``D_T− − T− > 0`` (``T+`` and ``D_T−``),
    else stick (``T+`` and ``T−``); ``q+`` and ``V−`` basic where ``q ≥ 0``, else ``q−`` and
    ``V+``. A plain LCP (no blocks) uses ``w_i > z_i``.
    """
    if lcp.blocks is None:
        return w > z
    b = lcp.blocks
    P, Tp, DTm, qp_, qm = (w[b.slice(i)] for i in range(5))
    Dn, DTp, Tm = (z[b.slice(i)] for i in range(3))
    sp_, sm = DTp - Tp, DTm - Tm
    plus = (sp_ > 0) & (sp_ >= sm)
    minus = ~plus & (sm > 0)
    q = qp_ - qm
    return np.concatenate([P > Dn, ~plus, minus, q >= 0, q < 0])


def polish(lcp: LCP, w: np.ndarray, z: np.ndarray):
    """Solve ``C x = r`` on the basis :func:`guess_basis` identifies: the exact solution when
    the approximate one has the right active set (what OSQP's polishing does for a QP, here
    for the LCP itself). Returns ``(w, z, basis)``, or None if the basis matrix is singular.
    """
    basis = guess_basis(lcp, w, z)
    try:
        x = np.linalg.solve(lcp.basis_matrix(basis), lcp.r)
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(x)):
        return None
    w2, z2 = lcp.point_from_basis(basis, x)
    return w2, z2, basis


# --------------------------------------------------------------------------- the driver
def _formulation(lcp: LCP, formulation, warm_start):
    name = formulation
    if name is None:
        prob = lcp.problem
        name = "tresca" if prob is not None and np.any(prob.mu > 0) else "direct"
    if name not in FORMULATIONS:
        raise InputError(f"formulation: {name!r} is not one of {FORMULATIONS}")
    if name == "direct":
        return Direct(lcp)
    prev = getattr(warm_start, "w", None)
    if prev is not None and np.shape(prev) != (lcp.n,):
        prev = None  # a solution of another problem: start cold
    if name == "tresca":
        P0 = None if prev is None else np.asarray(prev)[lcp.blocks.slice(0)]
        return Tresca(lcp, P0)
    if prev is None:
        return Saxce(lcp)
    f = lcp.problem.forces((np.asarray(prev), np.asarray(warm_start.z)))
    return Saxce(lcp, lcp.problem.mu * np.abs(f.D_T))


def solve_with(
    make_inner,
    lcp: LCP,
    *,
    backend: str,
    tol: float,
    max_iter: int | None,
    warm_start,
    formulation: str | None,
    accuracy: str | None,
    relax: float = 1.0,
    outer_tol: float | None = None,
    outer_max_iter: int = 200,
    polish: bool = True,
    blas_threads: int | None = 1,
    settings_key: tuple = (),
) -> BackendResult:
    """Run ``formulation`` on ``lcp`` with inner solvers from ``make_inner(qp, eps, max_iter)``.

    ``make_inner`` is the backend's own constructor; the rest is the same for every backend:
    the formulation, the fixed point and its relaxation, warm start from a previous
    ``Solution`` (its ``factor`` holds the inner solver), and the mapping back to ``(w, z)``.
    """
    if accuracy is not None and accuracy not in ACCURACY:
        raise InputError(f"accuracy: {accuracy!r} is not one of {tuple(ACCURACY)}")
    if not 0.0 < relax <= 1.0:
        raise InputError(f"relax: the under-relaxation ω must be in (0, 1], got {relax}")
    eps = ACCURACY[accuracy] if accuracy is not None else tol
    outer_tol = max(tol, eps) if outer_tol is None else outer_tol
    form = _formulation(lcp, formulation, warm_start)
    qp = form.qp()
    key = (backend, form.name, eps, max_iter, settings_key)
    state = getattr(warm_start, "factor", None)
    t0 = time.perf_counter()
    if isinstance(state, QPState) and state.key == key and _same_matrix(state, lcp):
        inner = state.inner
        inner.update(**qp.vectors())
        reused = True
    else:
        try:
            inner = make_inner(qp, eps, max_iter)
        except NonConvex as exc:
            n = lcp.n
            return BackendResult(w=np.zeros(n), status=Status.NONCONVEX, message=str(exc),
                                 extras=dict(native_status=exc.native, formulation=form.name),
                                 iterations=dict(outer=0, inner=0),
                                 solve_time=dict(setup=time.perf_counter() - t0, solve=0.0))
        reused = False
    setup = time.perf_counter() - t0
    run = _Run(lcp, form, inner, eps=eps, outer_tol=outer_tol, relax=relax, polish=polish,
               limit=1 if form.name == "direct" else outer_max_iter)
    # numpy's dense work here (gaps, residuals, the polish solve) is small and BLAS-2 bound:
    # a multi-threaded BLAS on a busy 2-core machine made a 300 × 300 solve 37× slower
    pin = threadpool_limits is not None and blas_threads and lcp.n >= 200
    with threadpool_limits(blas_threads, user_api="blas") if pin else nullcontext():
        run.loop()
    return BackendResult(
        w=run.w if run.w is not None else np.zeros(lcp.n), z=run.z, status=run.status,
        message=run.message, basis=run.basis,
        iterations=dict(outer=run.outer, inner=run.inner_it),
        solve_time=dict(setup=setup + run.setup_t, solve=run.solve_t + run.polish_t),
        extras=dict(native_status=run.native, formulation=form.name, accuracy=accuracy,
                    eps=eps, relax=relax, reused_solver=reused, polished=run.basis is not None,
                    polish_time=run.polish_t, residual_history=run.history),
        factor=QPState(key=key, problem=lcp.problem, M=lcp.M, inner=inner),
    )


class _Run:
    """The outer loop: solve, map to ``(w, z)``, check, polish when the active set settles,
    advance the fixed point."""

    def __init__(self, lcp, form, inner, *, eps, outer_tol, relax, polish, limit):
        self.lcp, self.form, self.inner = lcp, form, inner
        self.eps, self.outer_tol, self.relax, self.polish, self.limit = (
            eps, outer_tol, relax, polish, limit)
        self.w = self.z = self.basis = None
        self.status, self.message, self.native = Status.ITERATION_LIMIT, "", ""
        self.outer = self.inner_it = 0
        self.setup_t = self.solve_t = self.polish_t = 0.0
        self.history: list[float] = []
        self._tried: list[np.ndarray] = []

    def _try_polish(self, better_than: float | None = None) -> bool:
        """Polish; keep the result if it passes (and, given ``better_than``, improves on
        that natural residual)."""
        t0 = time.perf_counter()
        guess = guess_basis(self.lcp, self.w, self.z)
        if any(np.array_equal(guess, b) for b in self._tried):
            return False
        self._tried.append(guess)
        out = polish(self.lcp, self.w, self.z)
        ok = False
        if out is not None:
            res = self.lcp.residuals(out[0], out[1])
            if res.passes(self.outer_tol) and (better_than is None
                                               or res.natural < better_than):
                self.w, self.z, self.basis = out
                ok = True
        self.polish_t += time.perf_counter() - t0
        return ok

    def loop(self):
        form, lcp, last_guess = self.form, self.lcp, None
        for outer in range(1, self.limit + 1):
            self.outer = outer
            res = self.inner.solve()
            self.solve_t += res.solve_time
            self.setup_t += res.setup_time
            self.inner_it += res.iterations
            self.native = res.native
            q = -res.y
            if res.status is not Status.SOLVED:
                self.status, self.message = res.status, f"inner QP {outer}: {res.native}"
                if self.w is None and np.all(np.isfinite(res.x)):
                    self.w, self.z = form.point(res.x, q)
                return
            self.w, self.z = form.point(res.x, q)
            resid = lcp.residuals(self.w, self.z)
            self.history.append(resid.natural)
            if resid.passes(self.outer_tol):
                # converged: the exact point on the same active set, where it is better (the
                # natural residual can pass while forces are off by residual / flexibility,
                # e.g. 2e-4 relative at E = 2e5 with 1e-9 passing)
                if self.polish:
                    self._try_polish(better_than=resid.natural)
                self.status = Status.SOLVED
                return
            guess = guess_basis(lcp, self.w, self.z)
            h = self.history
            # no progress: the best residual of the last STALL QPs is not 1 % below the best
            # before them (the inner accuracy is the limit, or the fixed point cycles)
            stalled = len(h) > STALL and min(h[-STALL:]) >= 0.99 * min(h[:-STALL])
            settled = form.name == "direct" or stalled or (
                last_guess is not None and np.array_equal(guess, last_guess))
            if self.polish and settled and self._try_polish():
                self.status = Status.SOLVED
                return
            if form.name == "direct":
                self.status = Status.SOLVED  # the inner solver's claim; the certificate decides
                return
            if stalled:
                self.status = Status.NOT_CONVERGED
                self.message = (f"fixed point stalled after {outer} QPs at natural residual "
                                f"{min(h):.2e} (no progress in {STALL} QPs; inner accuracy "
                                f"{self.eps:g})")
                return
            last_guess = guess
            self.inner.update(**form.advance(res.x, q, self.relax))
        self.message = f"fixed point: no convergence in {self.limit} QPs (ω = {self.relax})"
        if self.polish and self._try_polish():
            self.status = Status.SOLVED


def _same_matrix(state: QPState, lcp: LCP) -> bool:
    """The inner solver's matrices are those of ``lcp``: same problem object (the convex
    formulations use only B, A, μ), or an equal ``M`` (direct)."""
    if state.problem is not lcp.problem:
        return False
    if lcp.problem is not None and state.key[1] != "direct":
        return True
    return state.M is lcp.M or np.array_equal(state.M, lcp.M)

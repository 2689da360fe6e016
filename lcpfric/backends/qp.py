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

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..lcp import LCP
from ..solution import Status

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


from ._qp_driver import solve_with  # noqa: E402  (re-exported)

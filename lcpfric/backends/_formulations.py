"""The QP formulations of the contact LCP (docs/formulation.md §4) and the units they are posed
in; the method is described in :mod:`lcpfric.backends.qp`."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..layout import Layout
from ..lcp import LCP
from ._inner import QP

__all__ = ["ACCURACY", "Formulation", "FORMULATIONS", "STALL", "Scales", "contact_scales",
           "lcp_scaling",
           "scaled_matrix", "Tresca", "Saxce", "Direct", "project_cone", "contact_point"]

#: Named accuracy settings: the inner solvers' tolerance (absolute and relative, each
#: backend translating it into its own options). ``None`` means "derived from ``tol``".
ACCURACY: dict[str, float] = {
    "low": 1e-5,  # quick look: forces to about 4 digits
    "default": 1e-8,  # what most first-order solvers reach in reasonable time
    "high": 1e-11,  # close to double precision on well-scaled problems
}

class Formulation(enum.StrEnum):
    """The QPs a backend can pose (module docstring of :mod:`lcpfric.backends.qp`)."""

    DIRECT = "direct"  # the QP (45)–(47) itself: one QP, nonconvex for μ > 0
    TRESCA = "tresca"  # fixed point on the normal forces: convex QPs
    SAXCE = "saxce"  # fixed point on the slip magnitudes (de Saxcé): convex QPs


FORMULATIONS = tuple(f.value for f in Formulation)
STALL = 10  # outer iterations without progress after which a fixed point is declared stalled


@dataclass(frozen=True)
class Scales:
    """The problem's own units, in which every QP here is posed (docs/formulation.md §4).

    ``flex`` (b) is the flexibility scale ``‖B‖_∞`` (the largest absolute row sum, ≥ the
    spectral norm), ``force`` (f) a force scale, ``disp = b f`` the displacement scale,
    ``row`` the 2-norm of each equilibrium row ``[A_nᵀ A_tᵀ]_j``. The QP variables are
    ``F / f`` and ``q_j ‖row_j‖ / (b f)``; the data ``B / b``, ``r_F / (b f)``,
    ``Aeq_j / ‖row_j‖``, ``HF_j / (f ‖row_j‖)``. A change of force unit (``B / c``,
    ``HF c``) multiplies b by 1/c and f by c, a change of length unit (``B l``, ``r_F l``) b
    by l: either way the scaled QP is the same up to round-off, so the solvers' absolute
    tolerances mean the same thing in every unit system and the iterates map back exactly.

    The force scale is the larger of ``u / b``, with ``u`` the largest displacement the
    forces have to resist (``max(−r_n, |r_t|)``: an open gap makes no force, so a large
    initial gap does not inflate it), and of ``|HF_j| / ‖Aeq_j‖₁`` (the mean contact force
    that balances a rigid body's load); when both are zero, ``max|r_F| / b``; when that is
    zero too (no load at all: the answer is F = 0), 1. Since ``‖F‖ ≥ u / ‖B‖``, ``u / b``
    does not overestimate the forces, which would leave the solvers' absolute tolerances
    loose on them: with the typical diagonal of ``B`` instead, the layer scene's
    increments (diagonal 6e-4, ``‖B‖`` ≈ 8 from a nearly rigid mode) got a force scale 7800×
    the largest force and the fixed point stalled at 3e-9.
    """

    flex: float
    force: float
    row: np.ndarray

    @property
    def disp(self) -> float:
        return self.flex * self.force

    @property
    def q(self) -> np.ndarray:
        """The unit of each rigid-body unknown: ``disp / ‖row_j‖``."""
        return self.disp / self.row

    def sigma(self, layout: Layout) -> tuple[np.ndarray, np.ndarray]:
        """``(σ_w, σ_z)`` with ``w = f σ_w ŵ``, ``z = f σ_z ẑ`` for the LCP of eq. (43): the
        force unit cancels from ``M̂ = σ_z⁻¹ M σ_w``, which depends on ``B`` and ``A`` only.
        Forces (``P``, ``T+``; rows ``T−``) in units of 1, displacements (``D_T−``; rows
        ``D_n``, ``D_T+``) of ``b``, ``q_j`` of ``b / ‖row_j‖`` and its rows of ``‖row_j‖``."""
        b, lay = self.flex, layout
        sw, sz = np.ones(lay.n), np.ones(lay.n)
        sw[lay.D_T_minus] = b
        sz[lay.D_n] = sz[lay.D_T_plus] = b
        for s in (lay.q_plus, lay.q_minus):
            sw[s], sz[s] = b / self.row, self.row
        return sw, sz


def _norm_inf(A: np.ndarray) -> float:
    """``‖A‖_∞`` (largest absolute row sum), or 1 for a zero matrix."""
    big = float(np.max(np.abs(A).sum(axis=1), initial=0.0))
    return big if big > 0 else 1.0


def contact_scales(B: np.ndarray, rF: np.ndarray, Aeq: np.ndarray, HF: np.ndarray) -> Scales:
    """:class:`Scales` of a contact problem from its own data (see there)."""
    k = rF.shape[0] // 2
    b = _norm_inf(B)
    row = np.linalg.norm(Aeq, axis=1) if Aeq.shape[0] else np.zeros(0)
    u = float(np.max(np.concatenate([-rF[:k], np.abs(rF[k:])]), initial=0.0))
    f = u / b
    if Aeq.shape[0]:
        f = max(f, float(np.max(np.abs(HF) / np.abs(Aeq).sum(axis=1))))
    if not f > 0:
        f = float(np.max(np.abs(rF), initial=0.0)) / b
    if not (f > 0 and np.isfinite(f)):
        f = 1.0
    return Scales(flex=b, force=f, row=row)


def lcp_scaling(lcp: LCP, scales: Scales | None) -> tuple[np.ndarray, np.ndarray]:
    """``(s_w, s_z)``: ``w = s_w ŵ``, ``z = s_z ẑ`` (so ``ẑ = M̂ ŵ + r̂`` with ``M̂ = M s_w / s_z``
    row- and column-wise and ``r̂ = r / s_z``). From ``scales`` for an LCP of eq. (43); for a
    plain LCP one unit each: ``s_z = max|r|`` and ``s_w = s_z / ‖M‖_∞`` (covariant with a
    scaling of ``M`` and of ``r``)."""
    n = lcp.n
    if scales is not None:
        sw, sz = scales.sigma(lcp.layout)
        return scales.force * sw, scales.force * sz
    rs = float(np.max(np.abs(lcp.r)))
    rs = rs if rs > 0 else 1.0
    return np.full(n, rs / _norm_inf(lcp.M)), np.full(n, rs)


def scaled_matrix(lcp: LCP, sw: np.ndarray, sz: np.ndarray) -> np.ndarray:
    """``M̂ = diag(s_z)⁻¹ M diag(s_w)``."""
    return lcp.M * (sw[None, :] / sz[:, None])


# --------------------------------------------------------------------------- formulations
def _check_structured(lcp: LCP):
    prob = lcp.layout
    if prob is None or not prob.physical:
        raise InputError("formulation: 'tresca' and 'saxce' need an LCP built by a ContactProblem")
    if not prob.is_rhs(lcp.r):  # relative to r's own size: no unit is assumed
        raise InputError("lcp.r: the convex formulations need r of the form of eq. (44) "
                         "(zero T− block, V− block = −V+ block)")
    return prob


class _Contact:
    """Data common to the Tresca and de Saxcé QPs: ``B``, ``r_F``, the equilibrium rows, in
    the problem's units and scaled by :class:`Scales` (the QPs are posed in the latter: ``x``
    is ``F / f`` and the multipliers ``q̂``; :meth:`point` maps back)."""

    def __init__(self, lcp: LCP):
        prob = _check_structured(lcp)
        self.lcp, self.layout = lcp, prob
        self.k, self.m, self.mu = prob.k, prob.m, prob.mu
        self.B = prob.B
        gap, Ft, HF = prob.rhs_parts(lcp.r)
        self.rF = np.concatenate([gap, Ft])
        self.HF = HF.copy()
        self.An, self.At = prob.A_n, prob.A_t
        self.Aeq = prob.A.T  # (m, 2k): the rows [A_nᵀ A_tᵀ]
        sc = self.scales = contact_scales(self.B, self.rF, self.Aeq, self.HF)
        self.sw, self.sz = lcp_scaling(lcp, sc)
        self.Bs = self.B / sc.flex
        self.rFs = self.rF / sc.disp
        self.Aeqs = self.Aeq / sc.row[:, None] if self.m else self.Aeq
        self.bs = -self.HF / (sc.force * sc.row) if self.m else np.zeros(0)

    def gaps(self, F: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``D = B F + r_F − [A_n; A_t] q`` (eq. (25)–(28)), in the problem's units."""
        D = self.B @ F + self.rF
        if self.m:
            D -= np.concatenate([self.An @ q, self.At @ q])
        return D

    def gaps_scaled(self, x: np.ndarray, qs: np.ndarray) -> np.ndarray:
        """``D / (b f)`` from the scaled ``x = F / f`` and ``q̂``."""
        D = self.Bs @ x + self.rFs
        if self.m:
            D -= self.Aeqs.T @ qs
        return D

    def unscale(self, P: np.ndarray, S: np.ndarray,
                qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``contact_point`` of the scaled forces ``P / f``, ``S / f`` and ``q̂``."""
        f = self.scales.force
        q = self.scales.q * qs if self.m else np.zeros(0)
        return contact_point(self, f * P, f * S, q)


class Tresca(_Contact):
    name = Formulation.TRESCA
    fixed_point = True  # a sequence of QPs, each with the last iterate's data

    def __init__(self, lcp: LCP, P0: np.ndarray | None = None):
        super().__init__(lcp)
        k = self.k
        P0 = None if P0 is None else np.asarray(P0, dtype=float) / self.scales.force
        self.F = None if P0 is None else np.concatenate([P0, np.zeros(k)])
        self.bound = self._bound(P0)

    def _bound(self, P):
        if P is None:  # first iterate: stick everywhere friction can act
            return np.where(self.mu > 0, np.inf, 0.0)
        return self.mu * np.maximum(P, 0.0)

    def qp(self) -> QP:
        k, g = self.k, self.bound
        return QP(H=self.Bs, g=self.rFs.copy(), A=self.Aeqs, b=self.bs.copy(),
                  C=np.zeros((0, self.rFs.size)), l=np.zeros(0), u=np.zeros(0),
                  lb=np.concatenate([np.zeros(k), -g]), ub=np.concatenate([np.full(k, np.inf), g]))

    def advance(self, x: np.ndarray, q: np.ndarray, omega: float) -> dict[str, np.ndarray]:
        self.F = x.copy() if self.F is None or omega == 1.0 else (1 - omega) * self.F + omega * x
        self.bound = self._bound(self.F[: self.k])
        return dict(lb=np.concatenate([np.zeros(self.k), -self.bound]),
                    ub=np.concatenate([np.full(self.k, np.inf), self.bound]))

    def point(self, x: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k = self.k
        P = np.maximum(x[:k], 0.0)
        S = np.clip(x[k:], -self.bound, self.bound)
        return self.unscale(P, S, q)


class Saxce(_Contact):
    name = Formulation.SAXCE
    fixed_point = True

    def __init__(self, lcp: LCP, s0: np.ndarray | None = None):
        super().__init__(lcp)
        self.s = np.zeros(self.k) if s0 is None else np.asarray(s0, dtype=float) / self.scales.disp

    def qp(self) -> QP:
        k, mu = self.k, self.mu
        I, Dm = np.eye(k), np.diag(mu)
        C = np.block([[Dm, I], [Dm, -I]])  # rows T+ = S + μP ≥ 0 and T− = μP − S ≥ 0
        lbP = np.where(mu > 0, -np.inf, 0.0)  # P ≥ 0 follows from the cone where μ > 0
        rows = C.shape[0]  # and as many variables F = (P, S_T)
        return QP(H=self.Bs, g=self._g(), A=self.Aeqs, b=self.bs.copy(), C=C, l=np.zeros(rows),
                  u=np.full(rows, np.inf), lb=np.concatenate([lbP, np.full(k, -np.inf)]),
                  ub=np.full(rows, np.inf))

    def _g(self):
        return self.rFs + np.concatenate([self.s, np.zeros(self.k)])

    def advance(self, x: np.ndarray, q: np.ndarray, omega: float) -> dict[str, np.ndarray]:
        D_T = self.gaps_scaled(x, q)[self.k:]
        s_new = self.mu * np.abs(D_T)
        self.s = s_new if omega == 1.0 else (1 - omega) * self.s + omega * s_new
        return dict(g=self._g())

    def point(self, x: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        P, S = project_cone(x[: self.k], x[self.k:], self.mu)
        return self.unscale(P, S, q)


def project_cone(P: np.ndarray, S: np.ndarray, mu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Projection of each ``(P_i, S_i)`` onto the cone ``|S| ≤ μ P`` (2D, closed form)."""
    inside = np.abs(S) <= mu * P
    polar = mu * np.abs(S) <= -P
    t = (P + mu * np.abs(S)) / (1.0 + mu**2)
    P2 = np.where(inside, P, np.where(polar, 0.0, t))
    S2 = np.where(inside, S, np.where(polar, 0.0, mu * t * np.sign(S)))
    return P2, S2


def contact_point(c: _Contact, P: np.ndarray, S: np.ndarray,
                  q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(w, z)`` of eq. (43) from forces ``(P, S_T)`` and rigid-body increments ``q``: ``w``
    by the layout's map (:meth:`Layout.point <lcpfric.layout.Layout.point>`, with the slip
    ``D_T`` of the gaps :meth:`_Contact.gaps`) and ``z = M w + r``, so that ``z`` is
    consistent with ``w`` to rounding and carries the gaps and the equilibrium as they are
    (the certificate judges them)."""
    D_n, D_T = np.split(c.gaps(np.concatenate([P, S]), q), 2)
    w, _ = c.layout.point(P, S, D_n, D_T, q)
    return w, c.lcp.M @ w + c.lcp.r


class Direct:
    """The QP (45)–(47) on the scaled LCP ``ẑ = M̂ ŵ + r̂`` of :func:`lcp_scaling` (every
    product ``w_i z_i`` has the same unit there, so the objective ``ŵᵀẑ`` is ``wᵀz`` up to
    one factor)."""

    name = Formulation.DIRECT
    fixed_point = False  # one QP: its inner solver's answer is the answer

    def __init__(self, lcp: LCP):
        self.lcp = lcp
        prob = lcp.layout
        scales = None
        if prob is not None and prob.physical:
            gap, Ft, HF = prob.rhs_parts(lcp.r)
            scales = contact_scales(prob.B, np.concatenate([gap, Ft]), prob.A.T, HF)
        self.scales = scales
        self.sw, self.sz = lcp_scaling(lcp, scales)
        self.Ms = scaled_matrix(lcp, self.sw, self.sz)
        self.rs = lcp.r / self.sz

    def qp(self) -> QP:
        M, r, n = self.Ms, self.rs, self.lcp.n
        return QP(H=M + M.T, g=r.copy(), A=np.zeros((0, n)), b=np.zeros(0), C=M, l=-r,
                  u=np.full(n, np.inf), lb=np.zeros(n), ub=np.full(n, np.inf))

    def point(self, x: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = self.sw * np.maximum(x, 0.0)
        return w, self.lcp.M @ w + self.lcp.r

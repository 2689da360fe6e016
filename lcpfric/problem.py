"""The structured 2D frictional contact problem and its LCP, eq. (43)–(44).

Derivation (docs/formulation.md §2–3, paper eq. (18), (25), (28)–(36)). At each of k contact pairs
the relative displacement *increments* over a load step are

    D_n = β + B_nn P + B_nt S_T + F_n − A_n q          (normal gap after the step)
    D_T =     B_tn P + B_tt S_T + F_t − A_t q          (tangential slip increment)

with ``P``, ``S_T`` the total contact forces at the end of the step, ``B`` the condensed
contact flexibility, ``F_n, F_t`` the relative displacements the external load increment
produces at zero contact force (minus ``B·F_c`` of the forces already present), and ``q`` the
rigid-body displacement increments of bodies held only by contact. Writing
``S_T = T+ − μP`` (so ``T− = μP − S_T = 2μP − T+``), ``D_T = D_T+ − D_T−``, ``q = q+ − q−``
and the global equilibrium ``A_nᵀP + A_tᵀS_T + HᵀF = 0`` as ``V± = ±(…) ≥ 0`` gives

    w = [P, T+, D_T−, q+, q−],   z = [D_n, D_T+, T−, V+, V−],   z = M w + r

    M = [ B_nn − B_nt μ    B_nt   0   −A_n   A_n ]
        [ B_tn − B_tt μ    B_tt   I   −A_t   A_t ]
        [ 2μ               −I     0    0     0   ]
        [ A_nᵀ − A_tᵀ μ    A_tᵀ   0    0     0   ]
        [−A_nᵀ + A_tᵀ μ   −A_tᵀ   0    0     0   ]

    r = [β + F_n,  F_t,  0,  HᵀF,  −HᵀF]

where ``μ = diag(mu)`` multiplies from the right (a column scaling: the coefficient of
``P_j`` in row i is ``B_nn[i, j] − B_nt[i, j] μ_j``), which is what per-node friction
requires.

Load patterns (eq. (56)): the external load is ``F₀ + λ ΔF``; ``F_n, F_t, HF`` are the terms
of ``F₀`` (the preload) and ``dF_n, dF_t, dHF`` those of ``ΔF``, so ``r(λ) = r₀ + λ g``
exactly.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from .certificate import ContactResiduals, contact_residuals
from .errors import InputError, ModelError
from .layout import Forces, Layout
from .lcp import LCP, as_matrix, as_vector

__all__ = ["ContactProblem", "ContactState", "Forces"]


@dataclass(frozen=True)
class ContactState:
    """The state at pseudo-time t: load factor, total contact forces, current gaps, the
    accumulated slip and rigid-body displacement."""

    load: float
    P: np.ndarray
    S_T: np.ndarray
    gap: np.ndarray
    slip: np.ndarray
    q: np.ndarray


_PSD_CHECK_UP_TO = 1600  # 2k: above this only the 2 × 2 principal minors are checked


def _check_flexibility(B: np.ndarray) -> None:
    """The flexibility must be positive semidefinite (a condensed elastic compliance is):
    a negative diagonal or a 2 × 2 principal minor below zero always refuses it; up to
    2k = 1600 its symmetric part is checked as well: a smallest eigenvalue below −1e-6 of the
    largest entry refuses it (found by a Cholesky factorization shifted by that much; the
    Siconos friction problems, printed with 6 digits, reach −5.5e-8 of theirs)."""
    d = np.diag(B)
    scale = float(np.abs(B).max())
    if scale == 0:
        return
    if np.any(d < -1e-12 * scale):
        i = int(np.argmin(d))
        raise InputError(f"B: the flexibility must be positive semidefinite, but its diagonal "
                         f"entry {i} is {d[i]:g}")
    Bs = 0.5 * (B + B.T)
    minor = np.outer(d, d) - Bs**2
    i, j = np.unravel_index(int(np.argmin(minor)), minor.shape)
    if minor[i, j] < -1e-10 * scale**2:
        raise InputError(f"B: the flexibility must be positive semidefinite, but its 2 × 2 "
                         f"principal minor at ({i}, {j}) is {minor[i, j]:g} < 0")
    if B.shape[0] <= _PSD_CHECK_UP_TO:
        # Bs + τ I (τ the tolerance below) has a Cholesky factor iff its eigenvalues are all
        # > −τ: a third of the flops of one eigenvalue, which is computed only to say it
        try:
            sla.cholesky(Bs + 1e-6 * scale * np.eye(B.shape[0]), lower=True,
                         check_finite=False, overwrite_a=True)
            return
        except np.linalg.LinAlgError:
            pass
        lam = float(sla.eigvalsh(Bs, subset_by_index=[0, 0], check_finite=False)[0])
        if lam < -1e-6 * scale:  # data printed with 6 digits are indefinite below that
            raise InputError(f"B: the flexibility must be positive semidefinite, but its "
                             f"symmetric part has the eigenvalue {lam:g}")


def _opt_vector(name, value, n):
    return np.zeros(n) if value is None else as_vector(name, value, n)


@dataclass(frozen=True, eq=False)
class ContactProblem:
    """2D frictional contact of elastic bodies condensed on k contact pairs (eq. (43)–(44)).

    Signs and symbols are those of docs/formulation.md §1–2: ``P ≥ 0`` compresses a pair,
    ``S_T`` is the tangential force on body 1 along the pair's tangent ``t``, ``D_n`` the gap
    and ``D_T`` the slip of body 1 relative to body 2 along ``t`` (a slip opposes ``S_T``).
    The parameters are passed by keyword.

    Parameters
    ----------
    B_nn, B_nt, B_tn, B_tt : (k, k) arrays
        Contact flexibility blocks (length per force): the normal (``n``) or tangential
        (``t``) relative displacement of pair i per unit normal or tangential force at pair
        j; the whole ``B`` must be positive semidefinite.
    mu : float or (k,) array
        Friction coefficient per node, ≥ 0.
    beta : (k,) array
        Initial normal gaps (length; negative = initial interference).
    F_n, F_t : (k,) arrays, optional
        The preload's load terms (length): the normal and tangential relative displacements
        the external preload produces at the pairs when every contact force is zero
        (``B·f`` of a nodal load ``f`` for a spring model); zero by default.
    A_n, A_t : (k, m) arrays, optional
        Rigid-body maps: normal/tangential relative displacement per unit rigid-body unknown.
        ``q`` (length m, in ``Forces.q`` and ``ContactState.q``) is the vector of the
        rigid-body displacements of the bodies held only by contact, not a per-node value.
    HF : (m,) array, optional
        ``Hᵀ F_ext`` of the preload, defined so that ``A_nᵀP + A_tᵀS_T + HF = 0`` is each
        free body's equilibrium (eq. (35)–(36)); with ``q`` the rigid displacement (contact
        forces doing work ``−Aᵀ F_c · q``), ``HF`` is minus the generalized external force.
    dF_n, dF_t, dHF : optional
        The same load terms per unit load factor λ.
    """

    B_nn: np.ndarray
    B_nt: np.ndarray
    B_tn: np.ndarray
    B_tt: np.ndarray
    mu: np.ndarray
    beta: np.ndarray
    F_n: np.ndarray | None = None
    F_t: np.ndarray | None = None
    A_n: np.ndarray | None = None
    A_t: np.ndarray | None = None
    HF: np.ndarray | None = None
    dF_n: np.ndarray | None = None
    dF_t: np.ndarray | None = None
    dHF: np.ndarray | None = None
    name: str = ""
    meta: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        B_nn = as_matrix("B_nn", self.B_nn)
        k = B_nn.shape[0]
        if k == 0:
            raise InputError("B_nn: empty contact set (k = 0)")
        if B_nn.shape != (k, k):
            raise InputError(f"B_nn: must be square, got shape {B_nn.shape}")
        set_ = lambda n, v: object.__setattr__(self, n, v)  # noqa: E731
        set_("B_nn", B_nn)
        for nm in ("B_nt", "B_tn", "B_tt"):
            set_(nm, as_matrix(nm, getattr(self, nm), (k, k)))
        _check_flexibility(self.B)
        mu = as_vector("mu", self.mu, k)
        if np.any(mu < 0):
            raise InputError(f"mu: friction must be ≥ 0, got {mu.min():g} at node {mu.argmin()}")
        set_("mu", mu)
        set_("beta", as_vector("beta", self.beta, k))
        for nm in ("F_n", "F_t", "dF_n", "dF_t"):
            set_(nm, _opt_vector(nm, getattr(self, nm), k))
        if (self.A_n is None) != (self.A_t is None):
            raise InputError("A_n, A_t: give both rigid-body maps or neither")
        if self.A_n is None:
            m = 0
            if self.HF is not None and np.size(self.HF) or self.dHF is not None and np.size(
                self.dHF
            ):
                raise InputError("HF: given without rigid-body maps A_n, A_t")
            set_("A_n", np.zeros((k, 0)))
            set_("A_t", np.zeros((k, 0)))
        else:
            A_n = np.asarray(self.A_n, dtype=float)
            m = A_n.shape[1] if A_n.ndim == 2 else -1
            set_("A_n", as_matrix("A_n", A_n, (k, m) if m >= 0 else None))
            set_("A_t", as_matrix("A_t", self.A_t, (k, m)))
        for nm in ("HF", "dHF"):
            set_(nm, _opt_vector(nm, getattr(self, nm), m))
        if m:
            A = np.vstack([self.A_n, self.A_t])
            sv = np.linalg.svd(A, compute_uv=False)
            if sv.size == 0 or sv[-1] <= 1e-12 * sv[0]:
                _, _, vt = np.linalg.svd(A)
                raise ModelError(
                    "rigid-body unknowns: a rigid motion moves no contact node, so the body "
                    f"is free to fly away along q = {np.round(vt[-1], 6).tolist()}"
                )

    # ------------------------------------------------------------------ sizes
    @property
    def k(self) -> int:
        """Number of contact pairs."""
        return self.B_nn.shape[0]

    @property
    def m(self) -> int:
        """Number of rigid-body unknowns."""
        return self.A_n.shape[1]

    @functools.cached_property
    def layout(self) -> Layout:
        """The layout of this problem's LCP, with its physical data (:mod:`lcpfric.layout`)."""
        return Layout(self.k, self.m, mu=self.mu, B=self.B, A=np.vstack([self.A_n, self.A_t]))

    @functools.cached_property
    def B(self) -> np.ndarray:
        """The full flexibility ``[[B_nn, B_nt], [B_tn, B_tt]]`` (2k × 2k)."""
        B = np.block([[self.B_nn, self.B_nt], [self.B_tn, self.B_tt]])
        B.setflags(write=False)
        return B

    # ------------------------------------------------------------------ the LCP
    def matrix(self) -> np.ndarray:
        """``M`` of eq. (43)."""
        k, m, mu = self.k, self.m, self.mu
        I, Z = np.eye(k), np.zeros
        A_n, A_t = self.A_n, self.A_t
        top = [
            [self.B_nn - self.B_nt * mu, self.B_nt, Z((k, k)), -A_n, A_n],
            [self.B_tn - self.B_tt * mu, self.B_tt, I, -A_t, A_t],
            [np.diag(2 * mu), -I, Z((k, k)), Z((k, m)), Z((k, m))],
        ]
        if m:
            eq = A_n.T - A_t.T * mu
            top += [
                [eq, A_t.T, Z((m, k)), Z((m, m)), Z((m, m))],
                [-eq, -A_t.T, Z((m, k)), Z((m, m)), Z((m, m))],
            ]
        return np.block(top)

    def rhs(self, state: ContactState | None = None, load: float = 0.0) -> np.ndarray:
        """``r`` of eq. (44) for the increment from ``state`` to load factor ``load``.

        With no state: from the unloaded body (zero forces, gaps ``beta``) to the preload
        plus ``load`` times the load pattern. With a state at load ``λ_t``: the gaps are the
        state's, the load terms are ``(load − λ_t) dF``, and ``−B·F_c`` of the forces already
        present is added, so that ``P``, ``S_T`` stay totals and ``D`` are increments.
        """
        if state is None:
            rn = self.beta + self.F_n + load * self.dF_n
            rt = self.F_t + load * self.dF_t
        else:
            dl = load - state.load
            BF = self.B @ np.concatenate([state.P, state.S_T])
            k = self.k
            rn = state.gap - BF[:k] + dl * self.dF_n
            rt = dl * self.dF_t - BF[k:]
        return self.layout.rhs(rn, rt, self.HF + load * self.dHF)

    @functools.cached_property
    def _g(self) -> np.ndarray:
        g = self.layout.rhs(self.dF_n, self.dF_t, self.dHF)
        g.setflags(write=False)
        return g

    def load_direction(self) -> np.ndarray:
        """``g = dr/dλ`` (eq. (56)): exact, the same for every state (read-only)."""
        return self._g

    def lcp(self, state: ContactState | None = None, load: float = 0.0) -> LCP:
        """The LCP of eq. (43)–(44) (see :meth:`rhs` for ``state`` and ``load``).

        ``M`` does not depend on the state or the load: it is built and validated once per
        problem, and every LCP of the problem shares it (so warm starts recognise it)."""
        return self._base_lcp.with_rhs(self.rhs(state, load))

    def with_loads(self, *, F_n, F_t, HF, dF_n, dF_t, dHF) -> ContactProblem:
        """The same bodies (flexibility, friction, gaps, rigid maps: validated once, and the
        same ``M``, so warm starts and factorizations carry over) under other load terms
        (each a vector of the size of the one it replaces)."""
        new = {"F_n": F_n, "F_t": F_t, "HF": HF, "dF_n": dF_n, "dF_t": dF_t, "dHF": dHF}
        out = object.__new__(type(self))
        out.__dict__.update({k: v for k, v in self.__dict__.items() if k != "_g"})
        for name, v in new.items():
            v = np.asarray(v, dtype=float)
            if v.shape != getattr(self, name).shape or not np.all(np.isfinite(v)):
                raise InputError(f"{name}: expected {getattr(self, name).shape[0]} finite "
                                 f"values, got shape {v.shape}")
            v.setflags(write=False)
            object.__setattr__(out, name, v)
        return out

    def preload_only(self) -> ContactProblem:
        """This problem without its load pattern (:meth:`with_loads`): the preload alone,
        for a :class:`~lcpfric.stepping.PatternHistory` that brings the patterns."""
        return self.with_loads(F_n=self.F_n, F_t=self.F_t, HF=self.HF, dF_n=np.zeros(self.k),
                               dF_t=np.zeros(self.k), dHF=np.zeros(self.m))

    @functools.cached_property
    def _base_lcp(self) -> LCP:
        return LCP(self.matrix(), self.rhs(), layout=self.layout, name=self.name)

    # ------------------------------------------------------------------ results
    def forces(self, solution) -> Forces:
        """Per-node ``P, S_T, D_n, D_T, q`` of a :class:`~lcpfric.Solution` (or a pair
        ``(w, z)``): :meth:`lcpfric.layout.Layout.forces`."""
        w, z = (solution.w, solution.z) if hasattr(solution, "w") else solution
        return self.layout.forces(w, z)

    def units(self):
        """Physical units of the LCP's rows and columns
        (:meth:`lcpfric.layout.Layout.units`)."""
        return self.layout.units()

    def contact_residuals(self, w, z, r) -> ContactResiduals:
        """The contact conditions of ``(w, z)``, node by node
        (:func:`lcpfric.certificate.contact_residuals`)."""
        return contact_residuals(self.layout, w, z, r)

    def initial_state(self) -> ContactState:
        """The unloaded state: zero forces, gaps ``beta``, no slip, load 0 (no preload)."""
        k = self.k
        return ContactState(0.0, np.zeros(k), np.zeros(k), self.beta.copy(), np.zeros(k),
                            np.zeros(self.m))

    def advance(self, state: ContactState | None, solution, load: float) -> ContactState:
        """The state after the increment ``solution`` solved, ending at ``load``.

        ``slip`` accumulates the relative tangential displacement ``D_T`` at every node, open
        ones included (there it is relative motion, not frictional slip)."""
        f = self.forces(solution)
        prev = self.initial_state() if state is None else state
        return ContactState(float(load), f.P.copy(), f.S_T.copy(), f.D_n.copy(),
                            prev.slip + f.D_T, prev.q + f.q)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_fc2d(cls, W, q, mu, *, name: str = "") -> ContactProblem:
        """From a Siconos-style 2D friction problem ``u = W r + q``.

        Contact i has ``(u_n, u_t) = u[2i:2i+2]`` and ``(r_n, r_t) = r[2i:2i+2]``, so
        ``P = r_n``, ``S_T = r_t``, ``D_n = u_n``, ``D_T = u_t``; ``beta = q_n`` and
        ``F_t = q_t``. Siconos' sliding rule (``r_t = −μ r_n sign(u_t)``) is ours.
        """
        W = as_matrix("W", W)
        q = as_vector("q", q, W.shape[0])
        if W.shape[0] != W.shape[1] or W.shape[0] % 2:
            raise InputError(f"W: expected a square matrix of even size, got {W.shape}")
        k = W.shape[0] // 2
        return cls(
            B_nn=W[0::2, 0::2], B_nt=W[0::2, 1::2], B_tn=W[1::2, 0::2], B_tt=W[1::2, 1::2],
            mu=as_vector("mu", mu, k), beta=q[0::2], F_t=q[1::2], name=name,
        )

"""Active set, sensitivity ``dx/dλ = C⁻¹ g`` and the ratio test (paper eq. (53)–(66)).

On a complementary basis (``basis[i]`` True where ``w_i`` is basic) the basic values ``x`` of
the LCP ``z = M w + r(λ)`` solve ``C x = r(λ)`` with the basis matrix ``C`` of
:meth:`LCP.basis_matrix`; with ``r(λ) = r₀ + λ g`` (eq. (56)) they are linear,
``x(λ) = C⁻¹ r₀ + λ C⁻¹ g``, for as long as the basis stays feasible. The paper writes the
same derivative as ``D = −M⁻¹Gᵀ`` (eq. (57)) when every ``w`` is basic.

Pairs. Each node i owns the pairs ``P⊥D_n``, ``T+⊥D_T+``, ``D_T−⊥T−``; the rigid-body pairs
``q±⊥V±`` belong to no node. Two kinds of pair carry no sign information and are left out of
the ratio test (they are *structural*): the ``q±/V±`` pairs (``q`` is free, ``V± = 0``) and the
tangential pairs of an open node (``P = S_T = 0`` there, so ``T± ≡ 0`` and only
``D_T = D_T+ − D_T−`` matters). Every other basic value is *signed*: it must stay ≥ 0.

Status of a node, from values (tolerances below, ``tol`` relative):

============ ==========================================================================
open         ``P ≤ tol·f`` (``f`` the largest ``|P|, |S_T|``); includes grazing, ``D_n = 0``
slip+        closed and ``D_T > tol·d`` (then ``T+ = 0``: ``S_T = −μP``)
slip−        closed and ``D_T < −tol·d`` (then ``T− = 0``: ``S_T = +μP``)
stick        closed otherwise (``|S_T| ≤ μP``)
============ ==========================================================================

with ``d`` the displacement scale *of the increment*: the largest of ``|D_T|``, what the
load increment moves (``|Δλ g|``) and what the change of contact forces moves (the largest
diagonal flexibility times ``|ΔP|, |ΔS_T|``); from the unloaded body, the displacement
entries of ``r``. (Not the totals: with 400 increments a slip of 1e-9 per increment is
real although the gaps and ``B F`` are 1e1.) Given the certificate's tolerance, a slip must
also exceed what the certificate can tell from zero in the node's ``D_T+`` row
(``cert_tol`` times that row's scale, :mod:`lcpfric.certificate`). During a sensitivity step
(:func:`step_status`) the same rule applies to the rates ``dx/dλ`` for the slip direction
and to the midpoint values for open/closed.
"""

from __future__ import annotations

import enum

import numpy as np

from .basis import BasisFactor, SingularBasis
from .errors import InputError

__all__ = [
    "NodeStatus", "node_status", "step_status", "basis_status", "signed_mask",
    "basic_values", "SingularBasis", "ratio_test", "canonical_point", "physical_rates",
]

class NodeStatus(enum.Enum):
    """Contact status of one node during a load step."""

    OPEN = "open"
    STICK = "stick"
    SLIP_PLUS = "slip+"
    SLIP_MINUS = "slip-"

    def __str__(self) -> str:
        return self.value

    @property
    def closed(self) -> bool:
        return self is not NodeStatus.OPEN


# (P basic, T+ basic, D_T- basic) for each status; open uses (T+, D_T-) for its free D_T
_NODE_BASIS = {
    NodeStatus.OPEN: (False, True, True),
    NodeStatus.STICK: (True, True, False),
    NodeStatus.SLIP_PLUS: (True, False, False),
    NodeStatus.SLIP_MINUS: (True, True, True),
}


def _blocks(lcp):
    if lcp.layout is None:
        raise InputError("lcp: the sensitivity analysis needs the layout of eq. (43)")
    return lcp.layout.k, lcp.layout.m


def _scales(lcp, w, z, start=None, load_step: float = 0.0, g=None):
    """``(f, d)``: the force scale of the totals and the displacement scale of the
    increment (module docstring); ``start`` holds ``(P, S_T)`` at the increment's start."""
    k, _ = _blocks(lcp)
    P, Tp = w[:k], w[k:2 * k]
    mu = lcp.layout.mu
    S = Tp - mu * P
    f = max(np.abs(P).max(), np.abs(S).max(), 1e-300)
    DT = z[k:2 * k] - w[2 * k:3 * k]
    if start is None:
        moved = np.abs(lcp.r[:2 * k]).max()
    else:
        g = 0.0 if g is None else np.asarray(g)[:2 * k]
        dF = max(np.abs(P - start[0]).max(), np.abs(S - start[1]).max())
        moved = max(abs(load_step) * np.abs(g).max(initial=0.0), dF * _flex(lcp))
    d = max(np.abs(DT).max(), moved, 1e-300)
    return f, d


def _flex(lcp) -> float:
    """The largest diagonal flexibility: displacement per unit force."""
    lay = lcp.layout
    return float(lay.flexibility.max()) if lay.physical else 0.0


_BY_CODE = (NodeStatus.STICK, NodeStatus.OPEN, NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS)


def _classify(P, DT, p_tol: float, d_tol: float) -> tuple[NodeStatus, ...]:
    """Open where ``P ≤ p_tol``; else slip± where ``±D_T > d_tol``; else stick."""
    code = np.where(P <= p_tol, 1, np.where(DT > d_tol, 2, np.where(DT < -d_tol, 3, 0)))
    return tuple(_BY_CODE[c] for c in code.tolist())


def node_status(lcp, w, z, *, tol: float = 1e-8, start=None, load_step: float = 0.0,
                cert_tol: float | None = None, g=None) -> tuple[NodeStatus, ...]:
    """Status of each node from the values ``(w, z)`` of an increment solution (see the
    module docstring for the rule and its tolerances).

    ``start``: ``(P, S_T)`` at the start of the increment and ``load_step`` its Δλ (None:
    the increment from the unloaded body); ``cert_tol``: the certificate's tolerance the
    solution was accepted at."""
    k, _ = _blocks(lcp)
    w, z = np.asarray(w, float), np.asarray(z, float)
    f, d = _scales(lcp, w, z, start, load_step, g)
    DT = z[k:2 * k] - w[2 * k:3 * k]
    d_tol = np.full(k, tol * d)
    if cert_tol is not None:  # what the certificate cannot tell from zero in the D_T+ rows
        rows = slice(k, 2 * k)
        terms = np.abs(lcp.M[rows]) @ np.abs(w) + np.abs(lcp.r[rows])
        d_tol = np.maximum(d_tol, cert_tol * np.maximum(lcp.scales(w).z_floor[rows], terms))
    return _classify(w[:k], DT, tol * f, d_tol)


def step_status(lcp, basis, x0, dx, h, *, tol: float = 1e-8) -> tuple[NodeStatus, ...]:
    """Status of each node during a step of size ``h`` on ``basis``: open or closed from the
    values at the step's midpoint, the slip direction from the rates ``dx`` (scale-free, so
    that a short step is classified as well as a long one)."""
    k, _ = _blocks(lcp)
    b = np.asarray(basis, bool)
    x0, dx = np.asarray(x0, float), np.asarray(dx, float)
    closed = b[:k]
    xm = x0[:2 * k] + 0.5 * h * dx[:2 * k]  # P, T+ rows at the midpoint (canonical: 0 if
    Pm = np.where(closed, xm[:k], 0.0)  # not basic, and T+ = 0 at open nodes)
    Tm = np.where(closed & b[k:2 * k], xm[k:], 0.0)
    mu = lcp.layout.mu
    f = max(np.abs(Pm).max(), np.abs(Tm - mu * Pm).max(), 1e-300)
    wr, zr = lcp.point_from_basis(b, dx)
    DT = zr[k:2 * k] - wr[2 * k:3 * k]
    fr = max(np.abs(wr[:k]).max(), np.abs(wr[k:2 * k]).max())
    d = max(np.abs(zr[:k]).max(), np.abs(DT).max(), fr * _flex(lcp), 1e-300)
    return _classify(Pm, DT, tol * f, tol * d)


def basis_status(lcp, basis) -> tuple[NodeStatus, ...]:
    """Status of each node implied by a complementary basis (the status during a step)."""
    k, _ = _blocks(lcp)
    b = np.asarray(basis, bool)
    out = []
    for i in range(k):
        if not b[i]:
            out.append(NodeStatus.OPEN)
        elif not b[k + i]:
            out.append(NodeStatus.SLIP_PLUS)
        elif b[2 * k + i]:
            out.append(NodeStatus.SLIP_MINUS)
        else:
            out.append(NodeStatus.STICK)
    return tuple(out)


def signed_mask(lcp, basis) -> np.ndarray:
    """Indices whose basic value must stay ≥ 0: ``P`` or ``D_n`` of every node, and the
    tangential pairs of closed nodes (structural pairs excluded, module docstring)."""
    k, m = _blocks(lcp)
    b = np.asarray(basis, bool)
    mask = np.zeros(lcp.n, bool)
    mask[:k] = True
    mask[k:2 * k] = b[:k]
    mask[2 * k:3 * k] = b[:k]
    return mask


def basic_values(lcp, basis, *rhs, factor=None) -> tuple[np.ndarray, ...]:
    """``C⁻¹ v`` for each right-hand side ``v`` (e.g. ``r₀`` and ``g``), one LU of ``C``.

    ``factor``: a backend's factorization of this very basis (``Solution.factor`` with a
    ``solve`` method, for the same ``M`` and basis), or a
    :class:`~lcpfric.basis.BasisFactor` of any basis of the same ``M`` (updated to this
    one); then no LU is needed (or only when the bases are far apart).

    Raises
    ------
    SingularBasis
        When a pivot of the LU is below ``1e-13`` of the largest.
    """
    if (factor is not None and hasattr(factor, "solve") and getattr(factor, "M", None) is lcp.M
            and factor.basis is not None and np.array_equal(factor.basis, basis)):
        return tuple(factor.solve(np.column_stack(rhs)).T)
    if isinstance(factor, BasisFactor) and factor.M is lcp.M:
        return tuple(factor.with_basis(basis).solve(np.column_stack(rhs)).T)
    return tuple(BasisFactor(lcp, basis).solve(np.column_stack(rhs)).T)


def ratio_test(x0, dx, mask, *, rtol: float = 1e-12, unit=None) -> tuple[float, int | None]:
    """The next event: the smallest ``h > 0`` at which a signed basic value reaches zero.

    ``h = min over i in mask with dx_i < 0 of max(x0_i, 0) / (−dx_i)`` (the paper's cases
    (59), (61), (64)–(65)). Rates with ``|dx_i| / unit_i ≤ rtol · max |dx / unit|`` count as
    zero (``unit``: each basic value's scale, :meth:`BasisFactor.unit`, so that forces and
    displacements are compared in the same terms; default 1). Returns ``(inf, None)`` when
    no value decreases.
    """
    x0, dx = np.asarray(x0, float), np.asarray(dx, float)
    rel = dx if unit is None else dx / unit
    cut = rtol * max(np.abs(rel).max(), 1e-300)
    cand = np.flatnonzero(np.asarray(mask, bool) & (rel < -cut))
    if cand.size == 0:
        return float("inf"), None
    h = np.maximum(x0[cand], 0.0) / -dx[cand]
    j = int(np.flatnonzero(h <= h.min() * (1 + 1e-9))[0])  # ties: the first pair (P before T±)
    return float(h[j]), int(cand[j])


def canonical_point(lcp, basis, x, *, atol=0.0) -> tuple[np.ndarray, np.ndarray]:
    """``(w, z)`` from basic values, with the structural pairs written canonically
    (``D_T± = max(±D_T, 0)``, ``T± = 0`` at open nodes; ``q± = max(±q, 0)``, ``V± = 0``) and
    signed values in ``[−atol, 0)`` set to zero (``atol``: a number, or ``(aw, az)``: one per
    entry of ``w`` and of ``z``)."""
    k, m = _blocks(lcp)
    w, z = lcp.point_from_basis(basis, x)  # new arrays
    op = ~np.asarray(basis[:k], bool)
    DT = z[k:2 * k] - w[2 * k:3 * k]
    w[k:2 * k][op] = 0.0
    z[2 * k:3 * k][op] = 0.0
    z[k:2 * k][op] = np.maximum(DT[op], 0.0)
    w[2 * k:3 * k][op] = np.maximum(-DT[op], 0.0)
    if m:
        q = w[3 * k:3 * k + m] - w[3 * k + m:]
        w[3 * k:3 * k + m], w[3 * k + m:] = np.maximum(q, 0.0), np.maximum(-q, 0.0)
        z[3 * k:] = 0.0
    aw, az = atol if isinstance(atol, tuple) else (atol, atol)
    for a, t in ((w, aw), (z, az)):
        a[(a < 0) & (a >= -t)] = 0.0
    return w, z


def physical_rates(lcp, basis, dx) -> np.ndarray:
    """``(P', S_T', D_n', D_T', q')`` stacked, from basic rates ``dx`` on ``basis``."""
    k, m = _blocks(lcp)
    w, z = lcp.point_from_basis(basis, dx)
    mu = lcp.layout.mu
    P, S = w[:k], w[k:2 * k] - mu * w[:k]
    return np.concatenate([P, S, z[:k], z[k:2 * k] - w[2 * k:3 * k],
                           w[3 * k:3 * k + m] - w[3 * k + m:]])

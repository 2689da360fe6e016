"""Active set, sensitivity ``dx/dλ = C⁻¹ g`` and the ratio test (paper eq. (53)–(66)).

On a complementary basis (``basis[i]`` True where ``w_i`` is basic) the basic values ``x`` of
the LCP ``z = M w + r(λ)`` solve ``C x = r(λ)`` with the basis matrix ``C`` of
:meth:`LCP.basis_matrix`; with ``r(λ) = r₀ + λ g`` (eq. (56)) they are linear,
``x(λ) = C⁻¹ r₀ + λ C⁻¹ g``, for as long as the basis stays feasible. The paper writes the
same derivative as ``D = −M⁻¹Gᵀ`` (eq. (55)) when every ``w`` is basic.

Pairs (:mod:`lcpfric.layout`). Two kinds of pair carry no sign information and are left out
of the ratio test (they are *structural*, :meth:`~lcpfric.layout.Layout.signed`): the
``q±/V±`` pairs (``q`` is free, ``V± = 0``) and the tangential pairs of an open node
(``P = S_T = 0`` there, so ``T± ≡ 0`` and only ``D_T = D_T+ − D_T−`` matters). Every other
basic value is *signed*: it must stay ≥ 0.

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

import numpy as np

from ..errors import InputError
from ..layout import ORDER, Layout, NodeStatus
from .basis import BasisFactor
from .tolerances import DEFAULT, Tolerances

__all__ = ["node_status", "step_status", "basic_values", "ratio_test", "canonical_point",
           "layout_of"]


def layout_of(lcp) -> Layout:
    """The LCP's layout of eq. (43); an InputError for a plain LCP."""
    if lcp.layout is None:
        raise InputError("lcp: the sensitivity analysis needs the layout of eq. (43)")
    return lcp.layout


def _flex(lay: Layout) -> float:
    """The largest flexibility: displacement per unit force (0 without one)."""
    return float(lay.flexibility.max()) if lay.physical else 0.0


def _classify(P, DT, p_tol: float, d_tol) -> tuple[NodeStatus, ...]:
    """Open where ``P ≤ p_tol``; else slip± where ``±D_T > d_tol``; else stick."""
    code = np.where(P <= p_tol, 0, np.where(DT > d_tol, 2, np.where(DT < -d_tol, 3, 1)))
    return tuple(ORDER[c] for c in code.tolist())


def node_status(lcp, w, z, *, tol: float = DEFAULT.status, start=None,
                load_step: float = 0.0, cert_tol: float | None = None,
                g=None) -> tuple[NodeStatus, ...]:
    """Status of each node from the values ``(w, z)`` of an increment solution (see the
    module docstring for the rule and its tolerances).

    ``start``: ``(P, S_T)`` at the start of the increment, ``load_step`` its Δλ and ``g``
    the load direction ``dr/dλ`` (``start`` None: the increment from the unloaded body);
    ``cert_tol``: the certificate's tolerance the solution was accepted at."""
    lay = layout_of(lcp)
    f = lay.forces(w, z)
    force = max(np.abs(f.P).max(), np.abs(f.S_T).max(), 1e-300)
    if start is None:
        moved = np.abs(lcp.r[lay.displacements]).max()
    else:
        gd = 0.0 if g is None else np.abs(np.asarray(g)[lay.displacements]).max(initial=0.0)
        dF = max(np.abs(f.P - start[0]).max(), np.abs(f.S_T - start[1]).max())
        moved = max(abs(load_step) * gd, dF * _flex(lay))
    d = max(np.abs(f.D_T).max(), moved, 1e-300)
    d_tol = np.full(lay.k, tol * d)
    if cert_tol is not None:  # what the certificate cannot tell from zero in the D_T+ rows
        rows = lay.D_T_plus
        terms = np.abs(lcp.M[rows]) @ np.abs(w) + np.abs(lcp.r[rows])
        d_tol = np.maximum(d_tol, cert_tol * np.maximum(lcp.scales(w).z_floor[rows], terms))
    return _classify(f.P, f.D_T, tol * force, d_tol)


def step_status(lcp, basis, x0, dx, h, *, tol: float = DEFAULT.status
                ) -> tuple[NodeStatus, ...]:
    """Status of each node during a step of size ``h`` on ``basis``: open or closed from the
    values at the step's midpoint, the slip direction from the rates ``dx`` (scale-free, so
    that a short step is classified as well as a long one)."""
    lay = layout_of(lcp)
    b = np.asarray(basis, bool)
    x0, dx = np.asarray(x0, float), np.asarray(dx, float)
    closed = b[lay.P]
    # P and T+ at the midpoint, canonical: 0 where not basic, and T+ = 0 at open nodes
    Pm = np.where(closed, x0[lay.P] + 0.5 * h * dx[lay.P], 0.0)
    Tm = np.where(closed & b[lay.T_plus], x0[lay.T_plus] + 0.5 * h * dx[lay.T_plus], 0.0)
    f = max(np.abs(Pm).max(), np.abs(Tm - lay.mu * Pm).max(), 1e-300)
    rate = lay.forces(*lcp.point_from_basis(b, dx))
    fr = max(np.abs(rate.P).max(), np.abs(rate.T_plus).max())
    d = max(np.abs(rate.D_n).max(), np.abs(rate.D_T).max(), fr * _flex(lay), 1e-300)
    return _classify(Pm, rate.D_T, tol * f, tol * d)


def basic_values(lcp, basis, *rhs, factor=None, tolerances: Tolerances = DEFAULT
                 ) -> tuple[np.ndarray, ...]:
    """``C⁻¹ v`` for each right-hand side ``v`` (e.g. ``r₀`` and ``g``), one LU of ``C``.

    ``factor``: a backend's factorization of this very basis (``Solution.factor`` with a
    ``solve`` method, for the same ``M`` and basis), or a
    :class:`~lcpfric.stepping.basis.BasisFactor` of any basis of the same ``M`` (updated to
    this one); then no LU is needed (or only when the bases are far apart).

    Raises
    ------
    SingularBasis
        When a pivot of the LU is below ``tolerances.singular`` of the largest.
    """
    if (factor is not None and hasattr(factor, "solve") and getattr(factor, "M", None) is lcp.M
            and factor.basis is not None and np.array_equal(factor.basis, basis)):
        return tuple(factor.solve(np.column_stack(rhs)).T)
    if isinstance(factor, BasisFactor) and factor.M is lcp.M:
        return tuple(factor.with_basis(basis).solve(np.column_stack(rhs)).T)
    F = BasisFactor(lcp, basis, tolerances=tolerances)
    return tuple(F.solve(np.column_stack(rhs)).T)


def ratio_test(x0, dx, mask, *, rtol: float = DEFAULT.ratio, unit=None,
               tie: float = DEFAULT.tie) -> tuple[float, int | None]:
    """The next event: the smallest ``h > 0`` at which a signed basic value reaches zero.

    ``h = min over i in mask with dx_i < 0 of max(x0_i, 0) / (−dx_i)`` (the paper's cases
    (59), (61), (64)–(65)). Rates with ``|dx_i| / unit_i ≤ rtol · max |dx / unit|`` count as
    zero (``unit``: each basic value's scale, :meth:`BasisFactor.unit`, so that forces and
    displacements are compared in the same terms; default 1). Steps within ``(1 + tie)`` of
    the smallest are ties, of which the first index is taken (``P`` before ``T±``). Returns
    ``(inf, None)`` when no value decreases.
    """
    x0, dx = np.asarray(x0, float), np.asarray(dx, float)
    rel = dx if unit is None else dx / unit
    cut = rtol * max(np.abs(rel).max(), 1e-300)
    cand = np.flatnonzero(np.asarray(mask, bool) & (rel < -cut))
    if cand.size == 0:
        return float("inf"), None
    h = np.maximum(x0[cand], 0.0) / -dx[cand]
    j = int(np.flatnonzero(h <= h.min() * (1 + tie))[0])
    return float(h[j]), int(cand[j])


def canonical_point(lcp, basis, x, *, atol=0.0) -> tuple[np.ndarray, np.ndarray]:
    """``(w, z)`` from basic values, with the structural pairs written canonically
    (:meth:`lcpfric.layout.Layout.canonical`) and signed values in ``[−atol, 0)`` set to
    zero (``atol``: a number, or ``(aw, az)``: one per entry of ``w`` and of ``z``)."""
    w, z = layout_of(lcp).canonical(basis, *lcp.point_from_basis(basis, x))
    aw, az = atol if isinstance(atol, tuple) else (atol, atol)
    for a, t in ((w, aw), (z, az)):
        a[(a < 0) & (a >= -t)] = 0.0
    return w, z

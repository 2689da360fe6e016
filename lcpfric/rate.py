"""The rate problem at a degenerate point, and the basis of a solution known by its values.

At the start of every increment the pairs of slipping nodes are degenerate (``T± = 0`` and
``D_T± = 0``), as are grazing nodes (``P = D_n = 0``): several complementary bases reproduce
the same point, each with its own derivative ``dx/dλ = C⁻¹g`` (the paper's remark after
eq. (57): "different sensitivity matrices D … each a directional derivative"). The right
ones are those whose basic values stay ≥ 0 for a small positive increment in the loading
direction ``g``: the solutions of the *rate problem*. Here each node with a choice is given
its admissible statuses (open, stick, slip+, slip−) and every combination is tried, each by
a Woodbury update of one factorization; several distinct solutions mean the quasi-static
path branches, none that it cannot go on without a jump (FORMULATION.md §5).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .sensitivity import (
    _NODE_BASIS,
    _SINGULAR,
    NodeStatus,
    SingularBasis,
    _blocks,
    _lu_solve_columns,
    basic_values,
    physical_rates,
    signed_mask,
)

__all__ = ["RateSolution", "rate_solutions", "ActiveSet", "active_set"]


def _solve_columns(lcp, basis, U):
    C = lcp.basis_matrix(basis)
    lu, piv = sla.lu_factor(C, check_finite=False)
    d = np.abs(np.diag(lu))
    if d.min() <= _SINGULAR * max(d.max(), 1e-300):
        raise SingularBasis(int(np.argmin(d)), "")
    return _lu_solve_columns((lu, piv), U)


def _combo_rates(lcp, basis, g, J, y, Z):
    """``C⁻¹ g`` on ``basis``, which differs from the base (``J`` columns unit) only in the
    columns ``J`` where ``w`` is basic: a Woodbury update of ``y = C_base⁻¹ g``, or a fresh
    LU when the base itself is singular. None where ``C`` is singular."""
    if y is None:
        try:
            return basic_values(lcp, basis, g)[0]
        except SingularBasis:
            return None
    sel = np.flatnonzero(basis[J])
    if sel.size == 0:
        return y
    W = J[sel]
    cap = np.eye(sel.size) + Z[np.ix_(W, sel)]
    if np.linalg.cond(cap) > 1e12:
        return None
    return y - Z[:, sel] @ np.linalg.solve(cap, y[W])


@dataclass(frozen=True)
class RateSolution:
    """One directional solution of the rate problem: a basis valid for small ``δλ > 0``."""

    basis: np.ndarray
    dx: np.ndarray | None  # None when no pair was degenerate (nothing to choose)
    rates: np.ndarray | None  # physical_rates


def _candidates(lcp, w, z, atol):
    """Admissible statuses of each node given which of its values are (near) zero."""
    k, _ = _blocks(lcp)
    pos_w, pos_z = w > atol, z > atol
    out = []
    for i in range(k):
        a, b, c = i, k + i, 2 * k + i
        can_closed, can_open = not pos_z[a], not pos_w[a]
        if pos_w[a] and pos_z[a]:  # not complementary: keep the larger
            can_closed, can_open = w[a] >= z[a], w[a] < z[a]
        c_ = []
        if can_open:
            c_.append(NodeStatus.OPEN)
        if can_closed:
            tp_ok, dtp_ok = not pos_z[b], not pos_w[b]  # T+ basic / D_T+ basic allowed
            dtm_ok, tm_ok = not pos_z[c], not pos_w[c]  # D_T- basic / T- basic allowed
            for st, ok in ((NodeStatus.STICK, tp_ok and tm_ok),
                           (NodeStatus.SLIP_PLUS, dtp_ok and tm_ok),
                           (NodeStatus.SLIP_MINUS, tp_ok and dtm_ok)):
                if ok:
                    c_.append(st)
            if not c_:  # both slips' values positive (an inexact solution): larger wins
                dt = z[b] - w[c]
                c_.append(NodeStatus.SLIP_PLUS if dt >= 0 else NodeStatus.SLIP_MINUS)
        out.append(c_)
    return out


def _basis_from(lcp, statuses, q_sign):
    k, m = _blocks(lcp)
    b = np.zeros(lcp.n, bool)
    for i, st in enumerate(statuses):
        b[i], b[k + i], b[2 * k + i] = _NODE_BASIS[st]
    if m:
        b[3 * k:3 * k + m] = q_sign >= 0
        b[3 * k + m:] = q_sign < 0
    return b


def rate_solutions(lcp, w, z, g, *, tol: float = 1e-9, max_combinations: int = 256):
    """Every directional solution of the rate problem at ``(w, z)`` for the direction ``g``.

    Nodes whose values leave a choice (degenerate pairs, both members ``≤ tol·scale``) are
    enumerated over their admissible statuses; a combination is a solution when its basis
    is nonsingular and every signed basic value that is zero now has a rate ``≥ −tol·‖dx‖``.
    Returns a list of :class:`RateSolution` with distinct physical rates (several: the path
    branches; none: it cannot continue quasi-statically, a jump), or None when the number of
    combinations exceeds ``max_combinations``.
    """
    k, m = _blocks(lcp)
    w, z, g = (np.asarray(a, float) for a in (w, z, g))
    atol = tol * max(1.0, np.max(np.abs(w)), np.max(np.abs(z)))
    cands = _candidates(lcp, w, z, atol)
    if np.prod([len(c) for c in cands], dtype=float) > max_combinations:
        return None
    q_sign = w[3 * k:3 * k + m] - w[3 * k + m:] if m else np.zeros(0)
    zero = (w <= atol) & (z <= atol)
    multi = [i for i, c in enumerate(cands) if len(c) > 1]
    if not multi:  # nothing degenerate: the one basis the values give (dx left to the caller)
        return [RateSolution(_basis_from(lcp, [c[0] for c in cands], q_sign), None, None)]
    J = np.array([j for i in multi for j in (i, k + i, 2 * k + i)], dtype=int)
    base = _basis_from(lcp, [c[0] for c in cands], q_sign)
    base[J] = False  # z basic: unit columns, replaced per combination (Woodbury)
    try:
        (y,) = basic_values(lcp, base, g)
        Z = _solve_columns(lcp, base, -lcp.M[:, J] - np.eye(lcp.n)[:, J])
    except SingularBasis:
        y = Z = None
    found: list[RateSolution] = []
    for statuses in itertools.product(*(cands[i] for i in multi)):
        full = [c[0] for c in cands]
        for i, st in zip(multi, statuses, strict=True):
            full[i] = st
        basis = _basis_from(lcp, full, q_sign)
        dx = _combo_rates(lcp, basis, g, J, y, Z)
        if dx is None:
            continue
        check = signed_mask(lcp, basis) & zero
        if np.any(dx[check] < -tol * max(np.max(np.abs(dx)), 1e-300)):
            continue
        rates = physical_rates(lcp, basis, dx)
        scale = max(np.max(np.abs(rates)), 1e-300)
        if not any(np.max(np.abs(s.rates - rates)) <= 1e3 * tol * scale for s in found):
            found.append(RateSolution(basis, dx, rates))
    return found


@dataclass(frozen=True)
class ActiveSet:
    """A complementary basis identified from a solution, with what was ambiguous."""

    basis: np.ndarray
    degenerate: np.ndarray  # pairs with both members ≤ atol
    atol: float
    branches: int  # rate-problem solutions found among the degenerate choices (−1: skipped)


def active_set(lcp, w, z, g=None, *, tol: float = 1e-9) -> ActiveSet:
    """The basis of a solution known only by its values (QP backends).

    Clear pairs are decided by the larger member; the statuses of nodes with degenerate
    pairs (both members ``≤ tol·max(1, ‖w‖∞, ‖z‖∞)``) are decided by the rate problem in the
    direction ``g`` (:func:`rate_solutions`), never by thresholds alone; without ``g``, or
    when the rate problem has no unique answer, the first admissible status is taken.
    """
    k, m = _blocks(lcp)
    w, z = np.asarray(w, float), np.asarray(z, float)
    atol = tol * max(1.0, np.max(np.abs(w)), np.max(np.abs(z)))
    deg = (w <= atol) & (z <= atol)
    branches = -1
    if g is not None:
        sols = rate_solutions(lcp, w, z, g, tol=tol)
        if sols is not None:
            branches = len(sols)
            if sols:
                return ActiveSet(sols[0].basis, deg, atol, branches)
    cands = _candidates(lcp, w, z, atol)
    q_sign = w[3 * k:3 * k + m] - w[3 * k + m:] if m else np.zeros(0)
    return ActiveSet(_basis_from(lcp, [c[0] for c in cands], q_sign), deg, atol, branches)

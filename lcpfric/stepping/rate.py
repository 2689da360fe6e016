"""The rate problem at a degenerate point, and the basis of a solution known by its values.

At the start of every increment the pairs of slipping nodes are degenerate (``T± = 0`` and
``D_T± = 0``), as are grazing nodes (``P = D_n = 0``): several complementary bases reproduce
the same point, each with its own derivative ``dx/dλ = C⁻¹g`` (the paper's remark after
eq. (57): "different sensitivity matrices D … each a directional derivative"). The right
ones are those whose basic values stay ≥ 0 for a small positive increment in the loading
direction ``g``: the solutions of the *rate problem*. Here each node with a choice is given
its admissible statuses (open, stick, slip+, slip−) and every combination is tried, all at
once by low-rank updates of one factorization
(:class:`~lcpfric.stepping.basis.BasisFactor`); several distinct solutions mean the
quasi-static path branches, none that it cannot go on without a jump (docs/formulation.md §5).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy.linalg.lapack import dgecon, dgetrf

from ..layout import BITS as _BITS
from .basis import BasisFactor, SingularBasis
from .sensitivity import layout_of
from .tolerances import DEFAULT

__all__ = ["RateSolution", "rate_solutions", "ActiveSet", "active_set", "zero_tolerance"]


@dataclass(frozen=True)
class RateSolution:
    """One directional solution of the rate problem: a basis valid for small ``δλ > 0``."""

    basis: np.ndarray
    dx: np.ndarray | None  # None when no pair was degenerate (nothing to choose)
    rates: np.ndarray | None  # physical_rates


def zero_tolerance(lcp, tol: float, scales=None) -> tuple[np.ndarray, np.ndarray]:
    """``(aw, az)``: below ``aw_j`` a ``w_j``, below ``az_i`` a ``z_i`` counts as zero: ``tol``
    times the problem's scales (:class:`lcpfric.certificate.Scales`; default the LCP's own),
    so that the rule is the same in any units. A stepper passes the scales of the whole
    problem: the increment LCP at a state with no force and no gap has none of its own."""
    sc = lcp.scales() if scales is None else scales
    return tol * sc.w_floor, tol * sc.z_floor


def _allowed(lcp, w, z, atol) -> np.ndarray:
    """``(k, 4)`` booleans: which statuses of :data:`lcpfric.layout.ORDER` each node
    admits, given which of its values are (near) zero (``atol = (aw, az)``,
    :func:`zero_tolerance`)."""
    lay = layout_of(lcp)
    k = lay.k
    aw, az = atol
    pw = lay.by_pair(w > aw)
    pz = lay.by_pair(z > az)
    wa, za = w[lay.P], z[lay.D_n]
    both = pw[0] & pz[0]  # not complementary: keep the larger
    can_closed = np.where(both, wa >= za, ~pz[0])
    can_open = np.where(both, wa < za, ~pw[0])
    tm_ok = can_closed & ~pw[2]
    tp_ok = ~pz[1]
    out = np.empty((k, 4), dtype=bool)
    out[:, 0] = can_open
    out[:, 1] = tm_ok & tp_ok
    out[:, 2] = tm_ok & ~pw[1]
    out[:, 3] = can_closed & tp_ok & ~pz[2]
    stuck = can_closed & ~(out[:, 1] | out[:, 2] | out[:, 3])  # both slips' values > 0
    if stuck.any():  # (an inexact solution): the sign of D_T decides
        dt = lay.slip(w, z)
        out[:, 2] |= stuck & (dt >= 0)
        out[:, 3] |= stuck & (dt < 0)
    return out


def rate_solutions(lcp, w, z, g, *, tol: float = DEFAULT.zero,
                   max_combinations: int = DEFAULT.max_combinations, factor=None, scales=None,
                   tolerances=DEFAULT):
    """Every directional solution of the rate problem at ``(w, z)`` for the direction ``g``.

    Nodes whose values leave a choice (degenerate pairs, both members zero to ``tol``
    relative, :func:`zero_tolerance`) are
    enumerated over their admissible statuses; a combination is a solution when its basis
    is nonsingular and every signed basic value that is zero now has a rate ``≥ −tol·‖dx‖``.
    Returns a list of :class:`RateSolution` with distinct physical rates (several: the path
    branches; none: it cannot continue quasi-statically, a jump), or None when the number of
    combinations exceeds ``max_combinations``.

    ``factor``: a :class:`~lcpfric.stepping.basis.BasisFactor` of any basis of ``lcp.M`` near these
    (e.g. the last step's); each combination is then a low-rank update of it. ``scales``:
    what ``tol`` is relative to (:func:`zero_tolerance`). ``tolerances``: the conditioning
    thresholds (:class:`~lcpfric.stepping.Tolerances`).
    """
    lay = layout_of(lcp)
    w, z, g = (np.asarray(a, float) for a in (w, z, g))
    atol = aw, az = zero_tolerance(lcp, tol, scales)
    # a quick bound first: a closed node (P > 0, D_n = 0) with a degenerate tangential pair
    # admits stick and a slip at least, so more of them than log2(max_combinations) is too many
    wk = lay.by_pair(w <= aw)
    zk = lay.by_pair(z <= az)
    two = ~wk[0] & zk[0] & ((wk[1] & zk[1]) | (wk[2] & zk[2]))
    if (1 << int(np.count_nonzero(two))) > max_combinations:
        return None
    allowed = _allowed(lcp, w, z, atol)
    counts = allowed.sum(axis=1)
    if np.prod(counts, dtype=float) > max_combinations:
        return None
    q_sign = w[lay.q_plus] - w[lay.q_minus]
    first = np.argmax(allowed, axis=1)
    multi = np.flatnonzero(counts > 1)
    if not multi.size:  # nothing degenerate: the one basis the values give (dx left to the caller)
        return [RateSolution(lay.basis(first, q_sign), None, None)]
    base = lay.basis(first, q_sign)
    try:
        F = (factor.with_basis(base) if isinstance(factor, BasisFactor) and factor.M is lcp.M
             else BasisFactor(lcp, base, tolerances=tolerances))
    except SingularBasis:
        F = None
    J3 = lay.pairs_of(multi)  # the pairs of the nodes with a choice
    combos = np.array(list(itertools.product(*(np.flatnonzero(allowed[i]) for i in multi))))
    bits3 = _BITS[combos].reshape(len(combos), J3.size)  # each combination's basis on J3
    vary = (bits3 != base[J3]).any(axis=0)
    J, bits = J3[vary], bits3[:, vary]  # only the pairs some combination exchanges
    eq = lcp.units
    y = T = None
    if F is not None:
        y, T = F.scaled_direction(g), F.toggled(J)
    zero = (w <= aw) & (z <= az)
    A = None  # the capacitance matrices, when the combinations are updates of the base
    # D: every combination's rates in the scaled units (÷ its basis's unit), where the
    # sign and distinctness tests compare values of different physical kinds
    if y is None:  # the base itself is singular: one LU per combination
        D = [_fresh_rates(lcp, base, J, b, g, tolerances) for b in bits]
        ok = np.array([d is not None for d in D])
        D = np.column_stack([d if d is not None else np.zeros(lcp.n) for d in D])
    else:
        D, ok, A = _combo_rates(y, T, J, bits != base[J])
    # the sign condition, for every combination at once: signed values that are zero now
    # must not decrease (rows outside J3 are signed as in the base; within J3, a node's
    # tangential pairs are signed where it is closed, i.e. where its P is basic)
    fixed = lay.signed(base) & zero
    fixed[J3] = False
    signed_J = np.repeat(bits3[:, 0::3], 3, axis=1)
    signed_J[:, 0::3] = True
    neg = D < -tol * np.maximum(np.abs(D).max(axis=0), 1e-300)
    bad = neg[fixed].any(axis=0) | (neg[J3].T & signed_J & zero[J3]).any(axis=1)
    found: list[RateSolution] = []
    rate_units = lay.rate_units(eq)
    for c in np.flatnonzero(ok & ~bad):
        if A is not None and not _well_posed(A[c], tolerances.combination_rcond):
            continue
        basis = base.copy()
        basis[J3] = bits3[c]
        dx = D[:, c] * np.where(basis, eq.dw, eq.dz)
        rates = lay.rates(*lcp.point_from_basis(basis, dx))
        rs = rates / rate_units
        scale = max(np.abs(rs).max(), 1e-300)
        if not any(np.abs(s.rates / rate_units - rs).max() <= tolerances.distinct * tol * scale
                   for s in found):
            found.append(RateSolution(basis, dx, rates))
    return found


def _fresh_rates(lcp, base, J, bits, g, tolerances):
    """``C̃⁻¹ g̃`` of one combination, by its own LU (scaled units)."""
    basis = base.copy()
    basis[J] = bits
    try:
        return BasisFactor(lcp, basis, tolerances=tolerances).scaled_direction(g)
    except SingularBasis:
        return None


def _combo_rates(y, T, J, toggled):
    """``C̃⁻¹ g̃`` on every combination at once (columns of ``D``, scaled units), from
    ``y = C̃_base⁻¹ g̃`` and ``T`` (:meth:`BasisFactor.toggled`), ``toggled[c]`` the pairs of
    ``J`` combination
    ``c`` exchanges: the Woodbury formula, all capacitance systems in one batch. ``ok[c]``
    False where the batch solve found the basis exactly singular; ``A[c]`` the capacitance
    matrix ``I + T[J_s, s]`` of the exchanged subset ``s``, padded to ``|J|`` by identity
    rows."""
    m = toggled.astype(float)
    A = m[:, :, None] * T[J][None] * m[:, None, :]
    A += np.eye(J.size)
    rhs = (m * y[J])[..., None]
    ok = np.ones(len(m), dtype=bool)
    try:
        t = np.linalg.solve(A, rhs)[..., 0]
    except np.linalg.LinAlgError:  # some are singular: one by one
        t = np.zeros(m.shape)
        for c in range(len(m)):
            try:
                t[c] = np.linalg.solve(A[c], rhs[c])[:, 0]
            except np.linalg.LinAlgError:
                ok[c] = False
    return y[:, None] - T @ t.T, ok, A


def _well_posed(A, rcond: float) -> bool:
    """A combination's basis is not so ill-conditioned (its capacitance matrix ``A`` has
    reciprocal condition number below ``rcond``, in the 1-norm, LAPACK's estimate) that its
    rates mean nothing."""
    lu, _, info = dgetrf(A)
    return info == 0 and dgecon(lu, np.abs(A).sum(axis=0).max(), norm="1")[0] >= rcond


@dataclass(frozen=True)
class ActiveSet:
    """A complementary basis identified from a solution, with what was ambiguous."""

    basis: np.ndarray
    degenerate: np.ndarray  # pairs with both members zero (:func:`zero_tolerance`)
    tol: float
    branches: int  # rate-problem solutions found among the degenerate choices (−1: skipped)


def active_set(lcp, w, z, g=None, *, tol: float = DEFAULT.zero, scales=None) -> ActiveSet:
    """The basis of a solution known only by its values (QP backends).

    Clear pairs are decided by the larger member; the statuses of nodes with degenerate
    pairs (both members zero to ``tol``, :func:`zero_tolerance`) are decided by the rate
    problem in the direction ``g`` (:func:`rate_solutions`), never by thresholds alone;
    without ``g``, or
    when the rate problem has no unique answer, the first admissible status is taken.
    """
    lay = layout_of(lcp)
    w, z = np.asarray(w, float), np.asarray(z, float)
    atol = aw, az = zero_tolerance(lcp, tol, scales)
    deg = (w <= aw) & (z <= az)
    branches = -1
    if g is not None:
        sols = rate_solutions(lcp, w, z, g, tol=tol, scales=scales)
        if sols is not None:
            branches = len(sols)
            if sols:
                return ActiveSet(sols[0].basis, deg, tol, branches)
    first = np.argmax(_allowed(lcp, w, z, atol), axis=1)
    return ActiveSet(lay.basis(first, w[lay.q_plus] - w[lay.q_minus]), deg, tol, branches)

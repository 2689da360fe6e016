"""The polish of the QP backends: the exact solution of the LCP on the basis an approximate
point identifies (what OSQP's polishing does for a QP, here for the LCP itself)."""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg

from ..layout import ORDER, NodeStatus
from ..lcp import LCP

__all__ = ["guess_basis", "guess_units", "polish"]

#: Relative size below which a negative basic value of the polish is round-off (≈ 5000 ε: the
#: forward error of one LU solve of a basis matrix with condition number up to ~10³ in the
#: scaled units, with room).
ROUNDOFF = 1e-12
REFINE = 2  # steps of iterative refinement of the polish solve
STICK, SLIP_PLUS, SLIP_MINUS = (ORDER.index(s) for s in (
    NodeStatus.STICK, NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS))  # codes of Layout.basis


def guess_basis(lcp: LCP, w: np.ndarray, z: np.ndarray,
                scale: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The complementary basis an approximate ``(w, z)`` points to (``True``: ``w_i`` basic).

    Decided per node, not per pair, so that the basis matrix stays nonsingular at open nodes
    (docs/formulation.md §5.7): the tangential pairs are those of the status the slip points to in
    the layout's table (:meth:`Layout.basis <lcpfric.layout.Layout.basis>`): slip+ if
    ``D_T+ − T+ > 0`` (and ``≥ D_T− − T−``), slip− if ``D_T− − T− > 0``, else stick; the
    normal pair is ``P`` where ``P > D_n`` (contact), else ``D_n``. An open node so gets the
    basis of :data:`~lcpfric.layout.OPEN_Z` (slip+ side), of ``open`` (slip− side) or its
    tangential pairs held at ``D_T = 0``. ``q+`` and ``V−`` basic where ``q ≥ 0``, else
    ``q−`` and ``V+``. A plain LCP (no layout) uses ``w_i > z_i``. Forces and displacements
    are compared in the units ``scale = (g_w, g_z)`` (``w / g_w`` against ``z / g_z``,
    :func:`guess_units`) when given, so that the guess does not depend on the units the
    problem is written in.
    """
    if scale is not None:
        w, z = w / scale[0], z / scale[1]
    if lcp.layout is None:
        return w > z
    lay = lcp.layout
    f = lay.forces(w, z)
    sp_, sm = f.D_T_plus - f.T_plus, f.D_T_minus - f.T_minus
    plus = (sp_ > 0) & (sp_ >= sm)
    minus = ~plus & (sm > 0)
    tangential = np.where(plus, SLIP_PLUS, np.where(minus, SLIP_MINUS, STICK))
    basis = lay.basis(tangential, q_sign=f.q)
    basis[lay.P] = f.P > f.D_n
    return basis


def guess_units(lcp: LCP) -> tuple[np.ndarray, np.ndarray]:
    """``(g_w, g_z)`` for :func:`guess_basis`: each complementary pair compared through its
    node's own flexibility, ``P`` against ``D_n / B_nn,ii`` and ``T+``, ``T−`` against
    ``D_T± / B_tt,ii`` (an error δF of a force moves its own gap by about ``B_ii δF``, so
    this is the comparison an inexact iterate can make; a global flexibility scale, off the
    diagonal by orders of magnitude where ``B`` has a nearly rigid mode, mistook degenerate
    nodes of the layer scene). A plain LCP compares ``w_i`` with ``z_i / |M_ii|``.
    Invariant to a change of units (the diagonals change as ``B`` and ``M`` do)."""
    n = lcp.n

    def positive(d, fallback):
        d = np.abs(np.asarray(d, dtype=float))
        return np.where(d > 0, d, fallback)

    lay = lcp.layout
    if lay is None or not lay.physical:
        big = float(np.max(np.abs(lcp.M)))
        return np.ones(n), positive(np.diag(lcp.M), big if big > 0 else 1.0)
    big = float(np.max(np.abs(lay.B)))
    big = big if big > 0 else 1.0
    dn, dt = positive(np.diag(lay.B_nn), big), positive(np.diag(lay.B_tt), big)
    gw, gz = np.ones(n), np.ones(n)
    gw[lay.D_T_minus] = dt
    gz[lay.D_n], gz[lay.D_T_plus] = dn, dt
    return gw, gz


def polish(lcp: LCP, w: np.ndarray, z: np.ndarray,
           scaled: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
           units: tuple[np.ndarray, np.ndarray] | None = None,
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Solve ``C x = r`` on the basis :func:`guess_basis` identifies (in ``units``): the exact
    solution when the approximate one has the right active set (what OSQP's polishing does
    for a QP, here for the LCP itself). ``scaled = (s_w, s_z, M̂)`` solves the scaled system
    instead (the same basis, its columns in the problem's own units) and maps back. Returns
    ``(w, z, basis)``, or None if the basis matrix is singular.
    """
    if scaled is None:
        sw = sz = None
        M, r = lcp.M, lcp.r
    else:
        sw, sz, M = scaled
        r = lcp.r / sz
    basis = guess_basis(lcp, w, z, units)
    C = np.eye(lcp.n)
    C[:, basis] = -M[:, basis]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", scipy.linalg.LinAlgWarning)
        try:
            lu = scipy.linalg.lu_factor(C, check_finite=False)
        except (np.linalg.LinAlgError, ValueError):
            return None
    if not np.all(np.isfinite(lu[0])) or np.any(np.diag(lu[0]) == 0):
        return None
    x = scipy.linalg.lu_solve(lu, r, check_finite=False)
    if not np.all(np.isfinite(x)):
        return None
    for _ in range(REFINE):  # iterative refinement: the forward error of x to round-off
        x = x + scipy.linalg.lu_solve(lu, r - C @ x, check_finite=False)
    # basic values at zero come out as ±round-off (a degenerate basis): a negative one within
    # ROUNDOFF of the (scaled, O(1)) solution's size is zero, as Lemke's are; larger negatives
    # stay, for the certificate to reject. z is then M w + r, consistent with w to rounding.
    x = np.where((x < 0) & (x >= -ROUNDOFF * max(1.0, float(np.max(np.abs(x))))), 0.0, x)
    w2 = np.where(basis, x, 0.0)
    if scaled is not None:
        w2 = sw * w2
    return w2, lcp.M @ w2 + lcp.r, basis

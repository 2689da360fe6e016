"""A crash basis for the Lemke backend: a few block principal pivots (Júdice & Pires 1994).

Guess which ``w`` are basic, solve the basis system once, move every variable that came out
negative to the other side of its pair, and repeat. Each iteration costs one LU of the
``|W| × |W|`` principal block. On a P-matrix this often lands on the solution in a handful of
iterations; on the LCP of (43) it is a heuristic (friction makes ``M`` non-symmetric and
not a P-matrix), so its only job is to hand Lemke a starting basis close to the answer: the
result is whatever Lemke then certifies, and a crash that goes nowhere costs a few LUs.

With the block layout of (43) the step is taken per contact node, between the statuses
open (two variants, by the sign of the slip), stick, slip+ and slip−, each a set of basic
``w`` (a primal-dual active set iteration); without it, per variable. The iteration stops
when the number of infeasible variables has not decreased for three iterations.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as sla

from ._scaling import _Scaled

__all__ = ["crash"]


# node statuses of (43) and the w that are basic in each (P, T+, D_T−)
_OPEN_PLUS, _OPEN_MINUS, _STICK, _SLIP_PLUS, _SLIP_MINUS = range(5)
_BASIC = np.array([[0, 0, 0], [0, 1, 1], [1, 1, 0], [1, 0, 0], [1, 1, 1]], dtype=bool)


def _basis_of(status: np.ndarray, sc: _Scaled, blocks) -> np.ndarray:
    k = blocks.k
    basis = np.zeros(sc.n, dtype=bool)
    for j in range(3):
        basis[j * k:(j + 1) * k] = _BASIC[status, j]
    if sc.free is not None:
        basis |= sc.free
    return basis


def _update(status: np.ndarray, w: np.ndarray, z: np.ndarray, k: int, eps: float) -> np.ndarray:
    """Each node to the status its violated sign points to (a primal-dual active set step):
    a negative P opens, a negative gap closes (sticking), a negative T± slips, a slip
    against its direction sticks, an open node follows the sign of its slip."""
    P, Tp, DTm = w[:k], w[k:2 * k], w[2 * k:3 * k]
    Dn, DTp, Tm = z[:k], z[k:2 * k], z[2 * k:3 * k]
    new = status.copy()
    closed = status >= _STICK
    new[closed & (P < -eps)] = _OPEN_PLUS
    still = closed & (P >= -eps)
    new[still & (status == _STICK) & (Tp < -eps)] = _SLIP_PLUS
    new[still & (status == _STICK) & (Tm < -eps)] = _SLIP_MINUS
    new[still & (status == _SLIP_PLUS) & (DTp < -eps)] = _STICK
    new[still & (status == _SLIP_MINUS) & (DTm < -eps)] = _STICK
    opened = ~closed
    new[opened & (Dn < -eps)] = _STICK
    new[opened & (Dn >= -eps) & (status == _OPEN_PLUS) & (DTp < -eps)] = _OPEN_MINUS
    new[opened & (Dn >= -eps) & (status == _OPEN_MINUS) & (DTm < -eps)] = _OPEN_PLUS
    return new


def _solve_basis(sc: _Scaled, basis: np.ndarray):
    """(w, z) of a complementary basis, or None if it is singular."""
    W = np.flatnonzero(basis)
    w = np.zeros(sc.n)
    z = sc.r.copy()
    if W.size:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", sla.LinAlgWarning)
                lu = sla.lu_factor(-sc.M[np.ix_(W, W)], check_finite=False)
            w[W] = sla.lu_solve(lu, sc.r[W], check_finite=False)
        except (np.linalg.LinAlgError, sla.LinAlgWarning, ValueError):
            return None
        z += sc.M[:, W] @ w[W]
        z[W] = 0.0
    return w, z


def crash(sc: _Scaled, blocks, *, iters: int = 12, tol: float = 1e-12):
    """(basis, iterations, infeasible): the best basis found and how many of its basic
    values are negative (0: it is a solution)."""
    free = sc.free if sc.free is not None else np.zeros(sc.n, dtype=bool)
    eps = tol * max(1.0, float(np.abs(sc.r).max()))
    structured = blocks is not None and blocks.k
    if structured:
        k = blocks.k
        status = np.where(sc.r[:k] < 0, _STICK, _OPEN_PLUS)
        basis = _basis_of(status, sc, blocks)
    else:
        basis = sc.r < 0
    best, best_count, stall = None, np.inf, 0
    for it in range(1, iters + 1):
        wz = _solve_basis(sc, basis)
        if wz is None:
            return best, it, best_count
        w, z = wz
        count = int(np.count_nonzero((w < -eps) & ~free) + np.count_nonzero(z < -eps))
        if count < best_count:
            best, best_count, stall = basis.copy(), count, 0
        else:
            stall += 1
        if count == 0:
            return basis, it, 0
        if stall >= 3:
            return best, it, best_count
        if structured:
            status = _update(status, w, z, k, eps)
            new = _basis_of(status, sc, blocks)
        else:
            new = basis.copy()
            new[(w < -eps) & ~free] = False
            new[z < -eps] = True
        if np.array_equal(new, basis):  # e.g. a violation in the rigid-body rows
            return best, it, best_count
        basis = new
    return best, iters, best_count

"""A crash basis for the Lemke backend: a few block principal pivots (Júdice & Pires 1994).

Guess which ``w`` are basic, solve the basis system once, move every variable that came out
negative to the other side of its pair, and repeat. Each iteration costs one LU of the
``|W| × |W|`` principal block. On a P-matrix this often lands on the solution in a handful of
iterations; on the LCP of (43) it is a heuristic (friction makes ``M`` non-symmetric and
not a P-matrix), so its only job is to hand Lemke a starting basis close to the answer: the
result is whatever Lemke then certifies, and a crash that goes nowhere costs a few LUs.

With the layout of (43) the step is taken per contact node, between the statuses of the
layout's table (:data:`lcpfric.layout.BASIC`: open, stick, slip+, slip−, each a set of basic
``w``; an open node in either of its two bases, :data:`~lcpfric.layout.OPEN_Z` on the slip+
side), a primal-dual active set iteration; without it, per variable. The iteration stops
when the number of infeasible variables has not decreased for three iterations.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dgetrf, dgetrs

from ..layout import BITS, OPEN_Z, ORDER, Layout, NodeStatus
from ._scaling import _Scaled

__all__ = ["crash"]

# the codes of Layout.basis; an open node also carries which of its two bases it is in
OPEN, STICK, SLIP_PLUS, SLIP_MINUS = (ORDER.index(s) for s in (
    NodeStatus.OPEN, NodeStatus.STICK, NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS))


def _basis_of(status: np.ndarray, open_z: np.ndarray, sc: _Scaled, layout: Layout) -> np.ndarray:
    """The basis of the node statuses (``open_z``: an open node in its every-``z`` basis) on
    the system ``sc`` (the LCP, or the mixed one with every free ``q`` basic)."""
    bits = BITS[status]  # (k, 3): P, T+, D_T− basic per node (the layout's table)
    bits[open_z & (status == OPEN)] = OPEN_Z
    basis = np.zeros(sc.n, dtype=bool)
    basis[layout.contact] = bits.T.ravel()
    if sc.free is not None:
        basis |= sc.free
    return basis


def _update(status: np.ndarray, open_z: np.ndarray, w: np.ndarray, z: np.ndarray,
            layout: Layout, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Each node to the status its violated sign points to (a primal-dual active set step):
    a negative P opens (in the every-``z`` basis), a negative gap closes (sticking), a
    negative T± slips, a slip against its direction sticks, an open node follows the sign of
    its slip (to the basis that holds it)."""
    P, Tp, DTm = layout.by_pair(w)
    Dn, DTp, Tm = layout.by_pair(z)
    new, new_z = status.copy(), open_z.copy()
    closed = status != OPEN
    new[closed & (P < -eps)] = OPEN
    new_z[closed & (P < -eps)] = True
    still = closed & (P >= -eps)
    new[still & (status == STICK) & (Tp < -eps)] = SLIP_PLUS
    new[still & (status == STICK) & (Tm < -eps)] = SLIP_MINUS
    new[still & (status == SLIP_PLUS) & (DTp < -eps)] = STICK
    new[still & (status == SLIP_MINUS) & (DTm < -eps)] = STICK
    opened = ~closed
    new[opened & (Dn < -eps)] = STICK
    stays = opened & (Dn >= -eps)
    new_z[stays & open_z & (DTp < -eps)] = False
    new_z[stays & ~open_z & (DTm < -eps)] = True
    return new, new_z


# _update as one table lookup per node (3 µs instead of 25 on a tiny problem): the index packs
# a node's status, its open basis and the signs _update looks at (both P < −eps and
# P ≥ −eps, and so for D_n, so that a NaN goes where _update sends it); the table is made by
# _update itself, on one node per index
_SIGNS = 8  # w: P <, P ≥, T+ <, D_T− <; z: D_n <, D_n ≥, D_T+ <, T− < (each against −eps)
_WEIGHTS = 1 << np.arange(_SIGNS)[::-1]


def _table():
    idx = np.arange(len(ORDER) * 2 << _SIGNS)
    bit = [(idx >> (_SIGNS - 1 - j)) & 1 for j in range(_SIGNS)]

    def value(lt, ge=None):  # −1 below −eps, +1 at or above it, NaN for neither
        ge = 1 - lt if ge is None else ge
        return np.where(lt & ~ge, -1.0, np.where(ge & ~lt, 1.0, np.nan))

    w = np.concatenate([value(bit[0], bit[1]), value(bit[2]), value(bit[3])])
    z = np.concatenate([value(bit[4], bit[5]), value(bit[6]), value(bit[7])])
    k = idx.size
    lay = Layout(k)
    status, open_z = idx >> (_SIGNS + 1), ((idx >> _SIGNS) & 1).astype(bool)
    new, new_z = _update(status, open_z, w, z, lay, 0.5)
    return new, new_z


def _update_fast(status, open_z, w, z, layout: Layout, eps: float):
    """:func:`_update`, by table."""
    W, Z = layout.by_pair(w), layout.by_pair(z)
    signs = np.empty((_SIGNS, layout.k), dtype=np.int64)
    signs[0] = W[0] < -eps
    signs[1] = W[0] >= -eps
    signs[2:4] = W[1:] < -eps
    signs[4] = Z[0] < -eps
    signs[5] = Z[0] >= -eps
    signs[6:] = Z[1:] < -eps
    idx = _WEIGHTS @ signs + ((status << 1 | open_z) << _SIGNS)
    return _NEW[idx], _NEW_Z[idx]


_NEW, _NEW_Z = _table()


def _solve_basis(sc: _Scaled, basis: np.ndarray):
    """(w, z) of a complementary basis, or None if it is singular (an exactly zero pivot of
    its LU: what ``scipy.linalg.lu_factor`` warns of; LAPACK called directly, as it does,
    without its wrappers' checks and a warnings filter: 20 µs a call on a tiny basis)."""
    W = basis.nonzero()[0]
    w = np.zeros(sc.n)
    z = sc.r.copy()
    if W.size:
        A = sc.M.T[W[:, None], W].T  # M[W, W], in Fortran order (LAPACK's, no copy)
        np.negative(A, out=A)
        lu, piv, info = dgetrf(A, overwrite_a=True)
        if info != 0:
            return None
        x, info = dgetrs(lu, piv, sc.r[W], overwrite_b=True)
        if info != 0:
            return None
        w[W] = x
        z += sc.M[:, W] @ w[W]
        z[W] = 0.0
    return w, z


def crash(sc: _Scaled, layout: Layout | None, *, iters: int = 12,
          tol: float = 1e-12) -> tuple[np.ndarray | None, int, float]:
    """(basis, iterations, infeasible): the best basis found and how many of its basic
    values are negative (0: it is a solution)."""
    free = sc.free if sc.free is not None else np.zeros(sc.n, dtype=bool)
    bounded = ~free
    eps = tol * max(1.0, float(np.abs(sc.r).max()))
    structured = layout is not None and layout.k
    if structured:
        status = np.where(sc.r[layout.P] < 0, STICK, OPEN)
        open_z = np.ones(layout.k, dtype=bool)
        basis = _basis_of(status, open_z, sc, layout)
    else:
        basis = sc.r < 0
    best, best_count, stall = None, np.inf, 0
    for it in range(1, iters + 1):
        wz = _solve_basis(sc, basis)
        if wz is None:
            return best, it, best_count
        w, z = wz
        count = int(np.count_nonzero((w < -eps) & bounded) + np.count_nonzero(z < -eps))
        if count < best_count:
            best, best_count, stall = basis.copy(), count, 0
        else:
            stall += 1
        if count == 0:
            return basis, it, 0
        if stall >= 3:
            return best, it, best_count
        if structured:
            status, open_z = _update_fast(status, open_z, w, z, layout, eps)
            new = _basis_of(status, open_z, sc, layout)
        else:
            new = basis.copy()
            new[(w < -eps) & bounded] = False
            new[z < -eps] = True
        if np.array_equal(new, basis):  # e.g. a violation in the rigid-body rows
            return best, it, best_count
        basis = new
    return best, iters, best_count

"""Scalings and reductions of the LCP that the Lemke backend pivots on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..lcp import LCP


@dataclass(frozen=True, eq=False)
class _Scaled:
    """``z̃ = M̃ w̃ + r̃`` with ``M̃ = D_z⁻¹ M D_w``, ``r̃ = D_z⁻¹ r`` (``w = D_w w̃``,
    ``z = D_z z̃``): positive diagonal scalings keep complementarity, so the scaled LCP has
    the same bases and solutions."""

    M: np.ndarray
    r: np.ndarray
    dw: np.ndarray
    dz: np.ndarray
    keep: np.ndarray | None = None  # indices of the full LCP kept (None: all)
    free: np.ndarray | None = None  # bool per kept w: a free variable (q of eq. (43))

    @property
    def n(self) -> int:
        return self.r.shape[0]


def _free_rigid_body(sc: _Scaled, blocks) -> _Scaled:
    """The mixed LCP of (43): ``q`` free and ``V = 0`` as equations.

    The ``q−`` columns are the negatives of the ``q+`` columns and the ``V−`` rows of the
    ``V+`` rows, so dropping them and letting ``q = q+`` take either sign loses nothing; it
    removes the degeneracy that (43) has by construction (``V± = 0`` at every solution, two
    opposite columns), on which a pivoting method is at the mercy of rounding.
    """
    n = sc.n
    keep = np.setdiff1d(np.arange(n), np.arange(n)[blocks.slice(4)])
    free = np.zeros(keep.size, dtype=bool)
    free[blocks.slice(3)] = True
    return _Scaled(np.asfortranarray(sc.M[np.ix_(keep, keep)]), sc.r[keep], sc.dw[keep],
                   sc.dz[keep], keep, free)


def _crash_basis(sc: _Scaled, blocks) -> np.ndarray | None:
    """A complementary basis with every ``q`` basic: ``q`` together with m of the
    ``P``/``T+`` whose ``V`` rows are independent (pivoted QR), so that the basis matrix is
    nonsingular. None if the ``V`` rows are rank deficient."""
    k, m = blocks.k, blocks.m
    V = sc.M[blocks.slice(3)][:, : 2 * k]
    _, R, piv = sla.qr(V, mode="economic", pivoting=True)
    if m > min(V.shape) or abs(R[m - 1, m - 1]) <= 1e-10 * max(1.0, abs(R[0, 0])):
        return None
    basis = np.zeros(sc.n, dtype=bool)
    basis[piv[:m]] = True
    basis[blocks.slice(3)] = True
    return basis


def _pow2(x: np.ndarray) -> np.ndarray:
    return np.exp2(np.round(np.log2(x)))


def _equilibrate(lcp: LCP, sweeps: int = 3) -> _Scaled:
    """Scale ``w`` and ``z`` (powers of 2, so the scaling adds no rounding).

    With the block layout of eq. (43), by physical dimension first: the displacement-like
    variables (``D_T−, q±`` in ``w``; ``D_n, D_T+`` in ``z``) are divided by the flexibility
    scale ``Ū`` (the mean diagonal of ``B_tt``), the force-like ones left alone, so that
    ``B/Ū``, ``A``, ``2μ`` and ``I`` all become O(1). In physical units (``B ~ 1/E``) the
    rigid-body and friction-cone entries otherwise dwarf the flexibilities in the same rows
    and columns, and every pivot and tie tolerance sees the elastic coupling as noise. Then
    Ruiz sweeps (Ruiz 2001) bring row and column maxima near 1 (all a plain LCP gets).
    """
    M, r, n = lcp.M, lcp.r, lcp.n
    dw, dz = np.ones(n), np.ones(n)
    b = lcp.blocks
    if b is not None and b.k:
        Btt = np.abs(np.diag(M[b.slice(1), b.slice(1)]))
        U = float(Btt.mean()) if Btt.any() else float(np.abs(M[: 2 * b.k, : 2 * b.k]).max())
        if U > 0:
            U = float(_pow2(np.array(U)))
            for blk in (2, 3, 4):
                dw[b.slice(blk)] = U
            for blk in (0, 1):
                dz[b.slice(blk)] = U
    A = np.abs(M)
    for _ in range(sweeps):
        rmax = (A * dw[None, :]).max(axis=1) / dz
        rmax[rmax == 0] = 1.0
        dz = dz * _pow2(np.sqrt(rmax))
        cmax = (A / dz[:, None]).max(axis=0) * dw
        cmax[cmax == 0] = 1.0
        dw = dw / _pow2(np.sqrt(cmax))
    return _Scaled(np.asfortranarray(M * (dw[None, :] / dz[:, None])), r / dz, dw, dz)


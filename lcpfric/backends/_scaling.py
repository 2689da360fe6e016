"""Scalings and reductions of the LCP that the Lemke backend pivots on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..lcp import LCP
from ..scaling import component_max


@dataclass(eq=False)
class _Scaled:
    """``z̃ = M̃ w̃ + r̃`` with ``M̃ = D_z⁻¹ M D_w``, ``r̃ = D_z⁻¹ r`` (``w = D_w w̃``,
    ``z = D_z z̃``): positive diagonal scalings keep complementarity, so the scaled LCP has
    the same bases and solutions. (Not frozen: one is made per solve, and a frozen
    dataclass takes twice as long to make; nothing assigns to one once made.)"""

    M: np.ndarray
    r: np.ndarray
    dw: np.ndarray
    dz: np.ndarray
    keep: np.ndarray | None = None  # indices of the full LCP kept (None: all)
    free: np.ndarray | None = None  # bool per kept w: a free variable (q of eq. (43))

    @property
    def n(self) -> int:
        return self.r.shape[0]


def _kept(n: int, blocks) -> np.ndarray:
    """The indices of (43) that the mixed LCP keeps (all but ``q−``)."""
    return np.setdiff1d(np.arange(n), np.arange(n)[blocks.q_minus])


def _free_rigid_body(sc: _Scaled, blocks, M: np.ndarray | None = None) -> _Scaled:
    """The mixed LCP of (43): ``q`` free and ``V = 0`` as equations.

    The ``q−`` columns are the negatives of the ``q+`` columns and the ``V−`` rows of the
    ``V+`` rows, so dropping them and letting ``q = q+`` take either sign loses nothing; it
    removes the degeneracy that (43) has by construction (``V± = 0`` at every solution, two
    opposite columns), on which a pivoting method is at the mercy of rounding.
    ``M``: ``sc.M[keep, keep]`` when the caller has it already.
    """
    keep = _kept(sc.n, blocks)
    free = np.zeros(keep.size, dtype=bool)
    free[blocks.q_plus] = True
    if M is None:
        M = np.asfortranarray(sc.M[np.ix_(keep, keep)])
    return _Scaled(M, sc.r[keep], sc.dw[keep], sc.dz[keep], keep, free)


def _crash_basis(sc: _Scaled, blocks) -> np.ndarray | None:
    """A complementary basis with every ``q`` basic: ``q`` together with m of the
    ``P``/``T+`` whose ``V`` rows are independent (pivoted QR), so that the basis matrix is
    nonsingular. None if the ``V`` rows are rank deficient."""
    m = blocks.m
    V = sc.M[blocks.q_plus][:, blocks.displacements]  # the V rows' P and T+ columns
    _, R, piv = sla.qr(V, mode="economic", pivoting=True)
    if m > min(V.shape) or abs(R[m - 1, m - 1]) <= 1e-10 * max(1.0, abs(R[0, 0])):
        return None
    basis = np.zeros(sc.n, dtype=bool)
    basis[piv[:m]] = True
    basis[blocks.q_plus] = True
    return basis


def normalized(sc: _Scaled, lcp: LCP) -> _Scaled:
    """``sc`` with the right-hand side of each connected component of ``M``
    (:class:`lcpfric.scaling.Equilibration`) divided by its largest ``|r̃_i|`` (folded into
    ``D_w`` and ``D_z``: a factor common to one component's rows and columns leaves ``M̃``
    unchanged). Every component's data are then of size 1, so that the pivoting tolerances
    are relative to each independent part of the problem, however small its load."""
    eq = lcp.pattern
    if eq.n_comp == 1:  # one level: the same values as below, without the indexing
        lvl = float(np.maximum.reduce(np.abs(sc.r)))
        lvl = lvl if lvl > 0 else 1.0
        return _Scaled(sc.M, sc.r / lvl, sc.dw * lvl, sc.dz * lvl, sc.keep, sc.free)
    rows = eq.row_comp if sc.keep is None else eq.row_comp[sc.keep]
    cols = eq.col_comp if sc.keep is None else eq.col_comp[sc.keep]
    lvl = component_max(sc.r, rows, eq.n_comp)
    lvl[~(lvl > 0)] = 1.0
    return _Scaled(sc.M, sc.r / lvl[rows], sc.dw * lvl[cols], sc.dz * lvl[rows], sc.keep,
                   sc.free)


def _frozen(sc: _Scaled) -> _Scaled:
    for a in (sc.M, sc.r, sc.dw, sc.dz, sc.keep, sc.free):
        if a is not None:
            a.setflags(write=False)
    return sc


def scaled_matrix(lcp: LCP):
    """``(units, M̃, {})``: the LCP's :attr:`~lcpfric.LCP.pivot_units` and ``M̃`` in them,
    column-major (as the pivoting reads it) and read-only, kept with ``M`` (every LCP of
    :meth:`~lcpfric.LCP.with_rhs` shares it; the dict holds what is made from it)."""
    pu = lcp.pivot_units
    shared = lcp._shared.get("lemke scaled M")
    if shared is None or shared[0] is not pu:
        Ms = np.asfortranarray(pu.scaled(lcp.M))
        Ms.setflags(write=False)
        shared = lcp._shared["lemke scaled M"] = (pu, Ms, {})
    return shared


def pivot_systems(lcp: LCP, scale: bool, mixed: bool):
    """``(full, system)``: the LCP in the units it is pivoted in and, with rigid-body
    unknowns, the mixed one (:func:`_free_rigid_body`); kept with the LCP (read-only), the
    scaled matrices with its ``M`` (every LCP of :meth:`~lcpfric.LCP.with_rhs` shares
    them)."""
    blocks = lcp.layout
    own = lcp.__dict__.setdefault("_own", {})
    key = ("lemke systems", scale, mixed)
    pu = lcp.pivot_units if scale else None
    hit = own.get(key)
    if hit is not None and hit[0] is pu:
        return hit[1], hit[2]
    n = lcp.n
    if scale:
        shared = scaled_matrix(lcp)
        full = _frozen(normalized(_Scaled(shared[1], lcp.r / pu.dz, pu.dw, pu.dz), lcp))
    else:
        shared = None
        full = _frozen(_Scaled(lcp.M, lcp.r, np.ones(n), np.ones(n)))
    if mixed and blocks is not None and blocks.m:
        reduced = shared[2].get("mixed") if shared is not None else None
        system = _free_rigid_body(full, blocks, reduced)
        if shared is not None:
            shared[2]["mixed"] = system.M
        system = _frozen(system)
    else:
        system = full
    own[key] = (pu, full, system)
    return full, system

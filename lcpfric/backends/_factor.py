"""The factor a Lemke solve leaves in ``Solution.factor``: its final basis and the inverse of
the reduced basis matrix (or, where a crash start landed on the answer, that matrix's LU),
from which a warm start on the same ``M`` pivots without a new factorization
(:mod:`lcpfric.backends.lemke`)."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.linalg.lapack import dgetri, dgetrs

from ..errors import InputError
from ..layout import Layout
from ..lcp import LCP
from ._scaling import _Scaled

__all__ = ["LemkeFactor", "warm_basis", "lu_inverse"]


def lu_inverse(lu: np.ndarray, piv: np.ndarray) -> np.ndarray:
    """``K⁻¹`` from the LU of ``K`` (kept: it may be shared), or ``LinAlgError``. A blocked
    inverse needs its workspace (the wrapper's default is one column: 3× slower at
    p = 570)."""
    G, info = dgetri(lu, piv, lwork=max(1, 64 * lu.shape[0]), overwrite_lu=False)
    if info != 0 or not np.all(np.isfinite(G)):
        raise np.linalg.LinAlgError("the basis matrix is singular")
    return G


@dataclass(frozen=True, eq=False)
class LemkeFactor:
    """The final basis of a Lemke solve and the inverse of its reduced matrix ``K``.

    ``xs`` lists the basic ``w`` indices of the system pivoted on (``scaled``: equilibrated,
    possibly the mixed LCP) in the order of ``Kinv``'s rows, ``rs`` the rows in the order of
    its columns; ``basis`` is the final basis of the LCP as given. ``inverse`` is ``K⁻¹``;
    where only the LU of ``K`` is known (``lu``, a crash start that needed no pivot), it is
    None, solves use the LU and :attr:`Kinv` forms the inverse on first use (a warm start
    that has to pivot).
    """

    M: np.ndarray
    xs: np.ndarray
    rs: np.ndarray
    inverse: np.ndarray | None  # K⁻¹ of the scaled system
    scaled: _Scaled | None = None
    basis: np.ndarray | None = None
    layout: Layout | None = None  # of the LCP as given
    lu: tuple | None = None  # (lu, piv) of K when ``inverse`` is None

    @cached_property
    def Kinv(self) -> np.ndarray:
        """``K⁻¹`` (formed from :attr:`lu` on first use; ``LinAlgError`` if singular)."""
        if self.inverse is not None:
            return self.inverse
        return lu_inverse(*self.lu)

    @property
    def pending(self) -> bool:
        """Whether ``K⁻¹`` is known only as an LU (a start from it forms the inverse only
        if it has to pivot)."""
        return self.inverse is None and "Kinv" not in self.__dict__

    def apply(self, V: np.ndarray) -> np.ndarray:
        """``K⁻¹ V``."""
        if self.pending:
            return dgetrs(self.lu[0], self.lu[1], V)[0]
        return self.Kinv @ V

    def solve(self, v: np.ndarray) -> np.ndarray:
        """``C⁻¹ v`` for the basis matrix ``C`` of ``basis`` (``LCP.basis_matrix``): the
        basic values for right-hand side ``v`` (a vector, or a matrix of columns), in
        O(n p) per column, with no factorization."""
        sc = self.scaled
        v = np.asarray(v, dtype=float)
        V = v[:, None] if v.ndim == 1 else v
        n = self.M.shape[0]
        if sc.keep is not None:
            # the mixed system: per rigid-body unknown j, the equation row is V+_j where
            # q+_j is basic and V−_j (= −V+_j in (43)) where q−_j is (q+ keeps its place)
            qp, qm = self.layout.q_plus, self.layout.q_minus
            minus = self.basis[qm][:, None]
            Vk = V[sc.keep].copy()
            Vk[qp] = np.where(minus, -V[qm], V[qp])
        else:
            Vk = V
        Vt = Vk / sc.dz[:, None]
        XX = self.apply(Vt[self.rs])
        Wt = np.zeros_like(Vt)
        Wt[self.xs] = XX
        XX += self.apply((Vt + sc.M @ Wt)[self.rs])  # one step of refinement
        Wt[self.xs] = XX  # (products with all of M: no copy of its basic columns)
        Zt = Vt + sc.M @ Wt
        basic = np.zeros(sc.n, dtype=bool)
        basic[self.xs] = True
        X_red = np.where(basic[:, None], Wt * sc.dw[:, None], Zt * sc.dz[:, None])
        if sc.keep is None:
            X = X_red
        else:
            X = np.zeros((n, V.shape[1]))
            X[sc.keep] = X_red
            q, other = X_red[qp], V[qp] + V[qm]  # the other V: v_{V±} − (−v_{V∓})
            X[qp] = np.where(minus, other, q)
            X[qm] = np.where(minus, -q, other)
        return X[:, 0] if v.ndim == 1 else X


def warm_basis(lcp: LCP,
               warm_start: object) -> tuple[np.ndarray | None, LemkeFactor | None]:
    """(basis bool array, factor or None) from a ``warm_start`` argument."""
    if warm_start is None:
        return None, None
    factor = getattr(warm_start, "factor", None)
    basis = getattr(warm_start, "basis", warm_start)
    if basis is None:
        return None, None
    basis = np.asarray(basis, dtype=bool)
    if basis.shape != (lcp.n,):
        raise InputError(f"warm_start: basis of length {basis.shape} for an LCP of size {lcp.n}")
    if isinstance(factor, LemkeFactor) and (
        factor.M is lcp.M or (factor.M.shape == lcp.M.shape and np.array_equal(factor.M, lcp.M))
    ):
        return basis, factor
    return basis, None

"""Factorizations of complementary basis matrices that follow a path of bases.

A sensitivity path visits a sequence of complementary bases of one ``M``, each differing
from the last in a pair or three (one node's status). :class:`BasisFactor` keeps one LU of a
*base* basis matrix ``C₀`` and reaches every nearby basis ``C`` by a Woodbury update of the
columns where the two differ: with ``J`` those columns and ``Y = C₀⁻¹ (C − C₀)[:, J]``,

    C⁻¹ v = x − Y S⁻¹ x[J],   x = C₀⁻¹ v,   S = I + Y[J, :].

Column ``j`` of ``C`` is ``e_j`` (``z_j`` basic) or ``−M[:, j]`` (``w_j`` basic), so the
difference is ``±(e_j + M[:, j])`` and its image under ``C₀⁻¹`` is computed once per base and
cached. A solve costs one LU solve plus O(n·|J|); a change of basis costs O(|J|³) plus one LU
solve per column never seen before. When ``|J|`` exceeds ``max_rank`` or ``S`` is
ill-conditioned (``rcond(S)`` below :attr:`Tolerances.refactor_rcond
<lcpfric.stepping.Tolerances.refactor_rcond>`, 1e-10: the update would lose accuracy) the basis is
refactorized from scratch (an LU of its block ``M[X, X]`` of basic ``w`` only: the other
columns are unit vectors), and a basis whose own LU has a pivot below
:attr:`~lcpfric.stepping.Tolerances.singular` (1e-13) of the largest raises
:class:`SingularBasis` naming the dependent pair.

Units. Every factorization, pivot test and condition estimate is made on the equilibrated
matrix ``M̃ = D_z⁻¹ M D_w`` of :mod:`lcpfric.scaling`: the basis matrix ``C`` of ``M`` and
``C̃`` of ``M̃`` are related by ``C̃ = D_z⁻¹ C D_x`` (``D_x`` is ``d_w`` on the columns of basic
``w``, ``d_z`` on those of basic ``z``), so ``C⁻¹ v = D_x C̃⁻¹ (D_z⁻¹ v)``. The thresholds above
then mean the same in any units; in physical units a pivot of ``M[X, X]`` mixes
flexibilities, the friction cone's numbers and the rigid-body maps.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as sla
from scipy.linalg.lapack import dgecon, dgetrf, dgetrs

from ..errors import InputError
from .tolerances import DEFAULT, Tolerances

__all__ = ["BasisFactor", "SingularBasis"]

_RANK_DIVISOR = 8  # max_rank = n / this (see BasisFactor): a cost balance, not a tolerance


class SingularBasis(ArithmeticError):
    """A basis matrix ``C`` that cannot be factorized; ``index`` is the pair whose column
    is (numerically) dependent on the others."""

    def __init__(self, index: int, label: str):
        super().__init__(f"basis matrix singular at {label}")
        self.index, self.label = index, label


class _Base:
    """One LU of ``C̃₀`` and the cache of ``C̃₀⁻¹ Δ̃_j``, ``Δ̃_j`` the change of column ``j``
    when its pair is exchanged (``±(e_j + M̃[:, j])``); all in the scaled units.

    ``C̃₀`` has unit columns where ``z`` is basic, so only its principal block is factorized:
    with ``X`` the basic ``w`` and ``Z`` the basic ``z``, ``C̃₀ x = v`` is
    ``−M̃[X, X] x_X = v_X`` and ``x_Z = v_Z + M̃[Z, X] x_X`` (an LU of ``|X|³`` instead of
    ``n³``; ``det C̃₀ = ±det M̃[X, X]``)."""

    def __init__(self, lcp, basis: np.ndarray, singular: float):
        self.lcp, self.M, self.basis = lcp, lcp.M, basis
        eq = lcp.units
        self.dz, self.dw = eq.dz, eq.dw
        self.X, self.Z = np.flatnonzero(basis), np.flatnonzero(~basis)
        self.MZX = self._scaled(self.Z, self.X)
        self.lu = None
        if self.X.size:
            K = -self._scaled(self.X, self.X)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", sla.LinAlgWarning)  # checked below
                self.lu = sla.lu_factor(K, check_finite=False)
            d = np.abs(np.diag(self.lu[0]))
            if not d.min() > singular * max(d.max(), 1e-300):
                _, _, vt = np.linalg.svd(K)
                i = int(self.X[np.argmax(np.abs(vt[-1]))])
                raise SingularBasis(i, lcp.layout.label(i, "w" if basis[i] else "z")
                                    if lcp.layout is not None else f"column {i}")
        self.slot = np.full(lcp.n, -1, dtype=np.int64)  # column of U holding j, or −1
        self.U = np.empty((lcp.n, 0), order="F")
        self.used = 0
        self._g = None

    def _scaled(self, rows, cols) -> np.ndarray:
        """``M̃[rows, cols]``."""
        return self.M[np.ix_(rows, cols)] * (self.dw[cols][None, :] / self.dz[rows][:, None])

    def solve(self, V: np.ndarray) -> np.ndarray:
        out = np.empty(V.shape, order="F")
        if self.lu is None:
            out[...] = V
            return out
        lu, piv = self.lu
        VX = V[self.X]
        # column by column (one BLAS thread, measured): for 2–3 columns 1.25–1.5× faster
        # than OpenBLAS' multi-column path at n = 300, at n = 1200 1.2× for 2, 0.84× for 3
        if V.ndim == 2 and V.shape[1] <= 3:
            xX = np.empty(VX.shape, order="F")
            for j in range(V.shape[1]):
                xX[:, j] = dgetrs(lu, piv, VX[:, j])[0]
        else:
            xX = dgetrs(lu, piv, VX)[0]
        out[self.X] = xX
        out[self.Z] = V[self.Z] + self.MZX @ xX
        return out

    def direction(self, g: np.ndarray) -> np.ndarray:
        """``C̃₀⁻¹ (D_z⁻¹ g)`` for a physical ``g``, memoized: a path solves for the same load
        direction at every step."""
        if self._g is None or not (g is self._g[0] or np.array_equal(g, self._g[0])):
            g = np.array(g, dtype=float)
            self._g = (g, self.solve(g / self.dz))
        return self._g[1]

    def images(self, J: np.ndarray) -> np.ndarray:
        """``C₀⁻¹ Δ_j`` for ``j`` in ``J`` (computed once, then cached)."""
        new = J[self.slot[J] < 0]
        if new.size:
            need = self.used + new.size
            if need > self.U.shape[1]:
                U = np.empty((self.lcp.n, max(need, 2 * self.U.shape[1], 16)), order="F")
                U[:, :self.used] = self.U[:, :self.used]
                self.U = U
            D = self.M[:, new] * (self.dw[new][None, :] / self.dz[:, None])
            D[new, np.arange(new.size)] += 1.0
            D[:, ~self.basis[new]] *= -1.0  # z_j basic in C₀: its column e_j becomes −M[:, j]
            self.U[:, self.used:need] = self.solve(D)
            self.slot[new] = np.arange(self.used, need)
            self.used = need
        return self.U[:, self.slot[J]]


class BasisFactor:
    """``C⁻¹`` for the complementary basis ``basis`` of ``lcp.M`` (see the module docstring).

    ``BasisFactor(lcp, basis)`` factorizes; :meth:`with_basis` gives the factor of another
    basis of the same ``M``, by update when it is near, and :meth:`solve` applies ``C⁻¹``.
    The attributes ``M`` and ``basis`` let :func:`~lcpfric.stepping.sensitivity.basic_values`
    recognise which system it factorizes. :meth:`scaled_direction` and :meth:`toggled`
    work in the scaled units (``x̃ = x / unit``, :meth:`unit`), where values of different
    physical kinds can be compared.
    """

    def __init__(self, lcp, basis, *, max_rank: int | None = None,
                 tolerances: Tolerances = DEFAULT, _base: _Base | None = None):
        basis = np.array(basis, dtype=bool)
        if basis.shape != (lcp.n,):
            raise InputError(f"basis: expected {lcp.n} booleans, got shape {basis.shape}")
        self.lcp, self.M, self.basis = lcp, lcp.M, basis
        self.tolerances = tolerances
        self.max_rank = int(max_rank) if max_rank is not None else max(16, lcp.n // _RANK_DIVISOR)
        self._base = _base if _base is not None else _Base(lcp, basis, tolerances.singular)
        self.J = np.flatnonzero(basis != self._base.basis)
        self._Y = self._S = None
        if self.J.size:
            self._Y = self._base.images(self.J)
            S = self._Y[self.J]
            S.flat[::S.shape[0] + 1] += 1.0
            lu, piv, info = dgetrf(S)
            if info != 0:
                raise _Refactor
            rcond, info = dgecon(lu, np.abs(S).sum(axis=0).max(), norm="1")
            if info != 0 or not rcond >= tolerances.refactor_rcond:
                raise _Refactor
            self._S = lu, piv

    @property
    def rank(self) -> int:
        """Number of columns in which this basis differs from the factorized base."""
        return int(self.J.size)

    def with_basis(self, basis, *, refactor: bool = True) -> BasisFactor:
        """The factor of ``basis`` (same ``M``): an update of this one's base when at most
        ``max_rank`` columns differ and the update is well conditioned, else a new LU.
        ``refactor=False``: an ill-conditioned update counts as singular (no new LU).
        Raises SingularBasis."""
        basis = np.asarray(basis, dtype=bool)
        if basis.shape != self.basis.shape:
            raise InputError(f"basis: expected {self.basis.size} booleans, got shape "
                             f"{basis.shape}")
        if np.array_equal(basis, self.basis):
            return self
        if np.count_nonzero(basis != self._base.basis) <= self.max_rank:
            try:
                return BasisFactor(self.lcp, basis, max_rank=self.max_rank,
                                   tolerances=self.tolerances, _base=self._base)
            except _Refactor:
                if not refactor:
                    raise SingularBasis(-1, "a low-rank update (capacitance matrix "
                                        "ill-conditioned)") from None
        return BasisFactor(self.lcp, basis, max_rank=self.max_rank, tolerances=self.tolerances)

    def unit(self, basis=None) -> np.ndarray:
        """``D_x``: the scale of each basic value of ``basis`` (default this one's): ``d_w``
        where ``w`` is basic, ``d_z`` where ``z`` is."""
        b = self.basis if basis is None else np.asarray(basis, dtype=bool)
        return np.where(b, self._base.dw, self._base.dz)

    def solve(self, v) -> np.ndarray:
        """``C⁻¹ v`` for a vector or a matrix of columns."""
        v = np.asarray(v, dtype=float)
        dz = self._base.dz if v.ndim == 1 else self._base.dz[:, None]
        x = self._from_base(self._base.solve(v / dz))
        return x * (self.unit() if v.ndim == 1 else self.unit()[:, None])

    def direction(self, g) -> np.ndarray:
        """``C⁻¹ g`` for a load direction ``g``: as :meth:`solve`, with ``C̃₀⁻¹ g̃`` memoized
        in the base (an O(n) check instead of an O(n²) solve at every step of a path)."""
        return self.scaled_direction(g) * self.unit()

    def scaled_direction(self, g) -> np.ndarray:
        """``C̃⁻¹ D_z⁻¹ g``: :meth:`direction` in the scaled units (``÷ unit()``)."""
        return self._from_base(self._base.direction(g))

    def _from_base(self, xb) -> np.ndarray:
        """``C̃⁻¹ ṽ`` from ``xb = C̃₀⁻¹ ṽ``."""
        if self._S is None:
            return xb
        return xb - self._Y @ dgetrs(self._S[0], self._S[1], xb[self.J])[0]

    def toggled(self, J) -> np.ndarray:
        """``T = C̃⁻¹ (C̃' − C̃)[:, J]`` in the scaled units, ``C̃'`` this basis with the pairs
        ``J`` exchanged (``w_j`` for ``z_j`` or back): with it, ``x̃' = x̃ − T S⁻¹ x̃[J]``,
        ``S = I + T[J, :]``, for any subset of ``J`` (a rate problem's combinations), and
        ``C'⁻¹ v = unit(basis') x̃'`` for ``x̃ = C̃⁻¹ D_z⁻¹ v``."""
        J = np.asarray(J, dtype=np.int64)
        sign = np.where(self.basis[J] == self._base.basis[J], 1.0, -1.0)  # back, not forth
        return self._from_base(self._base.images(J)) * sign


class _Refactor(Exception):
    """The Woodbury update is too ill-conditioned to be trusted: factorize afresh."""

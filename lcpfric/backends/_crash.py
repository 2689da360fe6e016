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
when the number of infeasible variables has not decreased for three iterations, or, while
the best count is above the one at which the caller would use the basis (``enough``; the
Lemke backend's: ``max(8, n/20)``), when it has not halved in three iterations: such a
crash would not get there in the iterations left, and each costs an LU. Measured on the
Siconos fc2d problem 00237 (n = 1128): the counts went 240, 119, 127, 101, 140, … 75 over
twelve iterations, none usable; it now gives up after five, and the solve took 3.5 LUs of
its ``M`` instead of 5.0 (medians of three fresh runs each, on the same machine in turn).
The problems whose crash lands or nearly does stop as before.

Cost. The first iterations change hundreds of indices and each takes an LU of the block
(no copy of ``M[:, W]``: ``z = r + M w`` with ``w = 0`` off ``W``). Once a basis differs
from the previous one in at most ``_UPDATE_BELOW`` (15 %) of its block, the crash factors
that block (``K = −M̃[W, W]``, an LU kept as its :class:`_Block`) and reaches every later
basis by an exact Schur-complement update of its explicit inverse (drop, then border; a
complement with ``rcond < 1e-10`` is refused and the block factored afresh); the inverse
(a blocked ``getri``) is formed when the first update or Lemke asks for it. Measured on
one BLAS thread at ``p = 570`` (the block of the punch at n = 1200): an LU 4.2 ms, the
inverse 13 ms (LU and ``getri``), an update for ~25 changed indices 3–4.6 ms (three ``p × k
× p`` products and a ``p²`` copy; at 15 % of ``p`` it costs about one LU), a Lemke pivot
0.65 ms. The inverse is not extra work: Lemke starts from the crash's basis with exactly
this ``K⁻¹`` (handed over as its factor, no new factorization), which before cost an ``inv``
of the same block. A crash that lands on the answer right after a factorization hands on
the LU alone: Lemke's start checks the values from it and stops with no pivot, and the
solution's factor solves with the LU (Example 1's first LCP on the mesh ``refine=10``,
n = 1149: 0.035 s of CPU instead of 0.058, medians of 5 fresh interpreters, about 0.9 of one
LU of its ``M``).

No early stop on a cost model: a Lemke pivot from the near miss costs ~1 ms at ``p = 570``
(the bordering ones copy ``K⁻¹``), an update 3–4.6 ms, so one more crash iteration pays if
it removes three or four infeasibilities. Measured on the punch at n = 1200 (crash capped at
4 … 12 iterations, whole solve, ratio to one LU of ``M``): 5.5, 4.1, 3.8, 3.9, 4.2, 2.9,
2.5, 2.5, 2.7 (42 pivots after 5 iterations, 17 after 10): stopping early never paid, so
the stall rule above stays.

Two more rules were measured with the compiled loop and not taken (default solve ÷ one LU,
medians of three rounds in one process each):

* A first guess of the closed nodes from the frictionless problem (``S_T = 0``: a primal-dual
  active set iteration on the normal block, stopped once fewer than 2 % of the nodes change)
  instead of the rigid gap. On the punch of ``studies/bench_lemke.py`` (rigid gap guessed
  wrong over the edge of contact) it pays: n = 2400 from 1.76–2.09 to 0.90, n = 1200 from
  2.1–2.4 to 1.15–1.33, the crash then landing with no pivot. On
  ``lcpfric.testing.random_friction_problem`` (k = 250, 500, 800, three seeds each) it
  loses on most: k = 800 seed 1 from 0.81 to 1.56, k = 500 seed 2 from 1.97 to 2.69 (the
  crash then fails and the solve goes cold). Its first iteration is better there too (k =
  250 seed 0: 181 infeasible values against 306), so no early sign tells the kinds apart.
* Near the answer (best count ≤ ``enough``), counting an iteration that removes fewer than
  3, 4 or 6 infeasible values as a stall: within the noise of those runs (±0.3 of one LU)
  on the same problems.
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as sla
from scipy.linalg.lapack import dgecon, dgetrf, dgetrs

from ..layout import BITS, OPEN_Z, ORDER, Layout, NodeStatus
from ._factor import lu_inverse
from ._scaling import _Scaled

__all__ = ["crash"]

# a basis this close (indices changed, as a fraction of the block) to the last one is
# reached by a Schur-complement update of the explicit inverse instead of a new LU
_UPDATE_BELOW = 0.15
_RCOND = 1e-10  # a Schur complement less well conditioned: factored afresh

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


class _Block:
    """The inverse ``G`` of the principal block ``K = A[S, S]`` of ``A = −M̃`` (``S`` in
    ``G``'s order), changed to a nearby index set by a Schur-complement update: exact, in
    BLAS-3 products of ``p × k`` (``k`` indices changed), no new factorization. The factor a
    crash hands to Lemke (``xs = rs = S``: its reduced basis matrix ``K``).

    A freshly factored block keeps its LU and forms ``G`` (``getri``) only when it is asked
    for (:attr:`Kinv`): by an update, or by Lemke once it has to pivot. A crash that lands
    on the solution is then answered, and its factor handed on (:attr:`lu`), without the
    inverse."""

    owned = True  # Lemke may update ``Kinv`` in place (no copy)

    def __init__(self, S: np.ndarray, G: np.ndarray | None = None, updates: int = 0,
                 lu: tuple | None = None):
        self.xs = self.rs = S
        self._G = G
        self.lu = lu  # (lu, piv) of K while G is not formed
        self.updates = updates  # Schur-complement updates since the last factorization

    @property
    def S(self) -> np.ndarray:
        return self.xs

    @property
    def pending(self) -> bool:
        """Whether ``K⁻¹`` is still only an LU (:attr:`Kinv` would form it)."""
        return self._G is None

    @property
    def Kinv(self) -> np.ndarray:
        """``K⁻¹``, formed from the LU on first use (``LinAlgError`` if it cannot be)."""
        if self._G is None:
            self._G = lu_inverse(*self.lu)  # the LU is kept: it may have been handed on
        return self._G

    def apply(self, v: np.ndarray) -> np.ndarray:
        """``K⁻¹ v``: by the LU while the inverse is not formed."""
        if self._G is not None:
            return self._G @ v
        x, info = dgetrs(self.lu[0], self.lu[1], v)
        return x

    @staticmethod
    def factor(sc: _Scaled, S: np.ndarray) -> _Block | None:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error", sla.LinAlgWarning)
                lu, piv = sla.lu_factor(-_principal(sc.M, S), overwrite_a=True,
                                        check_finite=False)
        except (np.linalg.LinAlgError, sla.LinAlgWarning, ValueError):
            return None
        if not np.all(np.isfinite(lu)):
            return None
        return _Block(S, lu=(lu, piv))

    def moved(self, sc: _Scaled, basis: np.ndarray) -> _Block | None:
        """The block of ``basis`` by update, or None where a Schur complement is singular or
        ill-conditioned (then it is factored afresh)."""
        S = self.S
        try:
            G = self.Kinv
        except np.linalg.LinAlgError:
            return None
        inside = basis[S]
        if not inside.all():  # drop: G_KK − G_KD G_DD⁻¹ G_DK is the inverse of A[K, K]
            d, k = np.flatnonzero(~inside), np.flatnonzero(inside)
            Gd = G.take(d, axis=0)
            X = _solve(Gd[:, d], Gd.take(k, axis=1))
            if X is None:
                return None
            G = G.take(k, axis=0)
            Gk = G.take(k, axis=1)
            Gk -= G[:, d] @ X
            G = Gk
            S = S[k]
        old = np.zeros(basis.size, dtype=bool)
        old[S] = True
        a = np.flatnonzero(basis & ~old)
        if a.size:  # border: the Schur complement A_aa − A_aS G A_Sa
            Ma = sc.M[:, a]  # columns, then rows: no fancy gather of the big block
            MSa, MaS = Ma[S], sc.M[a][:, S]
            U = -(G @ MSa)
            V = -(MaS @ G)
            Sch = MaS @ U - Ma[a]
            X = _solve(Sch, np.concatenate([V, np.eye(a.size)], axis=1))
            if X is None:
                return None
            SiV, Si = X[:, :-a.size], X[:, -a.size:]
            p = S.size
            H = np.empty((p + a.size, p + a.size))
            H[:p, :p] = G
            H[:p, :p] += U @ SiV
            H[:p, p:] = -(U @ Si)
            H[p:, :p] = -SiV
            H[p:, p:] = Si
            G, S = H, np.concatenate([S, a])
        return _Block(S, G, self.updates + 1)


def _principal(M: np.ndarray, S: np.ndarray) -> np.ndarray:
    """``M[S, S]`` (``M`` in Fortran order: its columns first, then their rows, 2–3× faster
    than one fancy index of both)."""
    return M[:, S][S]


def _solve(A: np.ndarray, B: np.ndarray) -> np.ndarray | None:
    """``A⁻¹ B`` for a small ``A``, or None if ``A`` is singular or its reciprocal condition
    number is below ``_RCOND`` (an update through it would lose too many digits)."""
    lu, piv, info = dgetrf(A)
    if info != 0:
        return None
    rcond, info = dgecon(lu, np.abs(A).sum(axis=0).max(), norm="1")
    if info != 0 or not rcond >= _RCOND:
        return None
    X, info = dgetrs(lu, piv, B)
    return X if info == 0 else None


def _values(sc: _Scaled, block: _Block):
    """(w, z) of the complementary basis of ``block`` (one step of iterative refinement:
    the residual of the basic rows is ``z[S]``)."""
    S = block.S
    w = np.zeros(sc.n)
    if S.size:
        w[S] = block.apply(sc.r[S])
        z = sc.r + sc.M @ w
        w[S] += block.apply(z[S])
    z = sc.r + sc.M @ w
    z[S] = 0.0
    return w, z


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
        z += sc.M @ w  # the whole M against a w that is 0 off W: no copy of M[:, W]
        z[W] = 0.0
    return w, z


def crash(sc: _Scaled, layout: Layout | None, *, iters: int = 12,
          tol: float = 1e-12, enough: float = np.inf
          ) -> tuple[np.ndarray | None, int, float, _Block | None]:
    """(basis, iterations, infeasible, factor): the best basis found, how many of its basic
    values are negative (0: it is a solution), and the inverse of its block when the crash
    holds it (see the module docstring), else None.

    ``enough``: the count at which the caller would use the basis. Above it, a crash whose
    best count has not halved in three iterations gives up (module docstring)."""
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
    best, best_block, best_count, stall = None, None, np.inf, 0
    block, prev, bests = None, None, []
    for it in range(1, iters + 1):
        p = int(np.count_nonzero(basis))
        if block is not None:
            changed = block.S.size + p - 2 * int(np.count_nonzero(basis[block.S]))
            block = block.moved(sc, basis) if changed <= _UPDATE_BELOW * p else None
        elif prev is not None and np.count_nonzero(basis != prev) <= _UPDATE_BELOW * p:
            block = _Block.factor(sc, np.flatnonzero(basis))
        wz = _values(sc, block) if block is not None else _solve_basis(sc, basis)
        if wz is None:
            return best, it, best_count, best_block
        w, z = wz
        count = int(np.count_nonzero((w < -eps) & bounded) + np.count_nonzero(z < -eps))
        if count < best_count:
            best, best_block, best_count, stall = basis.copy(), block, count, 0
        else:
            stall += 1
        if count == 0:
            return basis, it, 0, block
        bests.append(best_count)
        if stall >= 3 or (best_count > enough and len(bests) > 3
                          and best_count > 0.5 * bests[-4]):
            return best, it, best_count, best_block
        if structured:
            status, open_z = _update_fast(status, open_z, w, z, layout, eps)
            new = _basis_of(status, open_z, sc, layout)
        else:
            new = basis.copy()
            new[(w < -eps) & bounded] = False
            new[z < -eps] = True
        if np.array_equal(new, basis):  # e.g. a violation in the rigid-body rows
            return best, it, best_count, best_block
        prev, basis = basis, new
    return best, iters, best_count, best_block

"""Lemke's complementary pivoting method, lexicographic, in a reduced revised form.

Method (Lemke 1965; Cottle, Pang & Stone, *The Linear Complementarity Problem*, §4.4): add an
artificial variable ``w0`` with covering vector ``d > 0``, ``z = M w + d w0 + r``; start from
``w = 0`` with ``w0`` just large enough to make ``z ≥ 0``, and pivot complementarily (the
complement of the variable that left enters next) until ``w0`` leaves the basis (a solution)
or the entering column has no blocking row (ray termination: the method stops without an
answer, which for a copositive-plus ``M`` proves the LCP infeasible).

Rules that matter on the LCPs of eq. (43):

* **Lexicographic ratio test.** Ties in the ratio test are broken by the rows of
  ``[x, C⁻¹]`` (``C`` the basis matrix), which keeps every basis lexicographically feasible
  and rules out cycling. The LCP of (43) with rigid-body rows is degenerate by construction
  (the ``q+`` and ``q−`` columns are opposite; ``V± = 0`` at every solution; ``T− = 0`` rows
  start at zero), so ties are the rule, not the exception.
* **The artificial variable leaves as soon as it ties** in the ratio test: the basis is then
  complementary and the current point is a solution; pivoting another tied variable out
  instead can run on to a false ray.

Representation. With ``X`` the basic variables whose columns are not unit vectors (basic
``w_j``, with column ``−M[:, j]``, and ``w0``, with column ``−d``) and ``R`` the rows whose
``z_i`` is non-basic (``|R| = |X|``), ``C x = r`` reduces to the ``p × p`` system
``K x_X = r_R`` with ``K = C[R, X]``, the basic ``z`` following as ``r_Y − C[Y, X] x_X``. Only
``K⁻¹`` is kept, explicitly, and updated per pivot in O(p²) by one of four rank-one/bordering
formulas (column replaced, row replaced, bordered, deflated); every ``check_every`` pivots
the drift ``‖K⁻¹K v − v‖`` is measured and ``K⁻¹`` is rebuilt when it exceeds ``refactor_tol``.
The basic values are recomputed from ``K⁻¹`` at each check and at the end (with one step of
iterative refinement), and ``z = M w + r`` is recomputed at the end.

Warm start. From a complementary basis (a boolean array, True where ``w_i`` is basic, or a
previous :class:`~lcpfric.Solution`): if its basic values are non-negative it is the answer
(no pivot); otherwise Lemke starts from it with covering vector ``d = C·1`` (so that ``w0``
lifts every basic value at the same rate). A ``Solution`` from this backend carries ``K⁻¹`` of
its final basis in ``Solution.factor``; when the new LCP has the same ``M``, the warm start
costs O(p²) and a few pivots, no factorization. If a warm start ends in a ray, the method
restarts cold (reported in ``extras["restarted_cold"]``).

Native options: ``covering`` (the vector ``d``, default ones), ``check_every`` (25),
``refactor_tol`` (1e-9), ``pivot_tol`` (1e-9, relative to the entering column's largest
entry), ``artificial_leaves_on_tie`` (True; False reproduces the textbook-lexicographic-only
choice, to show what the rule prevents), ``blas_threads`` (1: every pivot is a BLAS-2
operation, memory-bound, and a multi-threaded BLAS only adds synchronisation — measured 4×
slower on a busy 2-core machine; applied through threadpoolctl when it is installed and
n ≥ 200; None leaves the BLAS alone), ``scale`` (True: solve the equilibrated LCP
``D_z⁻¹ M D_w``, which has the same bases, see ``_equilibrate``; without it the LCP of (43) in physical units,
flexibilities ~1/E beside the unit entries of the friction cone and rigid-body rows, fails). ``max_iter`` defaults
to ``max(1000, 50 n)`` pivots.
"""

from __future__ import annotations

import time
from contextlib import nullcontext
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.linalg.blas import dger

from ..errors import InputError
from ..lcp import LCP
from ..solution import BackendResult, Status

try:  # optional: pin BLAS to one thread during the pivots (see ``blas_threads``)
    from threadpoolctl import threadpool_limits
except ImportError:  # pragma: no cover - depends on the environment
    threadpool_limits = None

__all__ = ["solve", "LemkeFactor"]

_THREADS_FROM_N = 200  # below this size pinning costs more than it saves

_TIE = 1e-12  # relative tolerance for ties in the ratio and lexicographic tests


@dataclass(frozen=True, eq=False)
class LemkeFactor:
    """The final basis of a Lemke solve and the inverse of its reduced matrix ``K``.

    ``xs`` lists the basic ``w`` indices in the order of ``Kinv``'s rows, ``rs`` the rows
    (the same set, maybe another order) in the order of its columns.
    """

    M: np.ndarray
    xs: np.ndarray
    rs: np.ndarray
    Kinv: np.ndarray  # of the scaled system
    scaled: _Scaled | None = None


class _Basis:
    """Mutable state of one Lemke run (see the module docstring for the notation)."""

    ART = -1  # id of the artificial variable in ``xs``

    def __init__(self, M: np.ndarray, r: np.ndarray, cap: int):
        n = r.shape[0]
        self.n, self.M, self.r = n, M, r
        self.MF = np.asfortranarray(M)
        self.p = 0
        self.xs = np.empty(cap, dtype=np.int64)  # variable ids of X slots (j ≥ 0: w_j)
        self.rs = np.empty(cap, dtype=np.int64)  # row ids of R slots
        self.rpos = np.full(n, -1, dtype=np.int64)  # slot of row i in R, or −1 (z_i basic)
        self.xpos = np.full(n, -1, dtype=np.int64)  # slot of w_j in X, or −1
        self.AX = np.zeros((n, cap), order="F")  # columns of C for the X slots
        self.Kinv = np.zeros((0, 0))
        self.xX = np.zeros(cap)  # basic values of the X slots
        self.z = r.copy()  # values of z (meaningful where z_i is basic)
        self.art_col = None

    # ---------------------------------------------------------------- linear algebra
    def K(self) -> np.ndarray:
        p = self.p
        return self.AX[self.rs[:p], :p]

    def refactor(self) -> None:
        p = self.p
        self.Kinv = sla.inv(self.K(), check_finite=False) if p else np.zeros((0, 0))
        self.recompute_values()

    def recompute_values(self) -> None:
        p, rs = self.p, self.rs[: self.p]
        if p:
            xX = self.Kinv @ self.r[rs]
            # one step of iterative refinement
            xX += self.Kinv @ (self.r[rs] - self.K() @ xX)
            self.xX[:p] = xX
            self.z = self.r - self.AX[:, :p] @ xX
        else:
            self.z = self.r.copy()

    def drift(self, rng) -> float:
        p = self.p
        if not p:
            return 0.0
        v = rng.standard_normal(p)
        return float(np.max(np.abs(self.Kinv @ (self.K() @ v) - v)))

    def column(self, var: int, is_w: bool) -> np.ndarray:
        """Column of C for variable ``var`` (``w_var``, ``z_var`` or the artificial)."""
        if var == self.ART:
            return self.art_col
        if is_w:
            return -self.MF[:, var]
        e = np.zeros(self.n)
        e[var] = 1.0
        return e

    def direction(self, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``α = C⁻¹ a`` split as (X-slot part, full-row part whose z-basic rows matter)."""
        p = self.p
        aX = self.Kinv @ a[self.rs[:p]]
        beta = a - self.AX[:, :p] @ aX
        return aX, beta

    def inverse_rows(self, slots: np.ndarray, zrows: np.ndarray) -> np.ndarray:
        """Rows of ``C⁻¹`` for X slots ``slots`` and basic ``z`` rows ``zrows``."""
        p, rs = self.p, self.rs[: self.p]
        out = np.zeros((len(slots) + len(zrows), self.n))
        if len(slots):
            out[: len(slots)][:, rs] = self.Kinv[slots]
        if len(zrows):
            rho = self.AX[zrows, :p] @ self.Kinv
            blk = np.zeros((len(zrows), self.n))
            blk[:, rs] = -rho
            blk[np.arange(len(zrows)), zrows] += 1.0
            out[len(slots):] = blk
        return out

    # ---------------------------------------------------------------- the four updates
    def _rank1(self, alpha: float, x: np.ndarray, y: np.ndarray) -> None:
        """``Kinv += alpha · y xᵀ`` in place (BLAS dger on the contiguous transpose)."""
        self.Kinv = dger(alpha, x, y, a=self.Kinv.T, overwrite_a=True).T

    def pivot(self, var, is_w, a, aX, beta, leave_slot, leave_row, theta):
        """Enter ``var`` at level ``theta``; the leaving variable is X slot ``leave_slot``
        or the basic ``z`` of row ``leave_row`` (the other is −1)."""
        p = self.p
        self.xX[:p] -= theta * aX
        self.z -= theta * beta
        if is_w or var == self.ART:
            if leave_slot >= 0:  # column replacement: K[:, s] ← a_R
                s = leave_slot
                row = self.Kinv[s] / aX[s]
                self._rank1(-1.0, row, aX)
                self.Kinv[s] = row
            else:  # bordering: z_i leaves, row i joins R, the column joins X
                i = leave_row
                piv = beta[i]
                rho = self.AX[i, :p] @ self.Kinv
                G = np.empty((p + 1, p + 1))
                np.multiply.outer(aX / piv, rho, out=G[:p, :p])
                G[:p, :p] += self.Kinv
                G[:p, p] = -aX / piv
                G[p, :p] = -rho / piv
                G[p, p] = 1.0 / piv
                self.Kinv = G
                self.rs[p] = i
                self.rpos[i] = p
                self.p = p + 1
                self.xs[p] = self.ART  # a fresh slot: nothing to unlink
                s = p
            self._set_slot(s, var, a, theta)
            return
        e = var  # z_e enters: row e leaves R
        c = self.rpos[e]
        if leave_slot >= 0:  # deflation: X slot s and R slot c removed
            s = leave_slot
            col = self.Kinv[:, c].copy()
            row = self.Kinv[s].copy()
            self._rank1(-1.0 / self.Kinv[s, c], row, col)
            self._drop(s, c)
        else:  # row replacement: R slot c now stands for row i
            i = leave_row
            rho = self.AX[i, :p] @ self.Kinv
            delta = rho.copy()
            delta[c] -= 1.0
            col = self.Kinv[:, c].copy()
            self._rank1(-1.0 / rho[c], delta, col)
            self.rpos[e] = -1
            self.rs[c] = i
            self.rpos[i] = c
        self.z[e] = theta

    def _set_slot(self, s, var, a, theta):
        old = self.xs[s]
        if old != self.ART:
            self.xpos[old] = -1
        self.xs[s] = var
        if var != self.ART:
            self.xpos[var] = s
        self.AX[:, s] = a
        self.xX[s] = theta

    def _drop(self, s, c):
        """Remove X slot ``s`` and R slot ``c`` (the last slot moves into the hole)."""
        last = self.p - 1
        var = self.xs[s]
        if var != self.ART:
            self.xpos[var] = -1
        self.rpos[self.rs[c]] = -1
        G = self.Kinv
        if s != last:
            moved = self.xs[last]
            self.xs[s] = moved
            if moved != self.ART:
                self.xpos[moved] = s
            self.AX[:, s] = self.AX[:, last]
            self.xX[s] = self.xX[last]
            G[s] = G[last]
        if c != last:
            moved = self.rs[last]
            self.rs[c] = moved
            self.rpos[moved] = c
            G[:, c] = G[:, last]
        self.Kinv = np.ascontiguousarray(G[:last, :last])
        self.p = last

    # ---------------------------------------------------------------- results
    def w(self) -> np.ndarray:
        w = np.zeros(self.n)
        p = self.p
        xs = self.xs[:p]
        keep = xs >= 0
        w[xs[keep]] = self.xX[:p][keep]
        return w

    def basis(self) -> np.ndarray:
        return self.xpos >= 0

    def artificial_value(self) -> float:
        p = self.p
        hit = np.flatnonzero(self.xs[:p] == self.ART)
        return float(self.xX[hit[0]]) if hit.size else 0.0


def _lexmin(rows: np.ndarray) -> int:
    """Index of the lexicographically smallest row (ties within ``_TIE``, relative)."""
    cand = np.arange(rows.shape[0])
    for j in range(rows.shape[1]):
        v = rows[cand, j]
        vmin = v.min()
        cand = cand[v <= vmin + _TIE * max(1.0, abs(vmin))]
        if cand.size == 1:
            break
    return int(cand[0])


def _choose_leaving(B: _Basis, aX, beta, first: bool, pivot_tol: float, art_rule: bool = True):
    """The ratio test. Returns (slot, row, theta) or None for a ray.

    ``first``: the artificial's entering step, where every basic value rises (α < 0) and
    the leaving row is the most negative (lexicographically) value per unit of α.
    """
    p = B.p
    zrows = np.flatnonzero(B.rpos < 0)
    alpha = np.concatenate([aX, beta[zrows]])
    x = np.concatenate([B.xX[:p], B.z[zrows]])
    if first:
        cand = np.flatnonzero(alpha < 0)
        ratio = x[cand] / alpha[cand]  # θ needed to lift x_i to 0
        theta = ratio.max()
        scale = max(1.0, float(np.max(np.abs(x))))
        tied = cand[x[cand] - theta * alpha[cand] <= _TIE * scale]
        sign = -1.0
    else:
        amax = float(np.max(np.abs(alpha))) if alpha.size else 0.0
        cand = np.flatnonzero(alpha > pivot_tol * max(amax, 1e-300))
        if cand.size == 0:
            return None
        xc = np.maximum(x[cand], 0.0)
        theta = float(np.min(xc / alpha[cand]))
        scale = max(1.0, float(np.max(np.abs(x))))
        tied = cand[xc - theta * alpha[cand] <= _TIE * scale]
        sign = 1.0
        art = np.flatnonzero(B.xs[:p] == B.ART)
        if art_rule and art.size and art[0] in tied:  # the artificial leaves on a tie
            return int(art[0]), -1, float(max(x[art[0]], 0.0) / alpha[art[0]])
    if tied.size > 1:
        pick = np.concatenate([tied[tied < p], tied[tied >= p]])
        Cinv = B.inverse_rows(tied[tied < p], zrows[tied[tied >= p] - p])
        t = int(pick[_lexmin(Cinv / (sign * alpha[pick])[:, None])])
    else:
        t = int(tied[0])
    theta = max(float(x[t] / alpha[t]), 0.0)
    return (t, -1, theta) if t < p else (-1, int(zrows[t - p]), theta)


@dataclass(frozen=True, eq=False)
class _Scaled:
    """``z̃ = M̃ w̃ + r̃`` with ``M̃ = D_z⁻¹ M D_w``, ``r̃ = D_z⁻¹ r`` (``w = D_w w̃``,
    ``z = D_z z̃``): positive diagonal scalings keep complementarity, so the scaled LCP has
    the same bases and solutions."""

    M: np.ndarray
    r: np.ndarray
    dw: np.ndarray
    dz: np.ndarray

    @property
    def n(self) -> int:
        return self.r.shape[0]


def _pow2(x: np.ndarray) -> np.ndarray:
    return np.exp2(np.round(np.log2(x)))


def _equilibrate(lcp: LCP, sweeps: int = 8) -> _Scaled:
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
        rmax = (A * (dw[None, :] / dz[:, None])).max(axis=1)
        rmax[rmax == 0] = 1.0
        dz = dz * _pow2(np.sqrt(rmax))
        cmax = (A * (dw[None, :] / dz[:, None])).max(axis=0)
        cmax[cmax == 0] = 1.0
        dw = dw / _pow2(np.sqrt(cmax))
    return _Scaled(M * (dw[None, :] / dz[:, None]), r / dz, dw, dz)


def _warm_basis(lcp: LCP, warm_start):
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


def _start_from(B: _Basis, basis, factor, rng) -> bool:
    """Load a complementary basis; False if it is singular."""
    idx = np.flatnonzero(basis)
    p = idx.size
    if factor is not None:
        xs, rs, Kinv = factor.xs, factor.rs, factor.Kinv
        if not (np.array_equal(np.sort(xs), idx) and np.array_equal(np.sort(rs), idx)):
            factor = None
    if factor is None:
        xs = rs = idx
    B.p = p
    B.xs[:p] = xs
    B.rs[:p] = rs
    B.xpos[xs] = np.arange(p)
    B.rpos[rs] = np.arange(p)
    B.AX[:, :p] = -B.MF[:, xs]
    if factor is not None:
        B.Kinv = np.array(Kinv, dtype=float)
        B.recompute_values()
        if B.drift(rng) < 1e-8:
            return True
    try:
        B.refactor()
    except (np.linalg.LinAlgError, ValueError):
        return False
    return bool(np.all(np.isfinite(B.Kinv))) and B.drift(rng) < 1e-6


def _run(lcp, *, cap_iter, d, check_every, refactor_tol, pivot_tol, basis, factor, rng, tol,
         art_rule):
    n = lcp.n
    B = _Basis(lcp.M, lcp.r, n + 1)
    if basis is not None and not _start_from(B, basis, factor, rng):
        return B, Status.NUMERICAL_ERROR, 0, "warm-start basis is singular"
    p = B.p
    scale = max(1.0, float(np.max(np.abs(lcp.r))))
    feas = tol * scale
    if B.xX[:p].min(initial=np.inf) >= -feas and B.z[B.rpos < 0].min(initial=np.inf) >= -feas:
        return B, Status.SOLVED, 0, ""
    # the artificial column: −d cold; −C·1 from a warm basis (so that C⁻¹a = −1)
    if basis is None:
        B.art_col = -d
    else:
        ones_Y = (B.rpos < 0).astype(float)
        B.art_col = -(ones_Y + B.AX[:, :p] @ np.ones(p))
    var, is_w, first = B.ART, True, True
    it = 0
    while it < cap_iter:
        a = B.column(var, is_w)
        aX, beta = B.direction(a)
        choice = _choose_leaving(B, aX, beta, first, pivot_tol, art_rule)
        if choice is None:
            return B, Status.RAY_TERMINATION, it, f"ray on entering {'w' if is_w else 'z'}[{var}]"
        slot, row, theta = choice
        if slot >= 0:
            leaving, leaving_is_w = int(B.xs[slot]), True
        else:
            leaving, leaving_is_w = row, False
        B.pivot(var, is_w, a, aX, beta, slot, row, theta)
        it += 1
        first = False
        if leaving == B.ART:
            B.recompute_values()
            return B, Status.SOLVED, it, ""
        var, is_w = leaving, not leaving_is_w  # the complement enters next
        if it % check_every == 0:
            if B.drift(rng) > refactor_tol:
                try:
                    B.refactor()
                except (np.linalg.LinAlgError, ValueError):
                    return B, Status.NUMERICAL_ERROR, it, "basis became singular"
            else:
                B.recompute_values()
    return B, Status.ITERATION_LIMIT, it, f"{it} pivots without a solution"


def solve(
    lcp: LCP,
    *,
    tol: float = 1e-10,
    max_iter: int | None = None,
    warm_start=None,
    covering=None,
    check_every: int = 25,
    refactor_tol: float = 1e-9,
    pivot_tol: float = 1e-9,
    seed: int = 0,
    artificial_leaves_on_tie: bool = True,
    blas_threads: int | None = 1,
    scale: bool = True,
) -> BackendResult:
    """Solve ``lcp`` by lexicographic Lemke (see the module docstring)."""
    t0 = time.perf_counter()
    n = lcp.n
    cap_iter = max(1000, 50 * n) if max_iter is None else int(max_iter)
    d = np.ones(n) if covering is None else np.asarray(covering, dtype=float)
    if d.shape != (n,) or not np.all(d > 0) or not np.all(np.isfinite(d)):
        raise InputError(f"covering: expected {n} positive finite entries")
    basis, factor = _warm_basis(lcp, warm_start)
    rng = np.random.default_rng(seed)
    if factor is not None and factor.scaled is not None:
        sc = _Scaled(factor.scaled.M, lcp.r / factor.scaled.dz, factor.scaled.dw,
                     factor.scaled.dz)
    elif scale:
        sc = _equilibrate(lcp)
    else:
        sc = _Scaled(lcp.M, lcp.r, np.ones(n), np.ones(n))
    d = d / sc.dz
    opts = dict(cap_iter=cap_iter, d=d, check_every=check_every, refactor_tol=refactor_tol,
                pivot_tol=pivot_tol, rng=rng, tol=tol, art_rule=artificial_leaves_on_tie)
    pin = threadpool_limits is not None and blas_threads and n >= _THREADS_FROM_N
    opts["d"] = d
    with threadpool_limits(blas_threads, user_api="blas") if pin else nullcontext():
        B, status, it, msg, extras = _solve_pinned(sc, basis, factor, opts)
    return _result(lcp, sc, B, status, it, msg, extras, t0)


def _solve_pinned(lcp, basis, factor, opts):
    B, status, it, msg = _run(lcp, basis=basis, factor=factor, **opts)
    extras = {"warm_start": basis is not None, "restarted_cold": False,
              "reused_factor": factor is not None}
    if basis is not None and status is not Status.SOLVED:
        extras.update(restarted_cold=True, warm_status=status.value, warm_pivots=it)
        B, status, it2, msg = _run(lcp, basis=None, factor=None, **opts)
        it += it2
    return B, status, it, msg, extras


def _result(lcp, sc, B, status, it, msg, extras, t0):
    w = sc.dw * B.w()
    if status is Status.SOLVED:
        w = np.maximum(w, 0.0)  # basic values are ≥ 0 up to round-off
    else:
        extras["artificial"] = B.artificial_value()
    p = B.p
    fac = None
    if status is Status.SOLVED:
        fac = LemkeFactor(lcp.M, B.xs[:p].copy(), B.rs[:p].copy(), B.Kinv.copy(),
                          _Scaled(sc.M, sc.r, sc.dw, sc.dz))
    return BackendResult(
        w=w, status=status, z=None, iterations=it, solve_time=time.perf_counter() - t0,
        basis=B.basis() if status is Status.SOLVED else None, extras=extras, message=msg,
        factor=fac,
    )

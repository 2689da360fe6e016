"""The pivoting engine of the Lemke backend: the reduced revised basis and the ratio test.

Notation (see :mod:`lcpfric.backends.lemke`): ``X`` are the basic variables whose columns
are not unit vectors (basic ``w_j`` and the artificial ``w0``), ``R`` the rows whose ``z_i``
is non-basic (``|R| = |X| = p``), ``K = C[R, X]``; only ``K⁻¹`` is stored, explicitly, and
updated in O(p²) per pivot by one of four formulas.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import scipy.linalg as sla
from scipy.linalg.blas import dger

from ..solution import Status
from ._kernel import NO_CANDIDATE, RAY, SOLVED, auto, compiled, helpers, pivots, spent

_TIE = 1e-12  # relative tolerance for ties in the ratio and lexicographic tests
# absolute part of a tie in the ratio test, in the scaled units (every component's data have
# max |r̃| = 1): a value this small is round-off; a tie is relative to each value itself, not
# to the largest one (which can be 1e3 where a value of 1e-10 still matters)
_TIE_ABS = 1e-14
_BIG_AMONG_TIES = 1e-3  # tied rows whose pivot is below this fraction of the largest drop out


def basic_values(apply, AX: np.ndarray, rs: np.ndarray, r: np.ndarray):
    """``(x_X, z)`` of a basis with basic columns ``AX`` (all rows) and rows ``rs``:
    ``x_X = K⁻¹ r_R`` (``apply(v) = K⁻¹ v``), refined while the residual halves (at most 3
    steps: ``K⁻¹`` may carry drift), and ``z = r − A_X x_X`` (meaningful where ``z`` is
    basic). ``K x = (A_X x)[R]``: one product with the basic columns gives ``K x`` and ``z``,
    no copy of ``K``."""
    rR = r[rs]
    xX = apply(rR)
    y = AX @ xX
    res = rR - y[rs]
    size = np.abs(res).max()
    for _ in range(3):
        step = apply(res)
        xX += step
        y = AX @ xX
        res = rR - y[rs]
        new = np.abs(res).max()
        if not new < 0.5 * size:
            break
        size = new
    return xX, r - y


def drift_of(apply, AX: np.ndarray, rs: np.ndarray, v: np.ndarray) -> float:
    """``max |K⁻¹ K v − v|`` with ``K = AX[rs]`` and ``apply(y) = K⁻¹ y``."""
    return float(np.max(np.abs(apply((AX @ v)[rs]) - v)))


class _Basis:
    """Mutable state of one Lemke run (see the module docstring for the notation)."""

    ART = -1  # id of the artificial variable in ``xs``

    def __init__(self, M: np.ndarray, r: np.ndarray, cap: int):
        n = r.shape[0]
        self.n, self.M, self.r = n, M, r
        self.MF = M if M.flags.f_contiguous else np.asfortranarray(M)
        self.p = 0
        self.xs = np.empty(cap, dtype=np.int64)  # variable ids of X slots (j ≥ 0: w_j)
        self.rs = np.empty(cap, dtype=np.int64)  # row ids of R slots
        self.rpos = np.full(n, -1, dtype=np.int64)  # slot of row i in R, or −1 (z_i basic)
        self.xpos = np.full(n, -1, dtype=np.int64)  # slot of w_j in X, or −1
        self.AX = np.zeros((n, cap), order="F")  # columns of C for the X slots
        self.Kinv = np.zeros((0, 0))
        self.pending = None  # a start's factor whose K⁻¹ is not formed yet (its LU only)
        self.xX = np.zeros(cap)  # basic values of the X slots
        self.z = r.copy()  # values of z (meaningful where z_i is basic)
        self.art_col = None
        self.free = np.zeros(n, dtype=bool)  # free w variables never block

    # ---------------------------------------------------------------- linear algebra
    def K(self) -> np.ndarray:
        p = self.p
        return self.AX[self.rs[:p], :p]

    def refactor(self) -> None:
        p = self.p
        self.pending = None
        if not p:
            self.Kinv = np.zeros((0, 0))
        else:
            with warnings.catch_warnings():  # an ill-conditioned basis counts as singular
                warnings.simplefilter("error", sla.LinAlgWarning)
                self.Kinv = sla.inv(self.K(), check_finite=False)
        self.recompute_values()

    def recompute_values(self, apply=None) -> None:
        """The basic values from ``K⁻¹`` (or from ``apply(v) = K⁻¹ v``), with iterative
        refinement."""
        p = self.p
        if p:
            xX, self.z = basic_values(self.Kinv.__matmul__ if apply is None else apply,
                                      self.AX[:, :p], self.rs[:p], self.r)
            self.xX[:p] = xX
        else:
            self.z = self.r.copy()

    def drift(self, rng, apply=None) -> float:
        """``max |K⁻¹ K v − v|`` for a random ``v`` (``apply(y) = K⁻¹ y``: another way to
        apply the inverse)."""
        p = self.p
        if not p:
            return 0.0
        return drift_of(self.Kinv.__matmul__ if apply is None else apply, self.AX[:, :p],
                        self.rs[:p], rng.standard_normal(p))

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
    xs = B.xs[:p]
    bounded = np.ones(alpha.size, dtype=bool)
    bounded[:p] = (xs < 0) | ~B.free[np.maximum(xs, 0)]
    if first:
        cand = np.flatnonzero((alpha < 0) & bounded)
        ratio = x[cand] / alpha[cand]  # θ needed to lift x_i to 0
        theta = ratio.max()
        xc = x[cand]
        tied = cand[xc - theta * alpha[cand] <= _TIE * np.abs(xc) + _TIE_ABS]
        sign = -1.0
    else:
        cand = np.flatnonzero((alpha > pivot_tol) & bounded)
        if cand.size == 0:
            return None
        xc = np.maximum(x[cand], 0.0)
        theta = float(np.min(xc / alpha[cand]))
        tied = cand[xc - theta * alpha[cand] <= _TIE * xc + _TIE_ABS]
        sign = 1.0
        art = np.flatnonzero(B.xs[:p] == B.ART)
        if art_rule and art.size and art[0] in tied:  # the artificial leaves on a tie
            return int(art[0]), -1, float(max(x[art[0]], 0.0) / alpha[art[0]])
    if tied.size > 1:
        # among rows that block together, small pivots are where rounding lives (e.g. a
        # moment-equilibrium row whose r is 1e-18 instead of 0): keep the large ones
        big = np.abs(alpha[tied])
        tied = tied[big >= _BIG_AMONG_TIES * big.max()]
    if tied.size > 1:
        pick = np.concatenate([tied[tied < p], tied[tied >= p]])
        Cinv = B.inverse_rows(tied[tied < p], zrows[tied[tied >= p] - p])
        t = int(pick[_lexmin(Cinv / (sign * alpha[pick])[:, None])])
    else:
        t = int(tied[0])
    theta = max(float(x[t] / alpha[t]), 0.0)
    return (t, -1, theta) if t < p else (-1, int(zrows[t - p]), theta)


def feasible(B: _Basis, tol: float) -> bool:
    """Whether the basis's values are ≥ −tol·max(1, ‖r‖∞) (free variables aside)."""
    p = B.p
    feas = tol * max(1.0, float(np.max(np.abs(B.r))))
    xb = B.xX[:p][~B.free[B.xs[:p]]] if p else B.xX[:0]
    return bool(xb.min(initial=np.inf) >= -feas and B.z[B.rpos < 0].min(initial=np.inf) >= -feas)


def _start_from(B: _Basis, basis, factor, rng) -> bool:
    """Load a complementary basis; False if it is singular."""
    idx = np.flatnonzero(basis)
    p = idx.size
    if factor is not None:
        xs, rs = factor.xs, factor.rs
        Kinv = None if getattr(factor, "pending", False) else factor.Kinv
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
    if factor is not None and getattr(factor, "pending", False):
        # an LU (no inverse yet): the values from it, K⁻¹ formed only if Lemke has to pivot
        # (``_resolve``); held to the test a handed inverse meets
        if B.drift(rng, factor.apply) < 1e-8:
            B.pending = factor
            B.recompute_values(factor.apply)
            return True
        factor = None  # as if no factor came: a fresh inverse, checked below
    if factor is not None:  # a crash's own inverse is handed over, a warm start's copied
        B.Kinv = Kinv if getattr(factor, "owned", False) else np.array(Kinv, dtype=float)
        B.recompute_values()
        if B.drift(rng) < 1e-8:
            return True
    return _fresh(B, rng)


def _fresh(B: _Basis, rng) -> bool:
    """``K⁻¹`` of the loaded basis formed afresh and checked; False if it is singular."""
    try:
        B.refactor()
    except (np.linalg.LinAlgError, sla.LinAlgWarning, ValueError):
        return False
    return bool(np.all(np.isfinite(B.Kinv))) and B.drift(rng) < 1e-6


def _resolve(B: _Basis, rng) -> bool:
    """Form ``K⁻¹`` of a start that came as an LU (:attr:`_Basis.pending`) before pivoting;
    a fresh inverse, checked as a handed one is. False if it cannot be formed."""
    factor, B.pending = B.pending, None
    try:
        K = factor.Kinv
    except np.linalg.LinAlgError:
        return False
    B.Kinv = K if getattr(factor, "owned", False) else np.array(K, dtype=float)
    return B.drift(rng) < 1e-8 or _fresh(B, rng)


def _run(lcp, *, cap_iter, d, check_every, refactor_tol, pivot_tol, basis, factor, rng, tol,
         art_rule, deadline=float("inf"), feas_tol=None, engine="auto", trace=None):
    """Lemke on the scaled system ``lcp`` from ``basis`` (None: from ``w = 0``); a start
    whose basic values are ≥ ``−feas_tol`` (default ``tol``) is the answer at once.

    ``engine``: "numpy", "numba", "auto" (numba when installed), or "plain" (the compiled
    loop's Python source, run uncompiled: for tests). ``trace``: a list to which each
    entering variable is appended as ``(index, is_w)`` (the artificial: ``(-1, True)``)."""
    n = lcp.n
    B = _Basis(lcp.M, lcp.r, n + 1)
    if lcp.free is not None:
        B.free = lcp.free
    if basis is not None and not _start_from(B, basis, factor, rng):
        return B, Status.NUMERICAL_ERROR, 0, "warm-start basis is singular"
    p = B.p
    if feasible(B, tol if feas_tol is None else feas_tol):
        return B, Status.SOLVED, 0, ""
    if B.pending is not None and not _resolve(B, rng):
        return B, Status.NUMERICAL_ERROR, 0, "warm-start basis is singular"
    # the artificial column: −d cold; −C·1 from a warm basis (so that C⁻¹a = −1)
    if basis is None:
        B.art_col = -d
    else:
        ones_Y = (B.rpos < 0).astype(float)
        B.art_col = -(ones_Y + B.AX[:, :p] @ np.ones(p))
    var, is_w, first = B.ART, True, True
    kernel = auto() if engine == "auto" else None
    # a 1 × 1 LCP pivots in numpy: its arrays are C- and F-contiguous at once, which numba
    # types apart from the warm-up's, and it would compile the loop anew (seconds, once)
    if engine == "numpy" or (engine == "auto" and kernel is None) or (
            n == 1 and engine != "plain"):
        t = time.perf_counter()
        out = _loop_numpy(B, var, is_w, first, cap_iter, check_every, refactor_tol, pivot_tol,
                          rng, art_rule, deadline, trace)
        if engine == "auto":
            spent(time.perf_counter() - t)
        return out
    return _loop_kernel(B, var, is_w, first, cap_iter, check_every, refactor_tol, pivot_tol,
                        rng, art_rule, deadline, trace,
                        pivots if engine == "plain" else kernel or compiled() or pivots)


def _checkpoint(B: _Basis, rng, refactor_tol):
    """Every ``check_every`` pivots: ``K⁻¹`` rebuilt if it drifted, else the values
    recomputed from it. False if the basis became singular."""
    if B.drift(rng) > refactor_tol:
        try:
            B.refactor()
        except (np.linalg.LinAlgError, sla.LinAlgWarning, ValueError):
            return False
    else:
        B.recompute_values()
    return True


def _loop_numpy(B, var, is_w, first, cap_iter, check_every, refactor_tol, pivot_tol, rng,
                art_rule, deadline, trace):
    """The pivoting loop in numpy (the reference; used without numba)."""
    it = 0
    clock = time.perf_counter
    while it < cap_iter:
        if clock() > deadline:
            B.recompute_values()
            return B, Status.TIME_LIMIT, it, f"time limit reached after {it} pivots"
        a = B.column(var, is_w)
        aX, beta = B.direction(a)
        if trace is not None:
            trace.append((int(var), bool(is_w)))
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
        if it % check_every == 0 and not _checkpoint(B, rng, refactor_tol):
            return B, Status.NUMERICAL_ERROR, it, "basis became singular"
    return B, Status.ITERATION_LIMIT, it, f"{it} pivots without a solution"


def _loop_kernel(B, var, is_w, first, cap_iter, check_every, refactor_tol, pivot_tol, rng,
                 art_rule, deadline, trace, kernel):
    """The same loop, ``check_every`` pivots at a time in the compiled kernel
    (:mod:`lcpfric.backends._kernel`); the time limit is checked between calls. ``K⁻¹``
    lives in the kernel's buffer ``G`` until the end."""
    cap = B.xs.shape[0]
    G = np.zeros((cap, cap))
    G[: B.p, : B.p] = B.Kinv
    drift, values = helpers()
    # copies of the read-only free flags and right-hand side of a system (numba types a
    # read-only array apart from a writable one: they would compile the loop anew)
    free = np.array(B.free, dtype=np.bool_)
    r = np.array(B.r, dtype=float)
    art = np.ascontiguousarray(B.art_col, dtype=float)
    none = np.zeros((0, 2), dtype=np.int64)
    it = 0
    clock = time.perf_counter
    status, msg = Status.ITERATION_LIMIT, ""
    while it < cap_iter:
        if clock() > deadline:
            values(G, B.AX, B.rs, r, B.p, B.xX, B.z)
            status, msg = Status.TIME_LIMIT, f"time limit reached after {it} pivots"
            break
        steps = min(check_every - it % check_every, cap_iter - it)
        log = np.zeros((steps, 2), dtype=np.int64) if trace is not None else none
        out, k, p, var, is_w = kernel(
            B.MF, B.AX, G, B.xs, B.rs, B.rpos, B.xpos, B.xX, B.z, free, art, B.p, int(var),
            bool(is_w), bool(first), steps, pivot_tol, bool(art_rule), _TIE, _TIE_ABS,
            _BIG_AMONG_TIES, log)
        B.p = p
        if trace is not None:
            trace.extend((int(v), bool(w)) for v, w in log[: k + (out in (RAY, NO_CANDIDATE))])
        it += k
        first = first and k == 0
        if out == SOLVED:
            values(G, B.AX, B.rs, r, p, B.xX, B.z)
            status = Status.SOLVED
            break
        if out in (RAY, NO_CANDIDATE):
            status = Status.RAY_TERMINATION
            msg = f"ray on entering {'w' if is_w else 'z'}[{var}]"
            break
        if it % check_every == 0:
            if p and drift(G, B.AX, B.rs, p, rng.standard_normal(p)) > refactor_tol:
                B.Kinv = G[:p, :p].copy()
                try:
                    B.refactor()
                except (np.linalg.LinAlgError, sla.LinAlgWarning, ValueError):
                    status, msg = Status.NUMERICAL_ERROR, "basis became singular"
                    break
                G[:p, :p] = B.Kinv
            else:
                values(G, B.AX, B.rs, r, p, B.xX, B.z)
    else:
        msg = f"{it} pivots without a solution"
    B.Kinv = G[: B.p, : B.p].copy()
    return B, status, it, msg

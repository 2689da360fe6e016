"""The pivoting loop of :mod:`lcpfric.backends._pivoting`, compiled with numba when it is
installed (``pip install lcpfric[fast]``).

The same rules as the numpy engine, statement for statement: the direction ``α = C⁻¹ a``,
the ratio test with its ties (the artificial leaves on a tie; among tied rows, small pivots
drop out; then the lexicographic minimum of the rows of ``C⁻¹``), and the four updates of
``K⁻¹`` (column replaced, bordered, deflated, row replaced). What stays in Python is what is
done once per ``check_every`` pivots: the time limit, the drift check and a refactorization.

Compiled with ``fastmath={"reassoc", "contract"}``: the dot products may be summed in any
order (as BLAS does), which lets them vectorize: 1.6× fewer seconds per pivot at n = 1200,
3× at n = 300 (measured with the gathered ``a_R``); no flag that assumes finite values, since
the ratio test starts from ±inf.

Why compiled: at n ≤ 300 a pivot costs O(p²) ≤ 10⁵ flops, a few microseconds, but the numpy
engine spends about 50–90 µs of interpreter time per pivot on its dozen small array
operations. Here ``K⁻¹`` lives in a ``cap × cap`` buffer (only its leading ``p × p`` block
is meaningful) so that no pivot allocates.

The loop is plain Python over numpy arrays: without numba it still runs (slowly), which is
how the tests check it against the numpy engine on machines either way.
"""

from __future__ import annotations

import numpy as np

ART = -1
# outcomes of one call
CHUNK, SOLVED, RAY, NO_CANDIDATE = 0, 1, 2, 3
REFACTOR = 4  # (:func:`cold`: a drift that needs a refactorization)


def pivots(MF, AX, G, xs, rs, rpos, xpos, xX, z, free, art_col, p, var, is_w, first, steps,
           pivot_tol, art_rule, tie, tie_abs, big_among_ties, trace):
    """Up to ``steps`` complementary pivots from the state given (modified in place).

    Returns ``(outcome, pivots taken, p, var, is_w)``: ``var``/``is_w`` the variable to
    enter next (for a ray: the one that found no blocking row). ``trace`` (``steps × 2``
    int64, or 0 rows) records each entering variable as ``(var, is_w)``.
    """
    n = z.shape[0]
    a = np.empty(n)
    aX = np.empty(n + 1)
    beta = np.empty(n)
    rho = np.empty(n + 1)
    col = np.empty(n + 1)
    alpha = np.empty(n + 1)
    x = np.empty(n + 1)
    where = np.empty(n + 1, dtype=np.int64)  # slot (< p) or row index + p of each candidate
    cand = np.empty(n + 1, dtype=np.int64)
    taken = 0
    while taken < steps:
        # ------------------------------------------------------------ the entering column
        if var == ART:
            for i in range(n):
                a[i] = art_col[i]
        elif is_w:
            for i in range(n):
                a[i] = -MF[i, var]
        else:
            for i in range(n):
                a[i] = 0.0
            a[var] = 1.0
        # α: aX = K⁻¹ a_R, β = a − A_X aX
        for j in range(p):
            rho[j] = a[rs[j]]  # a_R, gathered once
        for s in range(p):
            acc = 0.0
            for j in range(p):
                acc += G[s, j] * rho[j]
            aX[s] = acc
        for i in range(n):
            beta[i] = a[i]
        for s in range(p):
            f = aX[s]
            if f != 0.0:
                for i in range(n):
                    beta[i] -= f * AX[i, s]
        if trace.shape[0] > taken:
            trace[taken, 0] = var
            trace[taken, 1] = 1 if is_w else 0
        # ------------------------------------------------------------ the ratio test
        m = 0
        for s in range(p):
            alpha[m] = aX[s]
            x[m] = xX[s]
            where[m] = s
            m += 1
        for i in range(n):
            if rpos[i] < 0:
                alpha[m] = beta[i]
                x[m] = z[i]
                where[m] = p + i
                m += 1
        nc = 0
        theta = 0.0
        sign = 1.0
        art_slot = -1
        if first:
            sign = -1.0
            theta = -np.inf
            for t in range(m):
                bounded = t >= p or xs[t] < 0 or not free[xs[t]]
                if alpha[t] < 0 and bounded:
                    rat = x[t] / alpha[t]
                    if rat > theta:
                        theta = rat
                    cand[nc] = t
                    nc += 1
            if nc == 0:
                return NO_CANDIDATE, taken, p, var, is_w
            k = 0
            for c in range(nc):
                t = cand[c]
                if x[t] - theta * alpha[t] <= tie * abs(x[t]) + tie_abs:
                    cand[k] = t
                    k += 1
            nc = k
        else:
            theta = np.inf
            for t in range(m):
                bounded = t >= p or xs[t] < 0 or not free[xs[t]]
                if alpha[t] > pivot_tol and bounded:
                    xc = max(x[t], 0.0)
                    rat = xc / alpha[t]
                    if rat < theta:
                        theta = rat
                    cand[nc] = t
                    nc += 1
            if nc == 0:
                return RAY, taken, p, var, is_w
            k = 0
            for c in range(nc):
                t = cand[c]
                xc = max(x[t], 0.0)
                if xc - theta * alpha[t] <= tie * xc + tie_abs:
                    cand[k] = t
                    k += 1
            nc = k
            if art_rule:
                for c in range(nc):
                    t = cand[c]
                    if t < p and xs[t] == ART:
                        art_slot = t
                        break
        if art_slot >= 0:
            t = art_slot
            theta = max(x[t], 0.0) / alpha[t]
        else:
            if nc > 1:  # small pivots among the tied rows drop out
                top = 0.0
                for c in range(nc):
                    top = max(top, abs(alpha[cand[c]]))
                k = 0
                for c in range(nc):
                    if abs(alpha[cand[c]]) >= big_among_ties * top:
                        cand[k] = cand[c]
                        k += 1
                nc = k
            if nc > 1:
                t = _lexmin(G, AX, rs, p, n, cand, nc, where, alpha, sign, tie)
            else:
                t = cand[0]
            theta = max(x[t] / alpha[t], 0.0)
        # ------------------------------------------------------------ the update
        if t < p:
            leave_slot, leave_row = t, -1
            leaving, leaving_is_w = xs[t], True
        else:
            leave_slot, leave_row = -1, where[t] - p
            leaving, leaving_is_w = leave_row, False
        for s in range(p):
            xX[s] -= theta * aX[s]
        for i in range(n):
            z[i] -= theta * beta[i]
        if is_w or var == ART:
            if leave_slot >= 0:  # column replacement
                s = leave_slot
                piv = aX[s]
                for j in range(p):
                    rho[j] = G[s, j] / piv
                for i in range(p):
                    f = aX[i]
                    if f != 0.0:
                        for j in range(p):
                            G[i, j] -= f * rho[j]
                for j in range(p):
                    G[s, j] = rho[j]
            else:  # bordering: z_i leaves, row i joins R, the column joins X
                i0 = leave_row
                piv = beta[i0]
                _row_times_inverse(AX, G, i0, p, rho)
                for i in range(p):
                    f = aX[i] / piv
                    for j in range(p):
                        G[i, j] += f * rho[j]
                    G[i, p] = -f
                for j in range(p):
                    G[p, j] = -rho[j] / piv
                G[p, p] = 1.0 / piv
                rs[p] = i0
                rpos[i0] = p
                xs[p] = ART
                s = p
                p += 1
            old = xs[s]
            if old != ART:
                xpos[old] = -1
            xs[s] = var
            if var != ART:
                xpos[var] = s
            for i in range(n):
                AX[i, s] = a[i]
            xX[s] = theta
        else:
            e = var  # z_e enters: row e leaves R
            c = rpos[e]
            if leave_slot >= 0:  # deflation: X slot s and R slot c removed
                s = leave_slot
                piv = G[s, c]
                for i in range(p):
                    col[i] = G[i, c]
                for j in range(p):
                    rho[j] = G[s, j]
                for i in range(p):
                    f = col[i] / piv
                    if f != 0.0:
                        for j in range(p):
                            G[i, j] -= f * rho[j]
                p = _drop(AX, G, xs, rs, rpos, xpos, xX, s, c, p, n)
            else:  # row replacement: R slot c now stands for row i
                i0 = leave_row
                _row_times_inverse(AX, G, i0, p, rho)
                piv = rho[c]
                rho[c] -= 1.0
                for i in range(p):
                    col[i] = G[i, c]
                for i in range(p):
                    f = col[i] / piv
                    if f != 0.0:
                        for j in range(p):
                            G[i, j] -= f * rho[j]
                rpos[e] = -1
                rs[c] = i0
                rpos[i0] = c
            z[e] = theta
        taken += 1
        first = False
        if leaving == ART:
            return SOLVED, taken, p, var, is_w
        var, is_w = leaving, not leaving_is_w
    return CHUNK, taken, p, var, is_w


def cold(MF, r, dz, row_comp, n_comp, budget, check_every, refactor_tol, normals, pivot_tol,
         art_rule, tie, tie_abs, big_among_ties, feas_tol):
    """A cold run of :func:`lcpfric.backends._pivoting._run` in one call, pivot for pivot:
    Lemke from ``w = 0`` with covering vector 1 on the scaled LCP ``z̃ = M̃ w̃ + r̃``
    (``MF = M̃`` column-major; ``r̃ = r / d_z`` over its largest entry in each component of
    ``row_comp``, as :func:`lcpfric.backends._scaling.normalized` makes it), up to
    ``budget`` pivots, its state made here. Every ``check_every`` pivots the drift is
    measured with the next ``p`` of ``normals`` (drawn beforehand from the solve's generator,
    whose draws are the same however they are split: the Python loop's vectors) and the
    values recomputed, as :func:`~lcpfric.backends._pivoting._loop_kernel` does between its
    calls; a drift above ``refactor_tol``, which needs a refactorization, ends the call
    (REFACTOR). A start with ``r̃ ≥ −feas_tol`` is the answer with no pivot
    (:func:`lcpfric.backends._pivoting.feasible`).

    Returns ``(outcome, pivots, xs, rs, K⁻¹, w̃, r̃, level)``: SOLVED, RAY (also for the
    artificial's step finding no row), CHUNK (the budget spent) or REFACTOR; the X slots'
    variables, the R slots' rows, and on SOLVED the basic values recomputed from ``K⁻¹``
    (:func:`values`) in ``w̃ ≥ 0``; ``level`` the largest ``|r / d_z|`` per component."""
    n = r.shape[0]
    cap = n + 1
    rt = np.empty(n)
    level = np.zeros(n_comp)
    for i in range(n):
        rt[i] = r[i] / dz[i]
        c = row_comp[i]
        level[c] = max(level[c], abs(rt[i]))
    for c in range(n_comp):
        if not level[c] > 0.0:
            level[c] = 1.0
    lo = np.inf
    for i in range(n):
        rt[i] = rt[i] / level[row_comp[i]]
        lo = min(lo, rt[i])
    AX = np.zeros((cap, n)).T  # column-major n × cap, as the Python engine keeps it
    G = np.zeros((cap, cap))
    xs = np.empty(cap, dtype=np.int64)
    rs = np.empty(cap, dtype=np.int64)
    rpos = np.full(n, -1, dtype=np.int64)
    xpos = np.full(n, -1, dtype=np.int64)
    xX = np.zeros(cap)
    z = rt.copy()
    wt = np.zeros(n)
    if lo >= -feas_tol:  # (max |r̃| = 1)
        return SOLVED, 0, xs[:0].copy(), rs[:0].copy(), G[:0, :0].copy(), wt, rt, level
    art = np.full(n, -1.0)
    free = np.zeros(n, dtype=np.bool_)
    trace = np.zeros((0, 2), dtype=np.int64)
    # the loop's state from run-time values, not constants: a constant would be typed as a
    # literal in the call below, which would then compile the loop a second time
    it = used = p = budget - budget
    var = p + ART
    is_w = first = budget >= 0
    out = CHUNK
    while it < budget:
        steps = min(check_every - it % check_every, budget - it)
        out, k, p, var, is_w = _loop(
            MF, AX, G, xs, rs, rpos, xpos, xX, z, free, art, p, var, is_w, first, steps,
            pivot_tol, art_rule, tie, tie_abs, big_among_ties, trace)
        it += k
        first = first and k == 0
        if out == SOLVED:
            values(G, AX, rs, rt, p, xX, z)
            for s in range(p):
                if xs[s] >= 0:
                    wt[xs[s]] = max(xX[s], 0.0)
            break
        if out == RAY or out == NO_CANDIDATE:
            out = RAY
            break
        if it % check_every == 0:
            if p > 0:
                v = normals[used:used + p].copy()  # (writable, as the Python loop's draw:
                used += p  # one compiled variant of drift for both)
                if drift(G, AX, rs, p, v) > refactor_tol:
                    out = REFACTOR
                    break
            values(G, AX, rs, rt, p, xX, z)
    return out, it, xs[:p].copy(), rs[:p].copy(), G[:p, :p].copy(), wt, rt, level


def _row_times_inverse(AX, G, i, p, out):
    """``out[:p] = AX[i, :p] @ K⁻¹``."""
    for j in range(p):
        out[j] = 0.0
    for s in range(p):
        f = AX[i, s]
        if f != 0.0:
            for j in range(p):
                out[j] += f * G[s, j]


def _lexmin(G, AX, rs, p, n, cand, nc, where, alpha, sign, tie):
    """The candidate whose row of ``C⁻¹ / (sign α)`` is lexicographically smallest."""
    rows = np.zeros((nc, n))
    rho = np.empty(p + 1)
    for c in range(nc):
        t = cand[c]
        scale = 1.0 / (sign * alpha[t])
        if t < p:
            for j in range(p):
                rows[c, rs[j]] = G[t, j] * scale
        else:
            i = where[t] - p
            _row_times_inverse(AX, G, i, p, rho)
            for j in range(p):
                rows[c, rs[j]] = -rho[j] * scale
            rows[c, i] += scale
    alive = np.ones(nc, dtype=np.bool_)
    left = nc
    for j in range(n):
        vmin = np.inf
        for c in range(nc):
            if alive[c] and rows[c, j] < vmin:
                vmin = rows[c, j]
        bound = vmin + tie * max(1.0, abs(vmin))
        left = 0
        for c in range(nc):
            if alive[c]:
                if rows[c, j] <= bound:
                    left += 1
                else:
                    alive[c] = False
        if left == 1:
            break
    for c in range(nc):
        if alive[c]:
            return cand[c]
    return cand[0]


def _drop(AX, G, xs, rs, rpos, xpos, xX, s, c, p, n):
    """Remove X slot ``s`` and R slot ``c`` (the last slot moves into the hole); new p."""
    last = p - 1
    var = xs[s]
    if var != ART:
        xpos[var] = -1
    rpos[rs[c]] = -1
    if s != last:
        moved = xs[last]
        xs[s] = moved
        if moved != ART:
            xpos[moved] = s
        for i in range(n):
            AX[i, s] = AX[i, last]
        xX[s] = xX[last]
        for j in range(p):
            G[s, j] = G[last, j]
    if c != last:
        moved = rs[last]
        rs[c] = moved
        rpos[moved] = c
        for i in range(p):
            G[i, c] = G[i, last]
    return last


def drift(G, AX, rs, p, v):
    """``max |K⁻¹ K v − v|`` (``K = AX[rs, :p]``), the check of the updated inverse (``K v``
    as the rows ``R`` of ``A_X v``, read down the columns)."""
    n = AX.shape[0]
    y = np.zeros(n)
    for s in range(p):
        f = v[s]
        for i in range(n):
            y[i] += AX[i, s] * f
    Kv = np.empty(p)
    for j in range(p):
        Kv[j] = y[rs[j]]
    worst = 0.0
    for i in range(p):
        acc = 0.0
        for j in range(p):
            acc += G[i, j] * Kv[j]
        worst = max(worst, abs(acc - v[i]))
    return worst


def values(G, AX, rs, r, p, xX, z):
    """The basic values from ``K⁻¹`` (``x_X = K⁻¹ r_R``, refined while the residual halves,
    at most 3 steps) and ``z = r − A_X x_X`` on the rows where ``z`` is basic: the numpy
    engine's :meth:`~lcpfric.backends._pivoting._Basis.recompute_values`, step for step. Each
    residual comes from one product with the basic columns over all rows (``y = A_X x``,
    read down the columns: it vectorizes, where gathering the rows of ``K`` does not; 3.5×
    faster at p = 147), which gives ``z = r − y`` at the end as well."""
    n = r.shape[0]
    rR = np.empty(p)
    for j in range(p):
        rR[j] = r[rs[j]]
    x = np.zeros(p)
    _times_inverse(G, rR, p, x)
    y = np.empty(n)
    res = np.empty(p)
    step = np.empty(p)
    size = _residual(AX, rs, rR, x, p, y, res)
    for _ in range(3):
        _times_inverse(G, res, p, step)
        for i in range(p):
            x[i] += step[i]
        new = _residual(AX, rs, rR, x, p, y, res)
        if not new < 0.5 * size:
            break
        size = new
    for i in range(p):
        xX[i] = x[i]
    for i in range(n):
        z[i] = r[i] - y[i]


def _times_inverse(G, v, p, out):
    """``out = K⁻¹ v`` (``K⁻¹ = G[:p, :p]``)."""
    for i in range(p):
        acc = 0.0
        for j in range(p):
            acc += G[i, j] * v[j]
        out[i] = acc


def _residual(AX, rs, rR, x, p, y, res):
    """``y = A_X x`` (all rows) and ``res = r_R − y_R``; returns ``max |res|``."""
    n = y.shape[0]
    for i in range(n):
        y[i] = 0.0
    for s in range(p):
        f = x[s]
        for i in range(n):
            y[i] += AX[i, s] * f
    size = 0.0
    for j in range(p):
        res[j] = rR[j] - y[rs[j]]
        size = max(size, abs(res[j]))
    return size


_loop = pivots  # the loop :func:`cold` calls: compiled with it
_COMPILED = None
#: seconds of pivoting in the numpy loop, in this process, by solves with engine="auto"
_NUMPY_SECONDS = [0.0]
#: engine="auto" loads the compiled loop once the numpy loop has pivoted this long (loading
#: numba costs 0.5–0.8 s a process: a process that pivots less, such as one Example 1
#: history, would lose; one that pivots more gains several times over)
LOAD_AFTER = 1.0


def auto():
    """The loop for engine="auto": the compiled one once it is loaded; before that, only
    after the numpy loop has spent :data:`LOAD_AFTER` seconds pivoting in this process (and
    only if numba is installed); else None (the numpy loop)."""
    if _COMPILED:
        return _COMPILED
    if _COMPILED is False or _NUMPY_SECONDS[0] < LOAD_AFTER:
        return None
    return compiled()  # None, and remembered as such, when numba is not installed


def spent(seconds: float) -> None:
    """Count ``seconds`` of pivoting in the numpy loop (engine="auto")."""
    _NUMPY_SECONDS[0] += seconds


def compiled():
    """The compiled loop, or None when numba is not installed (compiled on first use and
    cached on disk)."""
    global _COMPILED
    if _COMPILED is None:
        try:
            import numba
        except ImportError:
            _COMPILED = False
        else:
            jit = numba.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
            g = globals()
            plain = {name: getattr(g[name], "py_func", g[name])  # (compiled before: its source)
                     for name in ("_row_times_inverse", "_lexmin", "_drop", "_residual",
                                  "_times_inverse", "drift", "values")}
            for name, f in plain.items():
                g[name] = jit(f)
            kernel = g["_loop"] = jit(pivots)  # (``pivots`` itself stays plain: engine="plain")
            g["cold"] = jit(getattr(cold, "py_func", cold))
            try:
                _warm(kernel)  # compiled (or loaded from the cache) here, once
                _compile_bound(numba)
            except Exception as exc:  # a numba that cannot compile it: the numpy loop
                import warnings

                from .. import certificate

                certificate.use_compiled(None)
                g.update(plain)
                g["cold"], g["_loop"] = getattr(g["cold"], "py_func", g["cold"]), pivots
                warnings.warn(f"numba could not compile Lemke's pivoting loop ({exc}); "
                              "the numpy loop is used", RuntimeWarning, stacklevel=3)
                kernel = False
            _COMPILED = kernel
    return _COMPILED or None


def _compile_bound(numba) -> None:
    """The certificate's clear-pass bound (:func:`lcpfric.certificate.clear_bound`),
    compiled for read-only arrays of any layout (one signature: what a solve passes is
    read-only or converts to it), and handed to the certificate."""
    from numba import types

    from .. import certificate

    v = types.Array(types.float64, 1, "A", readonly=True)
    i = types.Array(types.int64, 1, "A", readonly=True)
    sig = types.float64(v, v, v, v, i, i, v, v)
    fn = getattr(certificate.clear_bound, "py_func", certificate.clear_bound)
    certificate.use_compiled(numba.njit(sig, cache=True, nogil=True)(fn))


def _warm(kernel) -> None:
    """One call on a 2 × 2 LCP with the argument types the backend passes (so that the
    compilation happens here, and a failure of it is known before any solve)."""
    n, cap = 2, 3
    MF = np.asfortranarray([[2.0, 1.0], [1.0, 2.0]])
    MF.setflags(write=False)  # as the LCP keeps its pivoting matrix
    AX = np.zeros((n, cap), order="F")
    G = np.zeros((cap, cap))
    idx = [np.full(k, -1, dtype=np.int64) for k in (cap, cap, n, n)]
    z = np.array([-1.0, -1.0])
    drift(G, AX, idx[1], 0, np.zeros(0))
    kernel(MF, AX, G, *idx, np.zeros(cap), z, np.zeros(n, dtype=np.bool_), -np.ones(n), 0,
           ART, True, True, 25, 1e-9, True, 1e-12, 1e-14, 1e-3, np.zeros((0, 2), np.int64))
    values(G, AX, idx[1], np.array([-1.0, -1.0]), 0, np.zeros(cap), z)
    r, normals = np.array([-1.0, 1.0]), np.zeros(0)
    for a in (r, normals):  # as an LCP keeps its data and the solve its normals (read-only;
        a.setflags(write=False)  # the units and component labels are writable)
    cold(MF, r, np.ones(n), np.zeros(n, dtype=np.int64), 1, 25, 25, 1e-9, normals, 1e-9,
         True, 1e-12, 1e-14, 1e-3, 1e-10)


def helpers():
    """(drift, values), compiled when :func:`compiled` is."""
    compiled()
    return drift, values

"""The compiled pivoting loop takes the pivots of the numpy engine and of textbook Lemke.

The textbook method here is the dense tableau of Cottle, Pang & Stone (§4.4), written in this
file: the whole ``n × 2n+1`` tableau and the basis inverse updated by Gauss–Jordan steps,
the lexicographic ratio test on ``[x, C⁻¹]``, the artificial leaving on a tie. The backend's
engines keep only ``K⁻¹`` of the reduced basis (O(p²) per pivot); on problems without
ties all three must enter the same variables in the same order.
"""

from pathlib import Path

import numpy as np
import pytest

from lcpfric import LCP, solve
from lcpfric.backends._kernel import compiled
from lcpfric.backends._pivoting import _run
from lcpfric.backends._scaling import _Scaled
from lcpfric.io import data_dir, read_siconos
from lcpfric.testing import random_friction_problem

DATA = data_dir()


def textbook(M, r, d, cap=10_000):
    """Lemke's entering variables as ``(index, is_w)`` (``(-1, True)``: the artificial),
    with the convention of the backend: ``z = M w + r``, basis matrix columns ``e_i`` for
    ``z_i``, ``−M[:, j]`` for ``w_j``, ``−d`` for the artificial."""
    n = r.size
    A = np.hstack([np.eye(n), -M, -d[:, None]])  # variables: z_0..z_{n−1}, w_0..w_{n−1}, w0
    Binv = np.eye(n)
    b = r.astype(float).copy()
    basic = list(range(n))
    art = 2 * n
    trace = []
    if b.min() >= 0:
        return trace, b, basic
    enter = art
    for step in range(cap):
        trace.append((-1, True) if enter == art else (enter - n, True) if enter >= n
                     else (enter, False))
        y = Binv @ A[:, enter]
        if step == 0:  # the artificial enters: the most negative b_i / d_i leaves
            rows = np.flatnonzero(y < 0)
            best = max(b[i] / y[i] for i in rows)  # the level that lifts every b_i to ≥ 0
            sign = -1.0
            tied = [i for i in rows if b[i] - best * y[i] <= 1e-12 * abs(b[i]) + 1e-14]
        else:
            rows = np.flatnonzero(y > 1e-9)
            if rows.size == 0:
                return trace, None, basic  # ray
            ratios = np.maximum(b[rows], 0) / y[rows]
            best = ratios.min()
            tied = [i for i in rows if max(b[i], 0) - best * y[i] <= 1e-12 * max(b[i], 0)
                    + 1e-14]
            sign = 1.0
            if any(basic[i] == art for i in tied):
                tied = [next(i for i in tied if basic[i] == art)]
        if len(tied) > 1:  # lexicographic on the rows of C⁻¹ / α
            tied = sorted(tied, key=lambda i: tuple(Binv[i] / (sign * y[i])))
        i = tied[0]
        leaving = basic[i]
        # Gauss–Jordan on row i
        piv = y[i]
        Binv[i] /= piv
        b[i] /= piv
        for j in range(n):
            if j != i and y[j] != 0:
                Binv[j] -= y[j] * Binv[i]
                b[j] -= y[j] * b[i]
        basic[i] = enter
        if leaving == art:
            return trace, b, basic
        enter = leaving + n if leaving < n else leaving - n  # the complement
    raise AssertionError("no end within the cap")


def engine_trace(M, r, d, engine):
    """The entering variables of the backend's pivoting on the unscaled system."""
    n = r.size
    sc = _Scaled(np.asfortranarray(M), r, np.ones(n), np.ones(n))
    trace = []
    B, status, it, _ = _run(sc, cap_iter=50 * n + 100, d=d, check_every=25, refactor_tol=1e-9,
                            pivot_tol=1e-9, basis=None, factor=None,
                            rng=np.random.default_rng(0), tol=1e-10, art_rule=True,
                            engine=engine, trace=trace)
    return trace, B, status, it


def problems():
    """Generic (tie-free) LCPs: positive definite, non-symmetric P-matrices, and friction
    LCPs of eq. (43) without rigid-body rows (whose q± columns would tie by construction)."""
    out = []
    for seed in range(6):
        rng = np.random.default_rng(seed)
        n = 5 + 4 * seed
        A = rng.standard_normal((n, n))
        out.append((f"spd n={n}", A @ A.T + 0.1 * np.eye(n), rng.standard_normal(n)))
        S = rng.standard_normal((n, n))
        out.append((f"P n={n}", np.eye(n) * n + S - S.T + 0.3 * S, rng.standard_normal(n)))
    for seed in range(4):
        lcp = random_friction_problem(3 + 3 * seed, 0.3 + 0.2 * seed, seed=seed).lcp()
        out.append((f"friction k={lcp.layout.k}", lcp.M, lcp.r))
    return out


ENGINES = ["numpy", "numba"] if compiled() is not None else ["numpy"]


@pytest.mark.parametrize("case", problems(), ids=lambda c: c[0])
@pytest.mark.parametrize("engine", ENGINES + ["plain"])
def test_pivots_are_the_textbook_ones(case, engine):
    _, M, r = case
    d = np.ones(r.size)
    want, b, basic = textbook(M, r, d)
    got, B, status, it = engine_trace(M, r, d, engine)
    assert got == want
    assert it == len(want)
    if b is not None:  # the same final basis, and the same point
        n = r.size
        w = np.zeros(n)
        for i, v in enumerate(basic):
            if n <= v < 2 * n:
                w[v - n] = b[i]
        np.testing.assert_allclose(B.w(), w, rtol=1e-8, atol=1e-10 * np.abs(r).max())


def _assert_solves(lcp, w):
    """w ≥ 0, z = M w + r ≥ 0 and min(w, z) = 0, computed here, to 1e-9 of the LCP's own
    scale ‖M‖∞‖w‖∞ + ‖r‖∞: rounding in z = M w + r is a few ulps of it times cond(basis)
    (≤ 1e6 on these problems), hence 1e-9."""
    z = lcp.M @ w + lcp.r
    Mn = np.abs(lcp.M).sum(axis=1).max()
    tol = 1e-9 * (Mn * np.abs(w).max() + np.abs(lcp.r).max())
    assert w.min() >= 0 and z.min() >= -tol
    assert np.max(np.minimum(w * Mn, np.abs(z))) <= tol


SICONOS = sorted((DATA / "fc2d").glob("*.dat")) if DATA.is_dir() else []


@pytest.mark.skipif(compiled() is None, reason="numba is not installed (pip install .[fast])")
@pytest.mark.parametrize("path", [p for p in SICONOS if p.stat().st_size < 2_000_000],
                         ids=lambda p: p.stem)
def test_engines_agree_on_the_siconos_problems(path):
    """Degenerate problems too (ties broken lexicographically): the compiled loop enters
    the same variables as the numpy one, and both answers satisfy the LCP."""
    lcp = read_siconos(path).lcp()
    runs = {e: solve(lcp, engine=e, crash_start=False) for e in ("numpy", "numba")}
    assert runs["numba"].iterations == runs["numpy"].iterations
    assert [a["pivots"] for a in runs["numba"].extras.get("attempts", [])] == \
        [a["pivots"] for a in runs["numpy"].extras.get("attempts", [])]
    for s in runs.values():
        assert s.found
        _assert_solves(lcp, s.w)

@pytest.mark.skipif(compiled() is None, reason="numba is not installed (pip install .[fast])")
@pytest.mark.parametrize("scale", [1e-8, 1.0, 1e8])
def test_engines_agree_at_any_scale(scale):
    """The default (scaled, crash, mixed) path: the same pivots with either engine, and the
    answer scales with the data."""
    lcp = random_friction_problem(30, 0.4, m=2, seed=3).lcp()
    scaled = LCP(lcp.M * scale, lcp.r * scale, layout=lcp.layout)
    a = solve(scaled, engine="numpy")
    b = solve(scaled, engine="numba")
    assert a.found and b.found and a.iterations == b.iterations
    ref = solve(lcp, engine="numpy")
    np.testing.assert_allclose(b.w, ref.w, rtol=1e-8, atol=1e-9 * np.abs(ref.w).max())



@pytest.mark.skipif(compiled() is None, reason="numba is not installed (pip install .[fast])")
def test_compiled_loop_starts_cold_below_600_and_from_the_crash_above():
    """With the compiled loop a cold run comes first below n = 600 (the crash is then not
    even computed), the crash start first from 600; with the numpy loop the crash always
    comes first. Each answer satisfies the LCP (checked from the data)."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "studies"))
    from bench_lemke import punch_problem

    for k, first in ((20, "cold"), (100, "cold"), (200, "crash")):
        lcp = punch_problem(k).lcp()
        s = solve(lcp, engine="numba")
        assert s.extras["attempts"][0]["start"] == first
        assert ("crash" in s.extras) == (first == "crash")
        assert s.found
        _assert_solves(lcp, s.w)
    s = solve(punch_problem(20).lcp(), engine="numpy")
    assert s.extras["attempts"][0]["start"] == "crash"


@pytest.mark.skipif(compiled() is None, reason="numba is not installed (pip install .[fast])")
def test_a_numba_that_cannot_compile_falls_back_to_numpy(monkeypatch):
    """If compiling the loop fails, the backend warns once and pivots in numpy: the same
    answer, no exception out of solve."""
    import lcpfric.backends._kernel as K

    def broken(kernel):
        raise RuntimeError("no compiler for this")

    lcp = LCP(np.array([[2.0, 1.0], [1.0, 2.0]]), np.array([-1.0, -1.0]))
    monkeypatch.setattr(K, "_COMPILED", None)
    monkeypatch.setattr(K, "_warm", broken)
    try:
        with pytest.warns(RuntimeWarning, match="numba could not compile"):
            assert K.compiled() is None
        s = solve(lcp, crash_start=False)
        assert s.found and s.extras["attempts"][0]["start"] == "cold"
        np.testing.assert_allclose(s.w, [1 / 3, 1 / 3], rtol=1e-12)
    finally:
        monkeypatch.undo()
        K._COMPILED = None
        assert K.compiled() is not None  # compiled again (from the disk cache)


@pytest.mark.skipif(compiled() is None, reason="numba is not installed (pip install .[fast])")
def test_auto_loads_the_compiled_loop_after_a_second_of_numpy_pivoting(monkeypatch):
    """engine="auto": the numpy loop while this process has pivoted less than LOAD_AFTER
    seconds in it (and the time it spends is counted), the compiled loop from then on."""
    import lcpfric.backends._kernel as K

    monkeypatch.setattr(K, "_COMPILED", None)
    monkeypatch.setattr(K, "_NUMPY_SECONDS", [0.0])
    assert K.auto() is None
    before = K._NUMPY_SECONDS[0]
    s = solve(random_friction_problem(20, 0.3, seed=2).lcp(), crash_start=False)
    assert s.found and K._NUMPY_SECONDS[0] > before  # pivoted in numpy, and counted
    K.spent(K.LOAD_AFTER)
    kernel = K.auto()
    assert kernel is not None and kernel is K._COMPILED  # loaded now (from the cache)


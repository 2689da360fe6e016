"""The crash start's Schur-complement updates of its block's inverse (lcpfric.backends._crash):
exact against a fresh inverse, and the answers of a solve that starts from them checked here
from the data alone, in three sets of units."""

import numpy as np
import pytest

from lcpfric import LCP, solve
from lcpfric.backends._crash import _Block
from lcpfric.backends._scaling import _Scaled


def punch(k=100, mu=0.3, nu=0.3):
    """The rigid punch on a half-plane of studies/bench_lemke.py (n = 3k), as an LCP."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "studies"))
    from bench_lemke import punch_problem

    return punch_problem(k, mu=mu, nu=nu).lcp()


def test_update_matches_a_fresh_inverse():
    rng = np.random.default_rng(3)
    n = 60
    M = rng.standard_normal((n, n)) + n * np.eye(n)
    sc = _Scaled(np.asfortranarray(M), rng.standard_normal(n), np.ones(n), np.ones(n))
    basis = rng.random(n) < 0.5
    block = _Block.factor(sc, np.flatnonzero(basis))
    for _ in range(4):  # drop some, add some
        new = basis.copy()
        new[rng.choice(n, 5, replace=False)] ^= True
        block = block.moved(sc, new)
        assert block is not None
        S = block.S
        assert np.array_equal(np.sort(S), np.flatnonzero(new))
        ref = np.linalg.inv(-M[np.ix_(S, S)])
        assert np.max(np.abs(block.Kinv - ref)) <= 1e-12 * np.max(np.abs(ref))
        basis = new
    assert block.updates == 4


def test_update_refuses_a_singular_complement():
    M = np.eye(4)
    M[3, 3] = 0.0  # adding index 3 borders with a zero Schur complement
    sc = _Scaled(np.asfortranarray(M), np.ones(4), np.ones(4), np.ones(4))
    block = _Block.factor(sc, np.array([0, 1]))
    assert block.moved(sc, np.array([True, True, False, True])) is None


def _check(lcp, w):
    """w ≥ 0, z = M w + r ≥ 0 and w·z ≈ 0, each relative to the data's own scale."""
    M, r = np.asarray(lcp.M), np.asarray(lcp.r)
    z = M @ w + r
    zs = np.max(np.abs(M) @ np.abs(w) + np.abs(r))  # the size of z's terms
    ws = np.max(np.abs(w))
    assert ws > 0 and zs > 0
    assert np.all(w >= -1e-12 * ws)
    assert np.all(z >= -1e-9 * zs)
    assert np.max(np.abs(w * z)) <= 1e-9 * ws * zs


@pytest.mark.parametrize("factor", [1.0, 1e-8, 1e8])
@pytest.mark.parametrize("k", [100, 200])
def test_solve_from_the_updated_crash(k, factor):
    base = punch(k)
    lcp = base.with_rhs(factor * np.asarray(base.r))  # the layout kept: the node-wise crash
    # the crash start runs first at n ≥ 600 (k = 200), and at every size with the numpy loop
    s = solve(lcp, engine="numpy" if lcp.n < 600 else "auto")
    assert s.found
    assert s.extras["crash"]["updates"] > 0  # the rule was exercised
    _check(lcp, s.w)
    # and in other units of force and length (rows and columns scaled)
    dz = np.exp(np.linspace(-3, 3, lcp.n))
    dw = np.exp(np.linspace(2, -2, lcp.n))
    other = LCP(np.asarray(lcp.M) * dz[:, None] * dw[None, :], dz * np.asarray(lcp.r))
    s2 = solve(other)
    assert s2.found
    _check(other, s2.w)


def test_a_crash_that_lands_hands_on_its_lu():
    """Example 1's first LCP on the mesh refine=2: the crash lands right after factoring its
    block, so the solve forms no inverse; the solution's factor solves with the LU, forms
    the inverse when a warm start has to pivot, and keeps it its own."""
    from lcpfric.scenes.layer import layer

    prob = layer(refine=2).problem
    lcp = prob.lcp(None, 0.0)
    s = solve(lcp, engine="numpy")  # the crash first (with the compiled loop: cold first)
    assert s.found and s.extras["attempts"][-1] == dict(start="crash", mixed=True,
                                                        status="solved", pivots=0)
    assert s.extras["crash"]["updates"] == 0
    fac = s.factor
    assert fac.inverse is None and fac.pending
    _check_contact(lcp, s.w)
    # the factor's solve against the basis matrix, built here from M and the basis
    C = lcp.basis_matrix(fac.basis)
    v = np.random.default_rng(0).standard_normal((lcp.n, 2))
    x = fac.solve(v)
    # round-off: 2.7e-17 relative to |C||x| measured; 1e-12 leaves room
    assert np.max(np.abs(C @ x - v)) <= 1e-12 * np.max(np.abs(C) @ np.abs(x))
    # a warm start at another load has to pivot: the inverse is formed, and copied
    later = prob.lcp(None, 2.353)  # slip zones: another basis
    s2 = solve(later, warm_start=s, engine="numpy")
    assert s2.found and s2.extras["warm_start"] and s2.iterations > 0
    _check_contact(later, s2.w)
    assert not fac.pending
    G = fac.Kinv.copy()
    s3 = solve(later, warm_start=s, engine="numpy")
    assert s3.iterations > 0
    assert np.array_equal(fac.Kinv, G)  # the warm start pivoted on a copy, not the factor's
    # solves with the inverse now: the same answer as with the LU, to round-off
    assert np.max(np.abs(fac.solve(v) - x)) <= 1e-12 * np.max(np.abs(x))


def _check_contact(lcp, w):
    """The LCP's definition from the data (w ≥ 0 off the free rigid-body pairs' split, z ≥ 0,
    w·z = 0), relative to the sizes of z's terms and of w."""
    M, r = np.asarray(lcp.M), np.asarray(lcp.r)
    z = M @ w + r
    zs = np.abs(M) @ np.abs(w) + np.abs(r)
    ws = np.max(np.abs(w))
    assert np.all(w >= 0.0)  # Lemke's answers are clipped at 0 where not free
    assert np.all(z >= -1e-9 * zs)
    assert np.max(np.abs(w * z) / np.maximum(zs * ws, 1e-300)) <= 1e-9


def test_a_crash_that_will_not_be_used_gives_up():
    """Above the count at which its basis would be used, a crash whose best count has not
    halved in three iterations stops (fc2d 00237: its counts stay near 100 of n = 1128)."""
    import glob
    import os

    from lcpfric.backends._crash import crash
    from lcpfric.backends._scaling import pivot_systems
    from lcpfric.io import data_dir, read_siconos

    (path,) = glob.glob(os.path.join(str(data_dir()), "**", "FrictionContactProblem00237*"),
                        recursive=True)
    lcp = read_siconos(path)
    lcp = lcp.lcp() if hasattr(lcp, "lcp") else lcp
    _, system = pivot_systems(lcp, True, True)
    enough = max(8, lcp.n // 20)
    _, its_all, bad_all, _ = crash(system, lcp.layout)  # no use count: the old rule alone
    _, its, bad, _ = crash(system, lcp.layout, enough=enough)
    assert bad_all > enough and bad > enough  # unusable either way
    assert 4 <= its < its_all
    # and the solve, which then runs cold, is still right (checked from the data)
    s = solve(lcp)
    assert s.found
    _check(lcp, s.w)

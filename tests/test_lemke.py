"""The Lemke backend against independent references (enumeration, hand-solved cases)."""

import numpy as np
import pytest
from brute import all_solutions

from lcpfric import LCP, ContactProblem, Status, solve


def spd(n, rng):
    A = rng.standard_normal((n, n))
    return A @ A.T + 0.1 * np.eye(n)


@pytest.mark.parametrize("seed", range(40))
def test_positive_definite_matches_enumeration(seed):
    """A positive-definite M has exactly one solution; Lemke must find it."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 9))
    M, r = spd(n, rng), rng.standard_normal(n)
    sols = all_solutions(M, r)
    assert len(sols) == 1
    s = solve(LCP(M, r))
    assert s.found and s.status is Status.SOLVED
    # enumeration solves the same final basis by an independent dense solve: agreement to
    # a few ulps of cond(C)·‖r‖ (cond ≤ ~1e4 for these sizes) is 1e-10
    np.testing.assert_allclose(s.w, sols[0], atol=1e-10)


def friction(k, m, seed):
    rng = np.random.default_rng(seed)
    L = rng.standard_normal((2 * k, 2 * k))
    B = L @ L.T / (2 * k) + 0.1 * np.eye(2 * k)
    mu = rng.uniform(0, 1, k)
    kw = dict(B_nn=B[:k, :k], B_nt=B[:k, k:], B_tn=B[k:, :k], B_tt=B[k:, k:], mu=mu,
              beta=rng.uniform(-1, 0.3, k), F_t=rng.standard_normal(k))
    if m:
        A_n, A_t = rng.uniform(0.5, 1.5, (k, m)), 0.3 * rng.standard_normal((k, m))
        P, S = rng.uniform(0, 1, k), rng.uniform(-1, 1, k) * mu * rng.uniform(0, 1, k)
        kw.update(A_n=A_n, A_t=A_t, HF=-(A_n.T @ P + A_t.T @ S) * rng.uniform(0.5, 1.5))
    return ContactProblem(**kw)


@pytest.mark.parametrize("seed", range(60))
def test_friction_lcp_found_iff_a_solution_exists(seed):
    """On the degenerate LCPs of eq. (43) (with rigid-body rows for half the seeds), Lemke
    reports found with a passing certificate, or a ray only where enumeration proves there
    is no solution at all."""
    k = 1 + seed % 4
    m = seed % 3 if seed % 2 else 0
    lcp = friction(k, m, seed).lcp()
    s = solve(lcp)
    sols = all_solutions(lcp.M, lcp.r)
    if s.found:
        assert s.residuals.natural <= 1e-10
        assert s.basis is not None and s.basis.sum() <= lcp.n
    else:
        assert s.status is Status.RAY_TERMINATION
        assert sols == [], "a ray was reported where a solution exists"


def test_artificial_leaves_on_tie():
    """z = M w + r with M = [[2, 1], [1, −1]], r = (−2, −1) has the solution w = (1, 0),
    z = (0, 0) (check: 2·1 − 2 = 0, 1·1 − 1 = 0). After two pivots the artificial ties with
    w₁ in the ratio test; letting w₁ leave instead runs on to a false ray (found by a search
    over small integer LCPs, with the covering vector 1 in the equilibrated units the
    backend pivots in)."""
    lcp = LCP([[2.0, 1.0], [1.0, -1.0]], [-2.0, -1.0])
    s = solve(lcp, crash_start=False, ray_restarts=0)
    assert s.found and s.iterations == 2
    np.testing.assert_allclose(s.w, [1.0, 0.0], atol=1e-14)
    wrong = solve(lcp, artificial_leaves_on_tie=False, crash_start=False, ray_restarts=0)
    assert not wrong.found and wrong.status is Status.RAY_TERMINATION


@pytest.mark.parametrize("n", [3, 5, 7])
def test_murty_exponential_example(n):
    """Murty's example (1988, ch. 6; Siconos' lcp_exp_murty): M lower triangular, 1 on the
    diagonal and 2 below, r = −1. The unique solution is w = e₁ (z_i = 2·1 − 1 = 1 > 0 for
    i > 1), and Lemke's method with d = 1 (in the units of the problem as given) visits 2ⁿ
    bases on the way (our count includes the first pivot, where the artificial enters): the
    classic exponential case. With the default covering vector, 1 in the equilibrated units,
    the path is another one."""
    M = np.eye(n) + 2 * np.tril(np.ones((n, n)), -1)
    s = solve(LCP(M, -np.ones(n)), crash_start=False, covering=np.ones(n))
    assert s.found
    # the equilibration's scales are not powers of 2: one rounding of the scaled entries
    np.testing.assert_allclose(s.w, np.eye(n)[0], rtol=0, atol=4e-16)
    assert s.iterations == 2**n
    # the crash start (block pivoting from {i : r_i < 0}) leaves Lemke a few pivots at most
    fast = solve(LCP(M, -np.ones(n)))
    assert fast.found and fast.iterations <= n


def test_trivial_and_ray():
    s = solve(LCP(np.eye(3), [1.0, 0.0, 2.0]))
    assert s.found and s.iterations == 0 and not s.w.any()
    # z = −w − 1 < 0 for every w ≥ 0: infeasible, a ray
    s = solve(LCP([[-1.0]], [-1.0]))
    assert not s.found and s.status is Status.RAY_TERMINATION


def test_iteration_limit_is_reported():
    n = 6
    M = np.eye(n) + 2 * np.tril(np.ones((n, n)), -1)
    # Murty's example with the covering vector 1 in its own units needs 2ⁿ pivots
    s = solve(LCP(M, -np.ones(n)), max_iter=3, crash_start=False, covering=np.ones(n))
    assert not s.found and s.status is Status.ITERATION_LIMIT and s.iterations == 3


def test_warm_start_from_solution_and_basis():
    p = friction(30, 0, 7)
    lcp = p.lcp()
    cold = solve(lcp)
    assert cold.found and cold.iterations > 10
    again = solve(lcp, warm_start=cold)
    assert again.found and again.iterations == 0 and again.extras["reused_factor"]
    np.testing.assert_allclose(again.w, cold.w, atol=1e-12)
    # from the basis alone (a fresh factorization), on a slightly perturbed right-hand side
    # (only the gap and load rows move; the T− rows of (44) stay 0)
    r2 = lcp.r.copy()
    r2[: 2 * p.k] += 1e-3 * np.random.default_rng(0).standard_normal(2 * p.k)
    lcp2 = LCP(lcp.M, r2)
    warm = solve(lcp2, warm_start=cold.basis)
    ref = solve(lcp2)
    assert ref.found and warm.found and warm.iterations < ref.iterations
    assert not warm.extras["reused_factor"]  # M is the same but no factor was given


def test_warm_start_from_a_bad_basis_still_solves():
    p = friction(12, 1, 11)
    lcp = p.lcp()
    rng = np.random.default_rng(3)
    s = solve(lcp, warm_start=rng.random(lcp.n) < 0.5)
    ref = solve(lcp)
    assert s.found == ref.found


def test_degenerate_rigid_body_rows():
    """A block held only by friction (one rigid-body unknown along t): the q+ and q− columns
    are opposite and V± = 0 at the solution."""
    k = 3
    B = 0.5 * np.eye(2 * k) + 0.1
    p = ContactProblem(B_nn=B[:k, :k], B_nt=0 * B[:k, k:], B_tn=0 * B[k:, :k], B_tt=B[k:, k:],
                       mu=0.5, beta=[-1.0, -1.0, -1.0], A_n=np.zeros((k, 1)),
                       A_t=np.ones((k, 1)), HF=[0.3])
    s = solve(p.lcp())
    assert s.found
    f = p.forces(s)
    # equilibrium of the block: Σ S_T + HF = 0 to round-off
    assert abs(f.S_T.sum() + 0.3) < 1e-12


@pytest.mark.parametrize("s", [1e-5, 1e-3, 1e3])
@pytest.mark.parametrize("seed", [1, 3, 5, 7])
def test_physical_units(s, seed):
    """Scaling every flexibility, gap and load term by s (B ~ 1/E in physical units) scales
    the displacements by s and leaves the forces unchanged: the same contact problem. The
    rigid-body and friction-cone entries of (43) stay O(1) meanwhile, which is what defeats
    an unscaled pivoting method."""
    base = friction(8, 1 + seed % 2, seed)
    kw = {f: getattr(base, f) for f in ("B_nn", "B_nt", "B_tn", "B_tt", "beta", "F_n", "F_t")}
    scaled = ContactProblem(**{f: s * v for f, v in kw.items()}, mu=base.mu, A_n=base.A_n,
                            A_t=base.A_t, HF=base.HF)
    a, b = solve(base.lcp()), solve(scaled.lcp())
    assert a.found and b.found
    fa, fb = base.forces(a), scaled.forces(b)
    # forces are O(1) here; 1e-9 leaves room for the conditioning of the final basis
    np.testing.assert_allclose(fb.P, fa.P, atol=1e-9)
    np.testing.assert_allclose(fb.S_T, fa.S_T, atol=1e-9)


@pytest.mark.parametrize("m", [0, 1, 2])
def test_factor_solves_with_the_final_basis(m):
    """``Solution.factor.solve(v)`` is ``C⁻¹ v`` for the returned basis (checked against a
    dense solve with ``LCP.basis_matrix``), for any v, also where the pivoting ran on the
    mixed system with q free: so a stepper can take dx/dλ = C⁻¹ g from it."""
    lcp = friction(10, m, 5).lcp()
    s = solve(lcp)
    assert s.found
    C = lcp.basis_matrix(s.basis)
    rng = np.random.default_rng(0)
    for v in (lcp.r, rng.standard_normal(lcp.n)):
        x = np.linalg.solve(C, v)
        # two solves of a well-conditioned basis (cond ~1e2): agreement to ~1e-13
        np.testing.assert_allclose(s.factor.solve(v), x, atol=1e-12 * max(1, abs(x).max()))


def test_crash_update_by_table_is_the_rule():
    """The crash start's node update by table (_crash._update_fast) sends every node where
    the rule (_crash._update) does, NaN and infinite values included."""
    from lcpfric.backends import _crash
    from lcpfric.layout import Layout

    rng = np.random.default_rng(7)
    values = np.array([-1.0, -1e-13, -0.0, 0.0, 1e-13, 1.0, np.nan, -np.inf, np.inf])
    for _ in range(500):
        k = int(rng.integers(1, 10))
        lay = Layout(k, int(rng.integers(0, 3)))
        w, z = rng.choice(values, lay.n), rng.choice(values, lay.n)
        status, open_z = rng.integers(0, 4, k), rng.random(k) < 0.5
        a = _crash._update(status, open_z, w, z, lay, 1e-12)
        b = _crash._update_fast(status, open_z, w, z, lay, 1e-12)
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_kept_generators_give_the_seeds_stream():
    """The backend's generator (kept per thread and reset for each solve) draws what
    default_rng(seed) draws, in a solve within a solve too."""
    from lcpfric.backends._rng import LazyRng as _LazyRng

    for seed in (0, 5, 0):
        outer = _LazyRng(seed)
        a = outer.standard_normal(4)
        inner = _LazyRng(seed)  # the outer one is in use: a generator of its own
        b = inner.uniform(1.0, 4.0, 3)
        inner.release()
        c = outer.standard_normal(2)
        outer.release()
        ref = np.random.default_rng(seed)
        np.testing.assert_array_equal(np.concatenate([a, c]), ref.standard_normal(6))
        np.testing.assert_array_equal(b, np.random.default_rng(seed).uniform(1.0, 4.0, 3))

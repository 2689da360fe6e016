"""The certificate (lcpfric.certificate): its numbers by hand, its invariance to units, the
fast decision equal to the exact one, and the contact conditions node by node."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lcpfric import LCP, ContactProblem, solve, springs
from lcpfric.scaling import equilibrate
from lcpfric.testing import random_friction_problem


def test_measures_by_hand():
    # M = I: the equilibration is 1 everywhere and every index is its own component, so
    # the problem's scale of row i is |r_i| (σ of a one-row component) and Z_i is the
    # larger of it and the row's terms |w_i| + |r_i|
    lcp = LCP(np.eye(2), [-1.0, 2.0])
    assert lcp.residuals([1.0, 0.0]).relative == 0.0  # w = (1, 0), z = (0, 2): exact
    res = lcp.residuals([0.5, 0.0])  # z = (−0.5, 2)
    assert res.z_negative == pytest.approx(0.5 / 1.5)  # Z_0 = max(1, 0.5 + 1)
    assert res.w_negative == 0 and res.complementary == 0 and res.consistent == 0
    res = lcp.residuals([1.0, 1e-3])  # z = (0, 2 + 1e-3): w_1 = 1e-3 against z_1 > 0
    # w_1's measure: min(|w_1| / s_w (= 2), its effect |w_1| |M_11| / Z_1 = 1e-3 / 2.001)
    assert res.complementary == pytest.approx(min(1e-3 / 2.0, 1e-3 / 2.001))
    res = lcp.residuals([1.0, 0.0], [0.0, 1.0])  # a z that is not M w + r: 1 off in row 1
    assert res.consistent == pytest.approx(1.0 / 2.0)
    assert not res.passes(1e-3)


def test_no_absolute_floor():
    """−1e-11 against a problem whose whole scale is 1e-11 is a full violation."""
    res = LCP([[-1.0]], [-1e-11]).residuals([0.0])
    assert res.z_negative == 1.0 and not res.passes(0.5)


def test_equilibration_is_covariant():
    rng = np.random.default_rng(3)
    M = rng.standard_normal((12, 12)) * (rng.random((12, 12)) < 0.6)
    np.fill_diagonal(M, rng.uniform(0.5, 2, 12))
    R, C = 10.0 ** rng.uniform(-6, 6, 12), 10.0 ** rng.uniform(-6, 6, 12)
    a, b = equilibrate(M), equilibrate(R[:, None] * M * C[None, :])
    # scales change with the units (the gauge: one common factor per component), and the
    # scaled matrices agree to the fit's tolerance (1e-12 in log2, amplified by log(1e6))
    ratio_z, ratio_w = b.dz / (R * a.dz), b.dw * C / a.dw
    assert a.n_comp == 1
    assert np.ptp(np.log2(ratio_z)) < 1e-9 and np.ptp(np.log2(ratio_w)) < 1e-9
    np.testing.assert_allclose(b.scaled(R[:, None] * M * C[None, :]), a.scaled(M),
                               rtol=1e-9, atol=1e-12)
    Mt = np.abs(a.scaled(M))
    np.testing.assert_allclose(Mt.max(axis=1), 1.0, rtol=1e-12)
    assert np.all(Mt.max(axis=0) <= 1.0 + 1e-12)


def _point(lcp, rng, kind):
    """A candidate near a solution: Lemke's answer perturbed in one of several ways."""
    s = solve(lcp)
    w = s.w.copy()
    if kind == 1:
        w += 1e-7 * rng.standard_normal(w.size) * (np.abs(w).max() + 1)
    elif kind == 2:
        w[rng.integers(w.size)] = -1e-6
    elif kind == 3:
        w = np.abs(w + rng.standard_normal(w.size))
    return w


@settings(max_examples=60, deadline=None, derandomize=True)
@given(seed=st.integers(0, 10**6), kind=st.integers(0, 3),
       log_row=st.floats(-6, 6), log_col=st.floats(-6, 6), log_all=st.floats(-8, 8))
def test_certificate_is_invariant_to_units(seed, kind, log_row, log_col, log_all):
    """The four measures of a point and of its image under a change of units
    (``M' = s R M C``, ``r' = s R r``, ``w' = C⁻¹ w``) agree to round-off."""
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 6))
    prob = random_friction_problem(k, rng.uniform(0.05, 1.0, k),
                                                   m=int(rng.integers(0, 3)), seed=seed)
    lcp = LCP(prob.matrix(), prob.rhs(), layout=prob.layout.sizes_only())
    w = _point(lcp, rng, kind)
    n = lcp.n
    R = 10.0 ** (log_row * rng.uniform(-1, 1, n))
    C = 10.0 ** (log_col * rng.uniform(-1, 1, n))
    s = 10.0**log_all
    other = LCP(s * R[:, None] * lcp.M * C[None, :], s * R * lcp.r, layout=lcp.layout)
    a, b = lcp.residuals(w), other.residuals(w / C)
    for name in ("w_negative", "z_negative", "complementary", "consistent"):
        x, y = getattr(a, name), getattr(b, name)
        # the scaled data carry one rounding per entry, amplified by cancellation in rows
        # whose terms cancel to 1e-7 of their size: 1e-6 relative, 1e-15 absolute
        assert abs(x - y) <= 1e-6 * max(x, y) + 1e-15, (name, x, y)


@pytest.mark.parametrize("seed", range(40))
def test_fast_decision_equals_the_exact_one(seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 8))
    prob = random_friction_problem(k, rng.uniform(0.05, 1.0, k),
                                                   m=int(rng.integers(0, 3)), seed=seed)
    lcp = prob.lcp()
    for kind in range(4):
        w = _point(lcp, rng, kind)
        z = None if kind != 1 else lcp.M @ w + lcp.r + 1e-9 * rng.standard_normal(lcp.n)
        exact = lcp.residuals(w, z)
        for tol in (1e-14, 1e-10, 1e-6, 1e-2, exact.relative * 0.999,
                    exact.relative * 1.001):
            if tol > 0:
                assert lcp.passes(w, z, tol) == exact.passes(tol), (kind, tol)


def test_remembered_pass_is_the_decision_itself():
    # the last w that passed is not judged again at a tol at least as large; any other w,
    # a smaller tol or a given z is judged afresh, and the z handed back is a copy
    prob = random_friction_problem(4, 0.3, seed=3)
    lcp = prob.lcp()
    sol = solve(lcp)
    w = np.array(sol.w)
    ok, z = lcp.check(w, None, 1e-12)
    assert ok and np.array_equal(z, lcp.M @ w + lcp.r)
    z[:] = -1.0  # the caller's copy
    ok2, z2 = lcp.check(w, None, 1e-10)
    assert ok2 and np.array_equal(z2, lcp.M @ w + lcp.r)
    bad = w.copy()
    bad[np.argmax(z2)] = 1e-7 * np.abs(w).max()  # w > 0 against z > 0: passes at 1e-4 only
    exact = lcp.residuals(bad).relative
    assert 1e-10 < exact < 1e-4
    assert lcp.check(bad, None, 1e-4)[0]
    assert not lcp.check(bad, None, 1e-10)[0]  # below the remembered tol: judged again
    assert not lcp.check(bad, lcp.M @ bad + lcp.r, 1e-10)[0]
    assert lcp.check(bad, None, exact * 1.001)[0] and not lcp.check(bad, None, exact * 0.999)[0]
    assert lcp.with_rhs(lcp.r).check(w, None, 1e-10)[0]  # a new LCP remembers nothing


def test_contact_conditions_name_what_is_violated():
    prob = springs.two_nodes(mu=0.3)
    lcp = prob.lcp()
    s = solve(lcp)
    f = prob.forces(s)
    assert f.P.min() > 0 and s.residuals.contact.relative < 1e-14
    k = prob.k

    def point(P, S):
        """(w, z) of eq. (43) for forces (P, S) with z = M w + r (D_T− where D_T < 0)."""
        w = np.concatenate([P, S + prob.mu * P, np.zeros(k)])
        z = lcp.M @ w + lcp.r
        DTm = np.maximum(-(z[k:2 * k]), 0.0)
        w[2 * k:] = DTm
        return w, lcp.M @ w + lcp.r

    c = prob.contact_residuals(*point(f.P * [1, -1], f.S_T), lcp.r)
    # P < 0 at node 1 (and so the gap closes too there): named at node 1
    assert c.P_negative[1] > 0.1 and c.worst.endswith("at node 1")
    c = prob.contact_residuals(*point(f.P, f.S_T + [0.0, 2 * prob.mu[1] * f.P[1]]), lcp.r)
    assert c.cone[1] > 0.1 and c.worst.endswith("at node 1")
    # the force scale changes with the force unit: the same relative numbers
    other = ContactProblem(B_nn=prob.B_nn * 1e8, B_nt=prob.B_nt * 1e8,
                           B_tn=prob.B_tn * 1e8, B_tt=prob.B_tt * 1e8, mu=prob.mu,
                           beta=prob.beta, F_n=prob.F_n, F_t=prob.F_t)
    w, z = point(f.P * [1, -1], f.S_T)
    w2 = w * 1e-8
    w2[2 * k:] = w[2 * k:]  # D_T− is a displacement: unchanged
    c2 = other.contact_residuals(w2, other.lcp().M @ w2 + other.lcp().r, other.lcp().r)
    c1 = prob.contact_residuals(w, z, lcp.r)
    assert c2.relative == pytest.approx(c1.relative, rel=1e-9)


def test_components_of_small_patterns_are_csgraph_s():
    """The components of a small pattern (by the closure of its rows' graph) carry the
    labels scipy's csgraph gives its bipartite graph, and an LCP that needs only the
    components (physical units) gets those of the equilibration."""
    import scipy.sparse as sp
    import scipy.sparse.csgraph as csgraph

    from lcpfric import scaling

    rng = np.random.default_rng(11)
    for t in range(300):
        nr, nc = int(rng.integers(1, 40)), int(rng.integers(1, 40))
        P = rng.random((nr, nc)) < 10.0 ** rng.uniform(-2.5, -0.3)
        if t % 3 == 0:  # blocks
            P &= (np.arange(nr)[:, None] % 4) == (np.arange(nc)[None, :] % 4)
        graph = sp.bmat([[None, sp.csr_matrix(P, dtype=float)],
                         [sp.csr_matrix(P.T, dtype=float), None]], format="csr")
        count, label = csgraph.connected_components(graph, directed=False)
        rows, cols, n = scaling._closure_components(P)
        assert n == count and np.array_equal(rows, label[:nr]) and np.array_equal(cols, label[nr:])
        # a dense pattern's search labels the components with entries by their first row,
        # then the empty rows, then the empty columns (csgraph's labels beyond 8 of them)
        full, has = P.any(axis=1), P.any(axis=0)
        lab = label.copy()
        if np.unique(label[:nr][full]).size <= 8:
            key = np.concatenate([np.where(full, label[:nr], count + np.arange(nr)),
                                  np.where(has, label[nr:], count + nr + np.arange(nc))])
            order = {k: i for i, k in enumerate(sorted(set(key[:nr][full]) | set(key[:nr][~full])
                                                          | set(key[nr:][~has])))}
            lab = np.array([order[k] for k in key])
        rows, cols, n = scaling._closure_components(P, 8)
        assert n == count and np.array_equal(rows, lab[:nr]) and np.array_equal(cols, lab[nr:])
        M = rng.standard_normal((nr, nr)) * (rng.random((nr, nr)) < 10.0 ** rng.uniform(-2, 0))
        eq, comp = equilibrate(M), scaling.pattern_components(M)
        assert comp.n_comp == eq.n_comp and np.array_equal(comp.row_comp, eq.row_comp)
        assert np.array_equal(comp.col_comp, eq.col_comp)

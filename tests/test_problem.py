import numpy as np
import pytest

from lcpfric import ContactProblem, InputError, ModelError, solve


def random_problem(k=5, m=0, seed=0, mu=None):
    rng = np.random.default_rng(seed)
    L = rng.standard_normal((2 * k, 2 * k))
    B = L @ L.T / (2 * k) + 0.1 * np.eye(2 * k)
    kw = dict(B_nn=B[:k, :k], B_nt=B[:k, k:], B_tn=B[k:, :k], B_tt=B[k:, k:],
              mu=rng.uniform(0.1, 0.9, k) if mu is None else mu,
              beta=rng.uniform(-1, 0.2, k), F_n=rng.uniform(-0.1, 0.1, k),
              F_t=rng.standard_normal(k))
    if m:
        kw.update(A_n=rng.uniform(0.5, 1.5, (k, m)), A_t=0.3 * rng.standard_normal((k, m)),
                  HF=-rng.uniform(0.1, 0.5, m))
    return ContactProblem(**kw)


def test_matrix_is_eq_43_with_per_node_mu():
    """z = M w + r must reproduce D_n, D_T+, T−, V± computed from their definitions
    (docs/formulation.md §1–3), at random w, with μ different at every node: a row scaling
    B_nt·μ in place of the column scaling would fail this."""
    k, m = 4, 2
    p = random_problem(k, m, seed=3)
    rng = np.random.default_rng(1)
    w = rng.uniform(0, 1, 3 * k + 2 * m)
    P, Tp, DTm, qp, qm = w[:k], w[k:2 * k], w[2 * k:3 * k], w[3 * k:3 * k + m], w[3 * k + m:]
    S = Tp - p.mu * P
    q = qp - qm
    D_n = p.beta + p.F_n + p.B_nn @ P + p.B_nt @ S - p.A_n @ q
    D_T = p.F_t + p.B_tn @ P + p.B_tt @ S - p.A_t @ q
    V = p.A_n.T @ P + p.A_t.T @ S + p.HF
    expected = np.concatenate([D_n, D_T + DTm, p.mu * P - S, V, -V])
    lcp = p.lcp()
    np.testing.assert_allclose(lcp.M @ w + lcp.r, expected, rtol=0, atol=1e-12)


def test_forces_recovered_from_solution():
    p = random_problem(6, seed=2)
    sol = solve(p.lcp())
    assert sol.found
    f = p.forces(sol)
    mu = p.mu
    assert np.all(np.abs(f.S_T) <= mu * f.P + 1e-10)  # Coulomb cone
    slip = np.abs(f.D_T) > 1e-10
    closed = f.P > 1e-10
    # slipping closed nodes sit on the cone, opposite to their slip
    assert np.allclose(f.S_T[slip & closed], -mu[slip & closed] * f.P[slip & closed] *
                       np.sign(f.D_T[slip & closed]), atol=1e-10)
    assert np.all(f.P * f.D_n <= 1e-10)


def test_validation():
    base = random_problem(3).__dict__.copy()
    base = {k: v for k, v in base.items() if k in (
        "B_nn", "B_nt", "B_tn", "B_tt", "mu", "beta")}
    with pytest.raises(InputError, match="mu: friction must be ≥ 0"):
        ContactProblem(**{**base, "mu": [0.1, -0.2, 0.3]})
    with pytest.raises(InputError, match="B_tt: expected shape"):
        ContactProblem(**{**base, "B_tt": np.eye(2)})
    with pytest.raises(InputError, match="beta: non-finite"):
        ContactProblem(**{**base, "beta": [0, np.nan, 0]})
    with pytest.raises(InputError, match="empty contact set"):
        ContactProblem(B_nn=np.zeros((0, 0)), B_nt=np.zeros((0, 0)), B_tn=np.zeros((0, 0)),
                       B_tt=np.zeros((0, 0)), mu=[], beta=[])
    with pytest.raises(InputError, match="A_n, A_t"):
        ContactProblem(**base, A_n=np.ones((3, 1)))
    with pytest.raises(ModelError, match="free to fly away"):
        # the second rigid-body unknown moves no contact node
        ContactProblem(**base, A_n=np.c_[np.ones(3), np.zeros(3)],
                       A_t=np.zeros((3, 2)), HF=[0.0, 0.0])


def test_from_fc2d_layout():
    W = np.arange(16.0).reshape(4, 4)
    W = W + W.T + 20 * np.eye(4)
    q = np.array([-1.0, 0.5, 0.2, -0.3])
    p = ContactProblem.from_fc2d(W, q, [0.3, 0.4])
    assert p.k == 2
    np.testing.assert_array_equal(p.B_nt, W[0::2, 1::2])
    np.testing.assert_array_equal(p.beta, [-1.0, 0.2])
    np.testing.assert_array_equal(p.F_t, [0.5, -0.3])
    np.testing.assert_array_equal(p.mu, [0.3, 0.4])


def test_incremental_rhs_keeps_totals():
    """After a solved increment, the LCP from the new state at the same load has the
    previous answer as a solution with zero increments (nothing moves)."""
    p = random_problem(5, seed=4)
    sol = solve(p.lcp())
    state = p.advance(None, sol, 0.0)
    lcp2 = p.lcp(state, 0.0)
    w = sol.w.copy()
    w[2 * p.k:] = 0.0  # D_T− increments zero
    z = lcp2.M @ w + lcp2.r
    f = p.forces((w, z))
    np.testing.assert_allclose(f.D_n, state.gap, atol=1e-12)
    np.testing.assert_allclose(f.D_T, 0.0, atol=1e-12)


def test_flexibility_check_refuses_indefinite_and_keeps_semidefinite():
    """Every 2 × 2 principal minor of this B_tt-free B is ≥ 0, yet B is indefinite
    (eigenvalue 1 − 1.8 = −0.8): only the whole-matrix check refuses it. A singular but
    semidefinite B (a rank-one block) is accepted."""
    Bnn = np.array([[1.0, 0.9, -0.9], [0.9, 1.0, 0.9], [-0.9, 0.9, 1.0]])
    assert np.linalg.eigvalsh(Bnn).min() < -0.7
    z = np.zeros((3, 3))
    with pytest.raises(InputError, match="eigenvalue -0.8"):
        ContactProblem(B_nn=Bnn, B_nt=z, B_tn=z, B_tt=np.eye(3), mu=0.3, beta=[0, 0, 0])
    ones = np.ones((3, 3))
    ContactProblem(B_nn=ones, B_nt=z, B_tn=z, B_tt=np.eye(3), mu=0.3, beta=[0, 0, 0])

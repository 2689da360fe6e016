"""Static condensation against the full FE solve: two bodies bonded on their interface.

Bonding makes every pair's relative displacement zero, ``B Λ + F − A q = 0`` with
``Aᵀ Λ + HF = 0`` (eq. (18), (19), (25), (28)); the same two meshes glued node to node and
solved whole with scipy is the independent reference.
"""

import sys

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lcpfric.errors import InputError, MissingDependency, ModelError
from lcpfric.fem import (
    Body,
    ContactModel,
    ContactPair,
    NodalForce,
    Pressure,
    Support,
    Traction,
    block,
    graded,
    refined_line,
)

X = refined_line(-2.0, 2.0, 0.6, 0.1, 1.25)


def _bodies(upper_free: bool, kind="plane_strain"):
    lower = Body("lower", block(X, -graded(2.0, 0.1, 1.25)[::-1]), 200.0, 0.3, kind=kind,
                 supports=[Support("bottom", "xy")])
    bent = block(X, graded(1.5, 0.1, 1.3))
    if upper_free:
        rigid = ("x", "y", "rz") if kind == "plane_strain" else ("z",)
        upper = Body("upper", bent, 70.0, 0.33, kind=kind, rigid=rigid)
    else:
        upper = Body("upper", bent, 70.0, 0.33, kind=kind, supports=[Support("top", "xy")])
    return upper, lower


LOADS = [Traction("upper", "top", (0.3, -1.0)), Pressure("upper", "right", 0.5),
         Pressure("lower", "left", 0.2), NodalForce("upper", (5,), (0.05, 0.02))]


def _full_solve(model, loads):
    """Glue the meshes node to node and solve the whole assembly with its supports."""
    up, lo = model.bodies["upper"], model.bodies["lower"]
    r = model.regions[0]
    n_lo = lo.ndof
    glob = np.full(up.ndof, -1)
    glob[up.node_dofs(r.a).ravel()] = lo.node_dofs(r.b).ravel()
    rest = np.flatnonzero(glob < 0)
    glob[rest] = n_lo + np.arange(rest.size)
    n = n_lo + rest.size
    P = sp.bmat([[sp.csr_matrix((np.ones(up.ndof), (np.arange(up.ndof), glob)), (up.ndof, n))],
                 [sp.eye(n_lo, n, format="csr")]]).tocsr()
    K = P.T @ sp.block_diag([up.K, lo.K]) @ P
    f = P.T @ np.concatenate([up.load_vector(loads)[0], lo.load_vector(loads)[0]])
    fixed = np.concatenate([glob[up.supported_dofs()], lo.supported_dofs()])
    free = np.setdiff1d(np.arange(n), fixed)
    u = np.zeros(n)
    u[free] = spla.spsolve(K[free][:, free].tocsc(), f[free])
    return u[glob], u[:n_lo]


def _bonded(prob):
    """Λ and q with every relative displacement zero (β = 0 on a flat bonded interface)."""
    k2, m = 2 * prob.k, prob.m
    A = np.vstack([prob.A_n, prob.A_t])
    KKT = np.block([[prob.B, -A], [A.T, np.zeros((m, m))]])
    rhs = -np.concatenate([prob.beta + prob.F_n, prob.F_t, prob.HF])
    x = np.linalg.solve(KKT, rhs)
    return x[:k2], x[k2:]


def _factorizations():
    out = ["superlu"]
    try:
        import cvxopt.cholmod  # noqa: F401
        out.append("cholmod")
    except ImportError:
        out.append(pytest.param("cholmod", marks=pytest.mark.skip(
            reason="cvxopt (the fast extra) is not installed")))
    return out


FACTORIZATIONS = _factorizations()


@pytest.mark.parametrize("factorization", FACTORIZATIONS)
@pytest.mark.parametrize("kind", ["plane_strain", "axisymmetric"])
@pytest.mark.parametrize("upper_free", [False, True], ids=["supported", "rigid-unknowns"])
def test_bonded_matches_full_solve(upper_free, kind, factorization):
    upper, lower = _bodies(upper_free, kind)
    if kind == "axisymmetric":  # move the meshes off the axis: r ∈ [1, 5]
        upper = Body(upper.name, _shift(upper.mesh), upper.E, upper.nu, kind=kind,
                     supports=upper.supports, rigid=upper.rigid)
        lower = Body(lower.name, _shift(lower.mesh), lower.E, lower.nu, kind=kind,
                     supports=lower.supports)
    model = ContactModel([upper, lower], [ContactPair("upper", "bottom", "lower", "top")],
                         factorization=factorization)
    prob = model.problem(preload=LOADS)  # forms B: CHOLMOD's solves below factor afresh
    assert np.allclose(prob.beta, 0.0, atol=1e-15)
    Lam, q = _bonded(prob)
    u_up, u_lo = _full_solve(model, LOADS)
    for nm, ref in (("upper", u_up), ("lower", u_lo)):
        c = model.condensed[nm]
        f = model.bodies[nm].load_vector(LOADS)[0]
        qk = q[model.rigid_slices[nm]] if nm in model.rigid_slices else np.zeros(0)
        u = c.displacement(f, model.J[nm] @ Lam, qk)
        cd = model.bodies[nm].node_dofs(c.nodes).ravel()
        scale = np.abs(ref).max()
        # the condensed and full solves differ by round-off only (condition ≈ 1e4 here)
        assert np.abs(u[cd] - ref[cd]).max() < 1e-10 * scale, nm
        assert np.abs(u - ref).max() < 1e-10 * scale, nm
    # the condensed contact displacement of eq. (18) itself: u_c = B F_c + T F_ext + α_c q
    c = model.condensed["lower"]
    f = lower.load_vector(LOADS)[0]
    u_c = c.B @ (model.J["lower"] @ Lam) + c.response(f)
    assert np.abs(u_c - u_lo[lower.node_dofs(c.nodes).ravel()]).max() < 1e-10 * np.abs(u_lo).max()


@pytest.mark.parametrize("upper_free", [False, True], ids=["supported", "rigid-unknowns"])
def test_the_two_factorizations_agree(upper_free):
    if "cholmod" not in FACTORIZATIONS:
        pytest.skip("cvxopt (the fast extra) is not installed")
    upper, lower = _bodies(upper_free)
    pair = [ContactPair("upper", "bottom", "lower", "top")]
    a, b = (ContactModel([upper, lower], pair, factorization=f) for f in ("superlu", "cholmod"))
    for nm in ("upper", "lower"):
        ca, cb = a.condensed[nm], b.condensed[nm]
        f = a.bodies[nm].load_vector(LOADS)[0]
        ra, rb = ca.response(f), cb.response(f)  # CHOLMOD: from the factorization B reads
        # both factor the same SPD matrix in the same order; measured 2e-15 relative, and
        # the matrix's condition (≈ 1e4) bounds what round-off can do at 1e-12
        assert np.abs(ra - rb).max() <= 1e-12 * np.abs(ra).max(), nm
        assert np.abs(ca.B - cb.B).max() <= 1e-12 * np.abs(ca.B).max(), nm
        assert np.abs(ca.K_hat - cb.K_hat).max() <= 1e-12 * np.abs(ca.K_hat).max(), nm
        # K̂ B = I on the free components (an identity of the factor, not of the data)
        free = ca._cmask
        eye = cb.K_hat @ cb.B[np.ix_(free, free)]
        assert np.abs(eye - np.eye(free.sum())).max() < 1e-10, nm


def test_factorization_choice_errors(monkeypatch):
    upper, lower = _bodies(False)
    pair = [ContactPair("upper", "bottom", "lower", "top")]
    with pytest.raises(InputError, match="factorization: 'lu'"):
        ContactModel([upper, lower], pair, factorization="lu")
    monkeypatch.setitem(sys.modules, "cvxopt", None)  # as if it were not installed
    monkeypatch.setitem(sys.modules, "cvxopt.cholmod", None)
    with pytest.raises(MissingDependency, match=r"lcpfric\[fast\]"):
        ContactModel([upper, lower], pair, factorization="cholmod")
    auto = ContactModel([upper, lower], pair)  # falls back to SuperLU
    ref = ContactModel([upper, lower], pair, factorization="superlu")
    assert np.array_equal(auto.condensed["lower"].B, ref.condensed["lower"].B)


@pytest.mark.parametrize("factorization", FACTORIZATIONS)
def test_an_indefinite_stiffness_is_refused(factorization):
    from lcpfric.fem.condense import _factor
    K = sp.csc_matrix(np.array([[2.0, 1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 0.0, 1.0]]))
    with pytest.raises(ModelError, match="not positive definite|singular"):
        _factor(K, "bad", factorization)


def _shift(m):
    return m.translated((3.0, 0.0))


def test_flexibility_is_symmetric_positive_definite():
    upper, lower = _bodies(True)
    prob = ContactModel([upper, lower], [ContactPair("upper", "bottom", "lower", "top")]
                        ).problem()
    B = prob.B
    assert np.abs(B - B.T).max() < 1e-14 * np.abs(B).max()  # symmetrized on assembly
    assert np.linalg.eigvalsh(B).min() > 0


def test_unmatched_nodes_are_named():
    lower = Body("lower", block(X, np.linspace(-1, 0, 4)), 1.0, 0.3,
                 supports=[Support("bottom", "xy")])
    shifted = block(X + 0.013, np.linspace(0, 1, 4))
    upper = Body("upper", shifted, 1.0, 0.3, supports=[Support("top", "xy")])
    with pytest.raises(ModelError, match=r"contactor nodes \[.*\] at .* no target node"):
        ContactModel([upper, lower], [ContactPair("upper", "bottom", "lower", "top")])


def test_condensations_in_threads_match_the_serial_one():
    """CHOLMOD's options are one dict per process: threads that condense at once must each
    get the ordering they ask for (a wrong one leaves another block in B). Measured without
    the lock around them: 1 wrong B in these 600 condensations on 4 threads."""
    if "cholmod" not in FACTORIZATIONS:
        pytest.skip("cvxopt (the fast extra) is not installed")
    from concurrent.futures import ThreadPoolExecutor
    factorization = "cholmod"

    from lcpfric.fem import condense

    upper, lower = _bodies(True)
    model = ContactModel([upper, lower], [ContactPair("upper", "bottom", "lower", "top")],
                         factorization=factorization)
    nodes = {nm: c.nodes for nm, c in model.condensed.items()}
    ref = {nm: c.B for nm, c in model.condensed.items()}
    jobs = [nm for _ in range(300) for nm in ("upper", "lower")]

    def one(nm):
        c = condense(model.bodies[nm], nodes[nm], factorization=factorization)
        return nm, c.B

    with ThreadPoolExecutor(4) as ex:
        for nm, B in ex.map(one, jobs):
            # the same factorization of the same matrix: identical to round-off (1e-14
            # relative; measured 0, the same operations in the same order)
            assert np.abs(B - ref[nm]).max() <= 1e-14 * np.abs(ref[nm]).max(), nm

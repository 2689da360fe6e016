"""Static condensation against the full FE solve: two bodies bonded on their interface.

Bonding makes every pair's relative displacement zero, ``B Λ + F − A q = 0`` with
``Aᵀ Λ + HF = 0`` (eq. (18), (19), (25), (28)); the same two meshes glued node to node and
solved whole with scipy is the independent reference.
"""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lcpfric.errors import ModelError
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


@pytest.mark.parametrize("kind", ["plane_strain", "axisymmetric"])
@pytest.mark.parametrize("upper_free", [False, True], ids=["supported", "rigid-unknowns"])
def test_bonded_matches_full_solve(upper_free, kind):
    upper, lower = _bodies(upper_free, kind)
    if kind == "axisymmetric":  # move the meshes off the axis: r ∈ [1, 5]
        upper = Body(upper.name, _shift(upper.mesh), upper.E, upper.nu, kind=kind,
                     supports=upper.supports, rigid=upper.rigid)
        lower = Body(lower.name, _shift(lower.mesh), lower.E, lower.nu, kind=kind,
                     supports=lower.supports)
    model = ContactModel([upper, lower], [ContactPair("upper", "bottom", "lower", "top")])
    prob = model.problem(preload=LOADS)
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

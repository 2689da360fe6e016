"""Hertz and Cattaneo–Mindlin in plane strain, and bodies held only by contact.

Setup (both tests): an elastic cylinder of radius R pressed on an elastic block of the
**same material** (ν = 0.3), so Dundurs' β = 0 and the normal and tangential tractions are
uncoupled, which the closed forms assume. Units: E = 1 and a = 1 (the closed forms are
scale-free; this keeps the LCP's force and displacement columns of comparable size). The
cylinder is represented by a block whose lower face is the circle of radius R (the Hertz
theory sees only the gap near the contact, a/R = 0.01 here). Each body is 80a wide and
40a deep: the finite bodies differ from half-planes by influence functions that are smooth
over |x| < a, so the bias on a and p0 is O((a/L)²) ≈ 1e-3, well inside the 2 % goal.
Mesh: uniform spacing h = a/20 over |x| ≤ 1.5a (61 contact nodes), growing by 1.25 per
element away from the contact in x and in depth (≈ 2 600 Q1 elements per body).
"""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import lcpfric
from lcpfric.fem import (
    Body,
    ContactModel,
    ContactPair,
    LoadPattern,
    Pressure,
    RigidForce,
    Support,
    block,
    graded,
    refined_line,
)

E, NU, A, R = 1.0, 0.3, 1.0, 100.0
E_STAR = E / (2 * (1 - NU**2))  # two identical bodies in plane strain
P_LOAD = np.pi * E_STAR * A**2 / (4 * R)  # the load per unit length giving a = A
H = A / 20


def _meshes():
    x = refined_line(-40 * A, 40 * A, 1.5 * A, H, 1.25)
    depth = graded(40 * A, H, 1.25)
    cap = block(x, depth, bottom_profile=lambda s: R - np.sqrt(R**2 - s**2))
    base = block(x, -depth[::-1])
    zone = 1.5 * A + 1e-9

    def contact(m, face):
        f = m.boundaries[face]
        mid = m.p[0, m.facets[:, f]].mean(axis=0)
        return m.with_boundaries({"contact": f[np.abs(mid) < zone]})

    return contact(cap, "bottom"), contact(base, "top")


def hertz_model():
    """Load control by a uniform pressure on the cylinder's top; the cylinder may sink and
    tilt (rigid unknowns y, rz about the top centre; its top is held in x)."""
    cap_mesh, base_mesh = _meshes()
    top = cap_mesh.p[1].max()
    cap = Body("cap", cap_mesh, E, NU, supports=[Support("top", "x")], rigid=("y", "rz"),
               rigid_center=(0.0, top))
    base = Body("base", base_mesh, E, NU, supports=[Support("bottom", "xy")])
    model = ContactModel([cap, base], [ContactPair("cap", "contact", "base", "contact", 0.0)])
    width = np.ptp(cap_mesh.p[0])
    return model, [Pressure("cap", "top", P_LOAD / width)]


def cattaneo_model(mu):
    """The cylinder's top is clamped to a rigid platen (rigid unknowns x, y) loaded by the
    normal force P (the preload) and the tangential force λ (the scaled pattern)."""
    cap_mesh, base_mesh = _meshes()
    cap = Body("cap", cap_mesh, E, NU, supports=[Support("top", "xy")], rigid=("x", "y"))
    base = Body("base", base_mesh, E, NU, supports=[Support("bottom", "xy")])
    model = ContactModel([cap, base], [ContactPair("cap", "contact", "base", "contact", mu)])
    return model.build(preload=[RigidForce("cap", "y", -P_LOAD)],
                       scaled=LoadPattern([RigidForce("cap", "x", 1.0)], name="Q"),
                       name="cattaneo")


@pytest.fixture(scope="module")
def hertz():
    model, loads = hertz_model()
    built = model.build(preload=loads, name="hertz")
    sol = lcpfric.solve(built.problem.lcp(), backend="lemke")
    return model, loads, built, sol


def _edge(x, y):
    """Where ``y² `` (linear in x near a square-root edge) extrapolates to zero, from the last
    two points with y > 0 on the side x > 0."""
    i = np.flatnonzero((x > 0) & (y > 0))
    i = i[np.argsort(x[i])][-2:]
    (x1, x2), (v1, v2) = x[i], y[i] ** 2
    return x2 - v2 * (x2 - x1) / (v2 - v1)


def test_hertz_half_width_and_peak_pressure(hertz):
    model, _, built, sol = hertz
    prob = built.problem
    r = model.regions[0]
    # pairing geometry: normal into the block, tangent +x, gap = the circle's height
    assert np.allclose(r.n, [0.0, -1.0], atol=1e-12) and np.allclose(r.t, [1.0, 0.0])
    assert np.allclose(r.beta, R - np.sqrt(R**2 - r.x[:, 0] ** 2), rtol=0, atol=1e-14 * A)
    assert sol.found
    st = prob.advance(None, sol, 0.0)
    tr = built.recover(st).regions[0]
    x = tr.x[:, 0]
    a = 0.5 * (_edge(x, tr.pressure) + _edge(-x, tr.pressure))
    p0_exact = 2 * P_LOAD / (np.pi * A)
    p0 = tr.pressure[np.argmin(np.abs(x))]
    print(f"Hertz: a = {a:.5f} (closed form {A}), p0 = {p0:.5g} ({p0_exact:.5g}), "
          f"{np.count_nonzero(tr.P > 0)} nodes in contact")
    # the goal: both within 2 % of the closed form on this mesh
    assert abs(a / A - 1) < 0.02
    assert abs(p0 / p0_exact - 1) < 0.02
    # total force: the pressure on the top is carried by the contact (equilibrium, round-off)
    assert abs(tr.P.sum() - P_LOAD) < 1e-9 * P_LOAD
    # the pressure distribution itself, inside the contact away from its edge (lumped
    # nodal tractions are second-order where the pressure is smooth)
    inner = np.abs(x) < 0.8 * A
    p_exact = p0_exact * np.sqrt(1 - (x[inner] / A) ** 2)
    assert np.abs(tr.pressure[inner] - p_exact).max() < 0.02 * p0_exact


def test_frictionless_matches_full_fe_on_the_contact_set(hertz):
    """μ = 0: with the LCP's contact set enforced as equalities on the *unreduced* two-body
    stiffness (Lagrange multipliers = P), the full FE solve must give the same forces."""
    model, loads, built, sol = hertz
    P = built.problem.forces(sol).P
    r = model.regions[0]
    act = np.flatnonzero(P > 1e-9 * P.max())
    cap, base = model.bodies["cap"], model.bodies["base"]
    n1 = cap.ndof
    K = sp.block_diag([cap.K, base.K]).tocsr()
    f = np.concatenate([cap.load_vector(loads)[0], base.load_vector(loads)[0]])
    rows, cols, vals = [], [], []
    for j, i in enumerate(act):  # G u = n·(u_b − u_a) = −β on the active pairs
        da, db = cap.node_dofs([r.a[i]])[0], n1 + base.node_dofs([r.b[i]])[0]
        rows += [j] * 4
        cols += [*da, *db]
        vals += [*(-r.n[i]), *r.n[i]]
    G = sp.csr_matrix((vals, (rows, cols)), (act.size, K.shape[0]))
    fixed = np.concatenate([cap.supported_dofs(), n1 + base.supported_dofs()])
    keep = np.setdiff1d(np.arange(K.shape[0]), fixed)
    Kf, Gf = K[keep][:, keep], G[:, keep]
    s = Kf.diagonal().mean()  # scale the constraint rows like the stiffness (conditioning)
    KKT = sp.bmat([[Kf, -s * Gf.T], [s * Gf, None]]).tocsc()
    x = spla.spsolve(KKT, np.concatenate([f[keep], -s * r.beta[act]]))
    P_full = s * x[keep.size:]
    # two exact solves of the same linear system: round-off only
    assert np.abs(P_full - P[act]).max() < 1e-8 * P.max()
    u = np.zeros(K.shape[0])
    u[keep] = x[:keep.size]
    gap = np.array([r.n[i] @ (u[n1 + base.node_dofs([r.b[i]])[0]] - u[cap.node_dofs([r.a[i]])[0]])
                    for i in range(r.a.size)]) + r.beta
    # ... and the open pairs stay open in the full solve (the contact set is consistent)
    assert gap.min() > -1e-10 * A


def test_cattaneo_mindlin_stick_zone():
    mu = 0.3
    built = cattaneo_model(mu)
    prob = built.problem
    sol0 = lcpfric.solve(prob.lcp(), backend="lemke")
    assert sol0.found
    st0 = prob.advance(None, sol0, 0.0)
    Q = 0.5 * mu * P_LOAD
    sol = lcpfric.solve(prob.lcp(st0, Q), backend="lemke")  # one incremental LCP
    assert sol.found
    st = prob.advance(st0, sol, Q)
    tr = built.recover(st).regions[0]
    x = tr.x[:, 0]
    c_exact = A * np.sqrt(1 - Q / (mu * P_LOAD))
    # stick/slip margin μp − |q| ∝ √(c − |x|) near the stick edge: extrapolate its square
    margin = np.where(tr.P > 0, mu * tr.pressure - np.abs(tr.shear), 0.0)
    margin[margin < 1e-9 * mu * tr.pressure.max()] = 0.0  # slipping nodes: |S_T| = μP
    c = 0.5 * (_edge(x, margin) + _edge(-x, margin))
    print(f"Cattaneo-Mindlin: c = {c:.5f} (closed form {c_exact:.5f}), "
          f"{np.count_nonzero(margin > 0)} stick nodes")
    assert abs(c / c_exact - 1) < 0.03  # the goal
    # the tangential force is carried by the contact: body 1 pushed +x, friction on it −x
    assert abs(tr.S_T.sum() + Q) < 1e-9 * Q
    p0 = 2 * P_LOAD / (np.pi * A)
    q_exact = mu * p0 * np.sqrt(np.clip(1 - (x / A) ** 2, 0, None))
    q_exact -= np.where(np.abs(x) < c_exact,
                        mu * p0 * c_exact / A * np.sqrt(np.clip(1 - (x / c_exact) ** 2, 0, None)),
                        0.0)
    err = np.abs(-tr.shear - q_exact)
    inner = np.abs(x) < 0.9 * A
    print(f"  shear traction: max error {err[inner].max() / (mu * p0):.3%} of μp0 on |x|<0.9a")
    # lumped nodal tractions: within 5 % of μp0 except at the edges c and a, where the
    # closed form has infinite slope and a node-to-node mesh smears it over one element
    assert np.median(err[inner]) < 0.02 * mu * p0
    assert err[inner].max() < 0.08 * mu * p0


def test_body_held_by_contact_is_in_equilibrium():
    mu = 0.3
    built = cattaneo_model(mu)
    prob, model = built.problem, built.model
    st0 = prob.advance(None, lcpfric.solve(prob.lcp(), backend="lemke"), 0.0)
    Q = 0.8 * mu * P_LOAD
    sol = lcpfric.solve(prob.lcp(st0, Q), backend="lemke")
    assert sol.found
    f = prob.forces(sol)
    V = prob.A_n.T @ f.P + prob.A_t.T @ f.S_T + prob.HF + Q * prob.dHF  # eq. (35)-(36)
    assert np.abs(V).max() < 1e-10 * P_LOAD  # round-off of the LCP solve
    r = model.regions[0]
    force = (-f.P[:, None] * r.n + f.S_T[:, None] * r.t).sum(axis=0)  # on the cylinder
    assert np.allclose(force + [Q, -P_LOAD], 0.0, atol=1e-10 * P_LOAD)


def test_load_beyond_friction_capacity_is_reported():
    mu = 0.3
    prob = cattaneo_model(mu).problem
    st0 = prob.advance(None, lcpfric.solve(prob.lcp(), backend="lemke"), 0.0)
    sol = lcpfric.solve(prob.lcp(st0, 1.05 * mu * P_LOAD), backend="lemke")
    # no equilibrium exists (|Q| > μP): the solve must say so, not return forces
    assert not sol.found
    assert sol.status is lcpfric.Status.RAY_TERMINATION


@pytest.mark.parametrize("E_cap, coupled", [(E, False), (1000 * E, True)],
                         ids=["same-material", "rigid-cylinder"])
def test_normal_load_couples_only_dissimilar_materials(E_cap, coupled):
    """Under the normal load alone, shear appears only where Dundurs' β ≠ 0: a (nearly)
    rigid cylinder on a ν = 0.3 block has β = (1 − 2ν)/(2(1 − ν)) ≈ 0.29 and develops
    frictional shear, with slip at the contact edges; the same material does not."""
    mu = 0.3
    cap_mesh, base_mesh = _meshes()
    cap = Body("cap", cap_mesh, E_cap, NU, supports=[Support("top", "xy")], rigid=("x", "y"))
    base = Body("base", base_mesh, E, NU, supports=[Support("bottom", "xy")])
    model = ContactModel([cap, base], [ContactPair("cap", "contact", "base", "contact", mu)])
    prob = model.problem(preload=[RigidForce("cap", "y", -P_LOAD)])
    sol = lcpfric.solve(prob.lcp(), backend="lemke")
    assert sol.found
    f = prob.forces(sol)
    ratio = np.abs(f.S_T).max() / (mu * f.P.max())
    slipping = np.count_nonzero((f.P > 0) & np.isclose(np.abs(f.S_T), mu * f.P, rtol=1e-9))
    if coupled:
        assert ratio > 0.5 and slipping > 0  # measured: 0.90 of μ·max P, 20 nodes slipping
    else:
        # measured 0.015: what remains comes from the two bodies not being exact mirror
        # images (curved face, platen); far below any slip
        assert ratio < 0.05 and slipping == 0

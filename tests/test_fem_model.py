"""Several bodies and regions, load patterns, field recovery and VTU export."""

import dataclasses

import meshio
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import lcpfric
from lcpfric.errors import InputError
from lcpfric.fem import (
    Body,
    ContactModel,
    ContactPair,
    LoadPattern,
    NodalForce,
    Pressure,
    RigidForce,
    Support,
    Traction,
    block,
    graded,
)

R = np.concatenate([np.linspace(1.0, 1.6, 7), 1.6 + graded(1.4, 0.12, 1.3)[1:]])


def stack():
    """Three axisymmetric rings stacked on the axis z (a seat, a cotter and a retainer, as in
    the paper's Example 2): the seat is held at its base, the other two only by contact, each
    with its axial rigid-body unknown."""
    seat = Body("seat", block(R, np.linspace(-1.0, 0.0, 6)), 1.0, 0.3, kind="axisymmetric",
                supports=[Support("bottom", "z")])
    cotter = Body("cotter", block(R, np.linspace(0.0, 0.6, 5)), 2.0, 0.25,
                  kind="axisymmetric", rigid=("z",))
    retainer = Body("retainer", block(R, np.linspace(0.6, 1.5, 6)), 0.7, 0.33,
                    kind="axisymmetric", rigid=("z",))
    pairs = [ContactPair("cotter", "bottom", "seat", "top", 0.3, name="1"),
             ContactPair("retainer", "bottom", "cotter", "top", 0.2, name="2")]
    return ContactModel([seat, cotter, retainer], pairs)


LOADS = [Pressure("retainer", "top", 0.05), Traction("retainer", "right", (0.01, -0.02)),
         Pressure("cotter", "right", 0.03), NodalForce("seat", (3,), (0.0, 0.1))]


def _glued(model, loads):
    """All bodies glued node to node on every region (targets numbered first) and solved."""
    names = list(model.bodies)
    glob, n = {}, 0
    for nm in names:
        b = model.bodies[nm]
        g = np.full(b.ndof, -1)
        for r in model.regions:
            if r.pair.contactor == nm:
                g[b.node_dofs(r.a).ravel()] = glob[r.pair.target][
                    model.bodies[r.pair.target].node_dofs(r.b).ravel()]
        rest = np.flatnonzero(g < 0)
        g[rest] = n + np.arange(rest.size)
        n += rest.size
        glob[nm] = g
    K, f, fixed = sp.csr_matrix((n, n)), np.zeros(n), []
    for nm in names:
        b, g = model.bodies[nm], glob[nm]
        P = sp.csr_matrix((np.ones(b.ndof), (np.arange(b.ndof), g)), (b.ndof, n))
        K = K + P.T @ b.K @ P
        np.add.at(f, g, b.load_vector(loads)[0])
        fixed += list(g[b.supported_dofs()])
    free = np.setdiff1d(np.arange(n), fixed)
    u = np.zeros(n)
    u[free] = spla.spsolve(K[free][:, free].tocsc(), f[free])
    return {nm: u[glob[nm]] for nm in names}


def test_three_bodies_two_regions_bonded_match_full_solve():
    model = stack()
    prob = model.problem(preload=LOADS)
    assert (prob.k, prob.m) == (R.size * 2, 2)
    A = np.vstack([prob.A_n, prob.A_t])
    KKT = np.block([[prob.B, -A], [A.T, np.zeros((2, 2))]])
    x = np.linalg.solve(KKT, -np.concatenate([prob.beta + prob.F_n, prob.F_t, prob.HF]))
    Lam, q = x[:2 * prob.k], x[2 * prob.k:]
    ref = _glued(model, LOADS)
    for nm, c in model.condensed.items():
        f = model.bodies[nm].load_vector(LOADS)[0]
        sl = model.rigid_slices.get(nm)
        u = c.displacement(f, model.J[nm] @ Lam, q[sl] if sl else np.zeros(0))
        # condensed and glued solves of the same linear system: round-off only
        assert np.abs(u - ref[nm]).max() < 1e-10 * np.abs(ref[nm]).max(), nm
    # the axial rigid unknowns are the axial displacements of the constrained nodes
    for nm in ("cotter", "retainer"):
        d = model.condensed[nm].constrained
        assert np.allclose(ref[nm][d], q[model.rigid_slices[nm]], rtol=1e-10)


def test_scaled_patterns_combine_linearly():
    model = stack()
    p1 = LoadPattern([RigidForce("retainer", "z", -1e-3)], scale=2.0, name="d")
    p2 = LoadPattern([Pressure("cotter", "right", 0.01), NodalForce("seat", (2,), (0, 1e-3))],
                     scale=-0.5, name="e")
    built = model.build(preload=LOADS, scaled=[p1, p2])
    prob = built.problem
    alone = {p.name: model.problem(preload=dataclasses.replace(p, scale=1.0)) for p in (p1, p2)}
    for fld, pf in (("dF_n", "F_n"), ("dF_t", "F_t"), ("dHF", "HF")):
        want = 2.0 * getattr(alone["d"], pf) - 0.5 * getattr(alone["e"], pf)
        assert np.allclose(getattr(prob, fld), want, rtol=1e-12, atol=1e-18), fld
        own = getattr(built.loading.terms["e"], pf)  # the pattern's own terms, at scale 1
        assert np.allclose(own, getattr(alone["e"], pf), rtol=1e-12)
    # r(λ) = r₀ + λ g exactly: the same as a preload that includes λ times the patterns
    lam = 0.7
    direct = model.problem(preload=[LoadPattern(LOADS), dataclasses.replace(p1, scale=2 * lam),
                                    dataclasses.replace(p2, scale=-0.5 * lam)])
    assert np.allclose(prob.rhs(None, lam), direct.rhs(None, 0.0), rtol=1e-12, atol=1e-18)
    with pytest.raises(InputError, match="unknown bodies"):
        model.problem(preload=[Pressure("valve", "top", 1.0)])


def test_tributary_measure():
    model = stack()
    r = model.regions[0]
    ring = np.pi * (R[-1] ** 2 - R[0] ** 2)  # ∫ 2πr dr over the contact face
    assert np.isclose(r.measure.sum(), ring, rtol=1e-12)


def test_recovered_fields_and_vtu(tmp_path):
    model = stack()
    built = model.build(preload=LOADS, scaled=LoadPattern([RigidForce("retainer", "z", -0.01)]))
    prob = built.problem
    sol = lcpfric.solve(prob.lcp(None, 1.0), backend="lemke")
    assert sol.found
    st = prob.advance(None, sol, 1.0)
    fields = built.recover(st)
    f = prob.forces(sol)
    n1 = model.regions[0].a.size
    assert np.count_nonzero(f.P[:n1] > 0) > 3 and np.count_nonzero(f.P[n1:] > 0) > 3
    s = 0
    for reg in model.regions:  # the recovered displacements reproduce the LCP's gaps D_n
        ua = fields.bodies[reg.pair.contactor].u[reg.a]
        ub = fields.bodies[reg.pair.target].u[reg.b]
        gap = reg.beta + np.einsum("ij,ij->i", reg.n, ub - ua)
        slip = np.einsum("ij,ij->i", reg.t, ua - ub)
        sl = slice(s, s + reg.a.size)
        scale = np.abs(ua).max()
        assert np.allclose(gap, f.D_n[sl], atol=1e-9 * scale)
        assert np.allclose(slip, f.D_T[sl], atol=1e-9 * scale)  # from zero: D_T is the total
        s += reg.a.size
    assert {"xx", "yy", "xy", "tt"} <= set(fields.bodies["seat"].stress)
    files = built.export_vtu(fields, str(tmp_path / "stack"))
    back = meshio.read(files[1])
    assert np.allclose(back.point_data["u"][:, :2], fields.bodies["cotter"].u)
    assert back.cells_dict["quad"].shape == (model.bodies["cotter"].mesh.t.shape[1], 4)


def test_uniform_pressure_through_an_axisymmetric_contact_is_recovered_exactly():
    """Two rings of the same material (off the axis, radial faces free) pressed by a
    uniform pressure p: the exact solution is uniform, σ_zz = −p and σ_rr = σ_θθ = σ_rz = 0,
    with u_r = ν p r / E and u_z = −p z / E, which Q1 reproduces exactly. So the contact
    forces are the consistent nodal forces of the traction p, and each node's traction
    ``P / measure`` is p to round-off (measure = ∫ 2πr φ ds; the ring area of the half
    facets beside each node would be off by O(h/r))."""
    p, E, nu = 0.2, 3.0, 0.3
    r = 1.0 + graded(1.0, 0.05, 1.3)
    lower = Body("lower", block(r, np.linspace(-1.0, 0.0, 5)), E, nu, kind="axisymmetric",
                 supports=[Support("bottom", "z")])
    upper = Body("upper", block(r, np.linspace(0.0, 0.5, 4)), E, nu, kind="axisymmetric",
                 rigid=("z",))
    model = ContactModel([upper, lower], [ContactPair("upper", "bottom", "lower", "top")])
    built = model.build(preload=[Pressure("upper", "top", p)])
    prob = built.problem
    sol = lcpfric.solve(prob.lcp(), backend="lemke")
    assert sol.found
    state = prob.advance(None, sol, 0.0)
    fields = built.recover(state)
    tr = fields.regions[0]
    assert np.allclose(tr.pressure, p, rtol=1e-10, atol=0)
    assert np.allclose(tr.shear, 0.0, rtol=0, atol=1e-10 * p)
    cons = built.recover(state, recovery="consistent").regions[0]
    assert cons.recovery == "consistent"
    assert np.allclose(cons.pressure, p, rtol=1e-10, atol=0)
    assert np.allclose(cons.shear, 0.0, rtol=0, atol=1e-10 * p)
    # the ring areas of the half facets beside each node miss p by up to 0.5 % here
    L, ri, ro = np.diff(r), r[:-1], r[1:]
    half = np.zeros(r.size)
    half[:-1] += np.pi * L * (3 * ri + ro) / 4
    half[1:] += np.pi * L * (3 * ro + ri) / 4
    assert np.allclose(np.sort(tr.x[:, 0]), r, rtol=1e-14)
    ratio = tr.P[np.argsort(tr.x[:, 0])] / half / p
    assert 5e-3 < np.abs(ratio - 1).max() < 6e-3
    for nm in ("upper", "lower"):
        s, u = fields.bodies[nm].stress, fields.bodies[nm].u
        assert np.allclose(s["yy"], -p, rtol=1e-10, atol=0), nm
        for c in ("xx", "xy", "tt"):
            assert np.abs(s[c]).max() < 1e-10 * p, (nm, c)
        x = model.bodies[nm].mesh.p
        assert np.allclose(u[:, 0], nu * p * x[0] / E, rtol=1e-9, atol=0), nm
    # u_z up to the rigid offset of the lower body's support at z = −1
    z = model.bodies["lower"].mesh.p[1]
    assert np.allclose(fields.bodies["lower"].u[:, 1], -p * (z + 1) / E, rtol=0,
                       atol=1e-10 * p / E)


def _graded_pair(kind="plane_strain"):
    """Two blocks on a contact face graded from 0.05 to about 0.4 (growth 1.3)."""
    x = 1.0 + graded(3.0, 0.05, 1.3)
    rigid = ("z",) if kind == "axisymmetric" else ("x", "y", "rz")
    upper = Body("upper", block(x, np.linspace(0.0, 0.5, 3)), 1.0, 0.3, kind=kind,
                 rigid=rigid)
    lower = Body("lower", block(x, np.linspace(-1.0, 0.0, 3)), 1.0, 0.3, kind=kind,
                 supports=[Support("bottom", "xy" if kind == "plane_strain" else "rz")])
    return ContactModel([upper, lower], [ContactPair("upper", "bottom", "lower", "top")])


def test_uniform_pressure_on_a_graded_plane_strain_face_comes_back_uniform():
    """Both blocks held in x on their sides and the lower one fixed at its bottom: under a
    uniform pressure p on top the exact state is σ_yy = −p, u_x = 0, which Q1 reproduces, so
    the contact forces are the nodal forces of a uniform p on the graded face. Each
    recovery must give p at every node to round-off (1e-10: the condensation's solves)."""
    p = 0.7
    x = 1.0 + graded(3.0, 0.05, 1.3)
    sides = [Support("left", "x"), Support("right", "x")]
    upper = Body("upper", block(x, np.linspace(0.0, 0.5, 3)), 1.0, 0.3, supports=sides,
                 rigid=("y",))
    lower = Body("lower", block(x, np.linspace(-1.0, 0.0, 3)), 1.0, 0.3,
                 supports=[Support("bottom", "xy"), *sides])
    model = ContactModel([upper, lower], [ContactPair("upper", "bottom", "lower", "top")])
    built = model.build(preload=[Pressure("upper", "top", p)])
    sol = lcpfric.solve(built.problem.lcp(), backend="lemke")
    assert sol.found
    state = built.problem.advance(None, sol, 0.0)
    spacing = np.diff(np.sort(model.regions[0].x[:, 0]))
    assert spacing.max() / spacing.min() > 5  # the face is graded
    for how in ("lumped", "consistent"):
        tr = built.recover(state, recovery=how).regions[0]
        assert np.allclose(tr.pressure, p, rtol=1e-10, atol=0), how
        assert np.abs(tr.shear).max() < 1e-10 * p, how


@pytest.mark.parametrize("kind", ["plane_strain", "axisymmetric"])
def test_consistent_recovery_is_exact_for_a_linear_traction(kind):
    """Nodal forces of a traction linear along the face (``f = M t``, M the face's mass
    matrix ∫ φ_i φ_j dΓ, here checked against the load the library's own Traction assembles)
    come back as t by the consistent recovery, and the lumped one is off by O(h) where the
    spacing changes (measured: a few per cent of the slope times the spacing)."""
    from lcpfric.fem import tractions

    model = _graded_pair(kind)
    reg = model.regions[0]
    s = reg.x[:, 0]
    t = 2.0 + 0.5 * s
    f = reg.mass @ t
    # the same forces from a hand-written assembly: ∫ t φ_i w ds per facet, two-point Gauss
    o = np.argsort(s)
    xs = s[o]
    ref = np.zeros(xs.size)
    for e in range(xs.size - 1):
        h = xs[e + 1] - xs[e]
        for g in (0.5 - 0.5 / np.sqrt(3), 0.5 + 0.5 / np.sqrt(3)):
            xg = xs[e] + g * h
            w = 2 * np.pi * xg if kind == "axisymmetric" else 1.0
            tg = 2.0 + 0.5 * xg
            ref[e] += 0.5 * h * tg * (1 - g) * w
            ref[e + 1] += 0.5 * h * tg * g * w
    assert np.allclose(f[o], ref, rtol=1e-12, atol=0)
    (cons,) = tractions(reg, f, recovery="consistent")
    assert np.allclose(cons, t, rtol=1e-12, atol=0)
    (lump,) = tractions(reg, f, recovery="lumped")
    h = np.diff(xs)
    inner = np.abs(lump[o] - t[o])[1:-1]
    assert inner.max() > 1e-4 * t.max()  # not exact where the spacing grows
    assert inner.max() < 0.5 * 0.5 * h.max()  # but within half a slope × spacing
    with pytest.raises(InputError, match="recovery"):
        tractions(reg, f, recovery="smooth")

"""Bodies alone: patch tests for both kinematics, Lamé's thick cylinder, restraint errors."""

import numpy as np
import pytest

from lcpfric.errors import InputError, ModelError
from lcpfric.fem import (
    Axisymmetric,
    Body,
    PlaneStrain,
    Pressure,
    Support,
    Traction,
    block,
    condense,
    graded,
)
from lcpfric.fem.fields import element_stress

E, NU = 210.0, 0.3


def _distorted(x, y, seed=0, amount=0.25):
    """A tensor block whose interior nodes are moved at random (boundary kept straight)."""
    m = block(x, y)
    h = min(np.diff(x).min(), np.diff(y).min())
    inner = np.setdiff1d(np.arange(m.p.shape[1]), m.boundary_nodes())
    move = np.zeros_like(m.p)
    move[:, inner] = amount * h * np.random.default_rng(seed).uniform(-1, 1, (2, inner.size))
    return m.morphed(lambda p: p[0] + move[0], lambda p: p[1] + move[1])


def _solve(body, loads):
    """The body's own restrained solve (no contact nodes condensed)."""
    f, _ = body.load_vector(loads)
    u = condense(body, []).displacement(f, np.zeros(0), np.zeros(len(body.rigid)))
    return u, u[body.dofs]


def test_patch_plane_strain():
    sxx, syy, sxy = 3.0, -1.0, 0.7
    m = _distorted(np.linspace(0, 2, 6), np.linspace(0, 1, 5))
    x0, x1 = m.p[0].min(), m.p[0].max()
    c0 = int(np.flatnonzero((m.p[0] == x0) & (m.p[1] == 0))[0])
    c1 = int(np.flatnonzero((m.p[0] == x1) & (m.p[1] == 0))[0])
    body = Body("patch", m, E, NU, supports=[Support((c0,), "xy"), Support((c1,), "y")])
    loads = [Traction("patch", "right", (sxx, sxy)), Traction("patch", "left", (-sxx, -sxy)),
             Traction("patch", "top", (sxy, syy)), Traction("patch", "bottom", (-sxy, -syy))]
    u, U = _solve(body, loads)
    exx = ((1 - NU**2) * sxx - NU * (1 + NU) * syy) / E
    eyy = ((1 - NU**2) * syy - NU * (1 + NU) * sxx) / E
    exy = (1 + NU) * sxy / E
    dx, dy = m.p[0] - x0, m.p[1]
    exact = np.column_stack([exx * dx + 2 * exy * dy, eyy * dy])  # ω = −ε_xy keeps u_y(c1) = 0
    # a patch test is exact: only round-off of a well-conditioned solve remains
    assert np.abs(U - exact).max() < 1e-12 * np.abs(exact).max() * 1e3
    s = element_stress(body, u)
    for c, v in (("xx", sxx), ("yy", syy), ("xy", sxy), ("zz", NU * (sxx + syy))):
        assert np.allclose(s[c], v, rtol=0, atol=1e-10 * abs(sxx)), c


def test_patch_axisymmetric():
    s, t = 2.0, -1.5  # σ_rr = σ_θθ = s, σ_zz = t is in equilibrium for any r
    m = _distorted(np.linspace(1, 2, 6), np.linspace(0, 1, 5), seed=1)
    c0 = int(np.flatnonzero((m.p[0] == 1) & (m.p[1] == 0))[0])
    body = Body("ring", m, E, NU, kind="axisymmetric", supports=[Support((c0,), "z")])
    loads = [Traction("ring", "right", (s, 0.0)), Traction("ring", "left", (-s, 0.0)),
             Traction("ring", "top", (0.0, t)), Traction("ring", "bottom", (0.0, -t))]
    u, U = _solve(body, loads)
    err = (s - NU * (s + t)) / E
    ezz = (t - 2 * NU * s) / E
    exact = np.column_stack([err * m.p[0], ezz * m.p[1]])
    assert np.abs(U - exact).max() < 1e-9 * np.abs(exact).max()  # exact up to round-off
    st = element_stress(body, u)
    for c, v in (("xx", s), ("tt", s), ("yy", t), ("xy", 0.0)):
        assert np.allclose(st[c], v, rtol=0, atol=1e-9 * abs(s)), c


def test_patch_axisymmetric_on_the_axis():
    """A solid cylinder (nodes on r = 0, where u_r is fixed automatically) in uniaxial
    compression: u_r = ν p r / E, u_z = −p z / E exactly."""
    p = 0.4
    m = _distorted(np.linspace(0, 1, 5), np.linspace(0, 2, 6), seed=2)
    c0 = int(np.flatnonzero((m.p[0] == 0) & (m.p[1] == 0))[0])
    body = Body("rod", m, E, NU, kind="axisymmetric", supports=[Support((c0,), "z")])
    assert set(body.node_dofs(np.flatnonzero(m.p[0] == 0))[:, 0]) <= set(body.supported_dofs())
    _, U = _solve(body, [Pressure("rod", "top", p), Pressure("rod", "bottom", p)])
    exact = np.column_stack([NU * p * m.p[0] / E, -p * m.p[1] / E])
    assert np.abs(U - exact).max() < 1e-9 * np.abs(exact).max()  # exact up to round-off


def _lame_error(n):
    a, b, p = 1.0, 2.0, 10.0
    r = 1.0 + graded(1.0, 1.0 / n, 1.0) ** 1.5  # finer toward the bore, where u varies most
    m = block(r, np.linspace(0.0, 0.2, 3))
    body = Body("tube", m, E, NU, kind="axisymmetric",
                supports=[Support("top", "z"), Support("bottom", "z")])  # plane strain in z
    u, U = _solve(body, [Pressure("tube", "left", p)])
    rr = m.p[0]
    k = p * a**2 / (b**2 - a**2)
    exact = (1 + NU) * k / E * ((1 - 2 * NU) * rr + b**2 / rr)
    s = element_stress(body, u)
    rc = m.p[0, m.t].mean(axis=0)
    hoop = k * (1 + b**2 / rc**2)
    return np.abs(U[:, 0] - exact).max() / exact.max(), np.abs(s["tt"] - hoop).max() / hoop.max()


def test_thick_cylinder_lame():
    e1, s1 = _lame_error(16)
    e2, s2 = _lame_error(32)
    print(f"Lamé: u error {e1:.2e} → {e2:.2e}, hoop error {s1:.2e} → {s2:.2e}")
    # Q1 displacements converge as h²: halving h must divide the nodal error by ≈ 4
    assert 3.0 < e1 / e2 < 5.0
    # the O(h²) constant: measured 1.3e-4 with 32 elements through the wall; 3e-4 leaves
    # room for platform round-off but fails on any first-order (e.g. hoop-term) error
    assert e2 < 3e-4
    # element-average hoop stress vs the closed form at the element centroid: measured
    # 1.5e-4, O(h²) as well (averaging over an element is second-order at its centroid)
    assert s2 < 4e-4 and s1 / s2 > 3.0


def _lame_plane_error(n):
    """The same cylinder in plane strain: a quarter of the annulus (a polar grid mapped to
    x, y; symmetry rollers on x = 0 and y = 0), n elements through the wall and 2n round
    the quarter."""
    a, b, p = 1.0, 2.0, 10.0
    r = 1.0 + graded(1.0, 1.0 / n, 1.0) ** 1.5
    polar = block(r, np.linspace(0.0, np.pi / 2, 2 * n + 1))
    m = polar.morphed(lambda q: q[0] * np.cos(q[1]), lambda q: q[0] * np.sin(q[1]))
    body = Body("quarter", m, E, NU, supports=[Support("bottom", "y"), Support("top", "x")])
    u, U = _solve(body, [Pressure("quarter", "left", p)])
    rr = np.hypot(m.p[0], m.p[1])
    ur = (U[:, 0] * m.p[0] + U[:, 1] * m.p[1]) / rr
    k = p * a**2 / (b**2 - a**2)
    exact = (1 + NU) * k / E * ((1 - 2 * NU) * rr + b**2 / rr)
    return np.abs(ur - exact).max() / exact.max()


def test_thick_cylinder_lame_plane_strain():
    """Plane strain and the axisymmetric law (its z fixed) against the same closed form."""
    e1, e2 = _lame_plane_error(16), _lame_plane_error(32)
    print(f"Lamé, plane strain: u error {e1:.2e} → {e2:.2e}")
    # O(h²) from Q1 and from the chords that replace the circular faces: halving h must
    # divide the nodal error by ≈ 4; measured 1.7e-4 at 32 elements through the wall (the
    # axisymmetric law's 1.3e-4 above, which has straight faces), 3e-4 bounds it
    assert 3.0 < e1 / e2 < 5.0
    assert e2 < 3e-4


def test_free_body_names_the_motion():
    body = Body("loose", block(np.linspace(0, 1, 3), np.linspace(0, 1, 3)), E, NU,
                supports=[Support("bottom", "y")])
    with pytest.raises(ModelError, match="translation along x"):
        condense(body, [0])
    axi = Body("cotter", block(np.linspace(1, 2, 3), np.linspace(0, 1, 3)), E, NU,
               kind="axisymmetric")
    with pytest.raises(ModelError, match="translation along the axis z"):
        condense(axi, [0])


def test_rigid_unknowns_get_a_determinate_restraint():
    body = Body("free", block(np.linspace(0, 1, 4), np.linspace(0, 1, 4)), E, NU,
                rigid=("x", "y", "rz"))
    D, alpha = body.restraint(avoid=[0, 1])
    assert D.size == 3  # statically determinate: exactly as many as rigid motions
    assert np.linalg.matrix_rank(body.rigid_field(("x", "y", "rz"))[D]) == 3
    assert not set(body.node_dofs([0, 1]).ravel()) & set(D.tolist())  # contact nodes avoided
    assert np.allclose(body.K @ alpha, 0, atol=1e-12 * abs(body.K).max())  # rigid: no strain


def test_the_law_is_chosen_once_from_kind():
    """Far from the axis a ring is a plane-strain slab times its circumference: with the
    mesh at r ∈ [R, R + 1], K_axi / (2πR) − K_plane is O(1/R) (the weight r/R − 1 and the
    hoop terms), measured 0.667/R for R = 1e2 … 1e4."""
    for R in (1e2, 1e3):
        m = block(np.linspace(R, R + 1, 4), np.linspace(0, 1, 4))
        plane, axi = Body("p", m, E, NU), Body("a", m, E, NU, kind="axisymmetric")
        assert type(plane.law) is PlaneStrain and type(axi.law) is Axisymmetric
        diff = abs(axi.K / (2 * np.pi * R) - plane.K).max() / abs(plane.K).max()
        assert 0.5 / R < diff < 1.0 / R, R
    lame = (E * NU / ((1 + NU) * (1 - 2 * NU)), E / (2 + 2 * NU))
    assert plane.law.lame == pytest.approx(lame, rel=1e-15)


def test_bad_input():
    m = block(np.linspace(0, 1, 3), np.linspace(0, 1, 3))
    with pytest.raises(InputError, match="kind"):
        Body("b", m, E, NU, kind="plane_stress")
    with pytest.raises(InputError, match="nu"):
        Body("b", m, E, 0.5)
    with pytest.raises(InputError, match="rigid"):
        Body("b", m, E, NU, kind="axisymmetric", rigid=("x",))
    with pytest.raises(InputError, match="no boundary named 'tip'"):
        Body("b", m, E, NU, supports=[Support("tip", "x")]).supported_dofs()

"""The stiffness of rectangles in closed form (``PlaneStrain.rectangles``, used by ``Body.K``)
against scikit-fem's generic assembly and against elasticity itself.

Tolerances: both ways integrate the Q1 stiffness of a rectangle exactly (the 2 × 2 Gauss
rule is exact there), so they differ only by the order of the floating-point sums (a few
dozen terms per entry): 1e-13 of the matrix's largest entry is above that round-off (6e-15
and 9e-15 measured on Example 1's two meshes at refine 10) and far below any modelling
difference (a wrong sign or factor moves entries by O(1) of their size)."""

from __future__ import annotations

import numpy as np
import pytest
from skfem import Basis, ElementQuad2, ElementVector, MeshQuad, asm

from lcpfric import fem
from lcpfric.fem.body import _q1

ROUND_OFF = 1e-13


def _skfem_K(body):
    """The stiffness as scikit-fem assembles it, every element by its quadrature."""
    basis = Basis(body.mesh, body.element, intorder=body.law.intorder)
    return asm(body.law.stiffness(), basis).tocsr()


def _close(K, ref):
    assert K.shape == ref.shape
    assert abs(K - ref).max() <= ROUND_OFF * abs(ref).max()


def _graded_block():
    x = np.concatenate([-fem.graded(3.0, 0.05, 1.3)[::-1], fem.graded(2.0, 0.05, 1.2)[1:]])
    y = -fem.graded(1.5, 0.05, 1.4)
    return fem.block(x, y)


@pytest.mark.parametrize("E, nu", [(1.0, 0.3), (2e5, 0.0), (3e-4, 0.49), (7.0, -0.5)])
def test_tensor_grid_equals_skfem(E, nu):
    body = fem.Body("b", _graded_block(), E, nu)
    which, _ = body.law.rectangles(body.mesh.p, body.mesh.t)
    assert which.size == body.mesh.t.shape[1]  # every element of a tensor grid
    _close(body.K, _skfem_K(body))


def test_any_vertex_order():
    """Elements whose vertices start at another corner, or run the other way round."""
    m = _graded_block()
    rng = np.random.default_rng(3)
    t = m.t.copy()
    for e in range(t.shape[1]):
        order = np.roll(np.arange(4), rng.integers(4))
        t[:, e] = t[order if rng.random() < 0.5 else order[::-1], e]
    body = fem.Body("b", MeshQuad(m.p, t), 1.0, 0.3)
    _close(body.K, _skfem_K(body))


def test_mixed_mesh_assembles_the_rest_with_skfem():
    """A lifted bottom: the elements above the lift are not rectangles, the others are."""
    profile = lambda x: 0.2 * np.clip(1.0 - np.abs(x), 0.0, None) ** 2  # noqa: E731
    x = np.linspace(-3.0, 3.0, 25)
    m = fem.block(x, np.linspace(-2.0, 0.0, 9), bottom_profile=profile)
    body = fem.Body("b", m, 1.0, 0.3)
    which, _ = body.law.rectangles(m.p, m.t)
    assert 0 < which.size < m.t.shape[1]
    _close(body.K, _skfem_K(body))


def test_other_elements_and_laws_use_skfem():
    m = _graded_block()
    quad2 = fem.Body("b", m, 1.0, 0.3, element=ElementVector(ElementQuad2()))
    assert not _q1(quad2.element)
    _close(quad2.K, _skfem_K(quad2))
    axi = fem.Body("b", fem.block(np.linspace(0.0, 1.0, 6), np.linspace(0.0, 1.0, 5)),
                   1.0, 0.3, kind="axisymmetric")
    assert axi.law.rectangles(axi.mesh.p, axi.mesh.t)[0].size == 0
    _close(axi.K, _skfem_K(axi))


def test_elasticity_of_the_assembled_matrix():
    """Independently of scikit-fem: rigid motions cost nothing, and a uniform strain ``ε``
    stores ``½ ε : C : ε`` per unit area (Q1 represents a linear field exactly)."""
    m = _graded_block()
    E, nu = 3.0, 0.25
    body = fem.Body("b", m, E, nu)
    K = body.K
    R = body.rigid_field(("x", "y", "rz"))
    assert np.abs(K @ R).max() <= ROUND_OFF * abs(K).max() * np.abs(R).max()
    lam, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))
    area = np.ptp(m.p[0]) * np.ptp(m.p[1])
    x, y = m.p
    d = body.dofs
    for exx, eyy, gxy in [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.3, -0.2, 0.7)]:
        u = np.zeros(body.ndof)
        u[d[:, 0]] = exx * x + 0.5 * gxy * y
        u[d[:, 1]] = eyy * y + 0.5 * gxy * x
        sxx, syy, sxy = (lam + 2 * mu) * exx + lam * eyy, lam * exx + (lam + 2 * mu) * eyy, \
            mu * gxy
        expected = 0.5 * area * (sxx * exx + syy * eyy + sxy * gxy)
        assert 0.5 * u @ (K @ u) == pytest.approx(expected, rel=1e-12)


def test_dofs_are_skfem_numbering():
    m = _graded_block()
    body = fem.Body("b", m, 1.0, 0.3)
    basis = Basis(m, body.element)
    nodes = np.arange(0, m.nvertices, 7)
    d = basis.get_dofs(nodes=nodes).nodal
    np.testing.assert_array_equal(body.node_dofs(nodes), np.column_stack([d["u^1"], d["u^2"]]))
    assert body.ndof == basis.N

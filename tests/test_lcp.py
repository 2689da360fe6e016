import numpy as np
import pytest

from lcpfric import LCP, InputError
from lcpfric.layout import Layout


def test_validation_names_the_field():
    with pytest.raises(InputError, match="M: must be square"):
        LCP(np.ones((2, 3)), [0, 0])
    with pytest.raises(InputError, match="r: expected length 2"):
        LCP(np.eye(2), [0, 0, 0])
    with pytest.raises(InputError, match="M: non-finite entry at \\(1, 0\\)"):
        LCP([[1, 0], [np.nan, 1]], [0, 0])
    with pytest.raises(InputError, match="r: non-finite"):
        LCP(np.eye(2), [0, np.inf])
    with pytest.raises(InputError, match="empty"):
        LCP(np.zeros((0, 0)), [])
    with pytest.raises(InputError, match="layout"):
        LCP(np.eye(4), np.zeros(4), layout=Layout(1, 1))


def test_frozen_and_read_only():
    lcp = LCP(np.eye(2), [1.0, 2.0])
    with pytest.raises(ValueError):
        lcp.M[0, 0] = 5.0
    with pytest.raises(AttributeError):
        lcp.r = np.zeros(2)


def test_residuals_by_hand():
    # z = w + r with r = (-1, 2); at w = (1, 0): z = (0, 2), an exact solution
    lcp = LCP(np.eye(2), [-1.0, 2.0])
    res = lcp.residuals([1.0, 0.0])
    assert res.natural == 0 and res.equation == 0 and res.passes(1e-14)
    # at w = (0.5, 0): z = (-0.5, 2): min(w, z) = (-0.5, 0)
    res = lcp.residuals([0.5, 0.0])
    assert res.natural == pytest.approx(0.5 / np.sqrt(5))  # ‖(-0.5, 0)‖ / ‖r‖
    assert res.complementarity == 0.5 and res.z_min == -0.5 and res.w_min == 0
    # a z inconsistent with M w + r shows in the equation residual
    res = lcp.residuals([1.0, 0.0], [0.0, 1.0])
    assert res.equation == 1.0 and not res.passes(1e-3)


def test_basis_matrix_solves_for_basic_values():
    rng = np.random.default_rng(0)
    M = rng.standard_normal((4, 4))
    r = rng.standard_normal(4)
    lcp = LCP(M, r)
    basis = np.array([True, False, True, False])
    x = np.linalg.solve(lcp.basis_matrix(basis), r)
    w, z = lcp.point_from_basis(basis, x)
    # z = M w + r holds for the point built from any basis (exact up to round-off)
    np.testing.assert_allclose(z, M @ w + r, atol=1e-12)


def test_blocks_layout():
    b = Layout(3, 2)
    assert b.n == 13
    assert b.D_T_minus == slice(6, 9) and b.q_minus == slice(11, 13)
    assert b.label(7) == "D_T-[1]" and b.label(0, "z") == "D_n[0]"

"""BasisFactor: C⁻¹ of complementary bases by Woodbury updates of one LU."""

import numpy as np
import pytest

import lcpfric
from lcpfric.errors import InputError
from lcpfric.stepping.basis import BasisFactor, SingularBasis
from lcpfric.testing import random_friction_problem


def _direct(lcp, basis, v):
    return np.linalg.solve(lcp.basis_matrix(basis), v)


def _walk(lcp, basis, rng, steps):
    """Random single-pair exchanges that keep the basis nonsingular."""
    out = []
    b = basis.copy()
    while len(out) < steps:
        j = int(rng.integers(lcp.n))
        c = b.copy()
        c[j] = ~c[j]
        if np.linalg.cond(lcp.basis_matrix(c)) < 1e8:
            out.append(c)
            b = c
    return out


@pytest.fixture(scope="module")
def lcp_and_basis():
    prob = random_friction_problem(12, 0.3, m=1, seed=3)
    lcp = prob.lcp()
    sol = lcpfric.solve(lcp)
    return lcp, sol.basis


def test_updates_along_a_walk_equal_a_fresh_solve(lcp_and_basis):
    lcp, basis = lcp_and_basis
    rng = np.random.default_rng(0)
    F = BasisFactor(lcp, basis, max_rank=6)
    v = rng.standard_normal((lcp.n, 2))
    ranks = []
    for b in _walk(lcp, basis, rng, 40):
        F = F.with_basis(b)
        ranks.append(F.rank)
        x, ref = F.solve(v), _direct(lcp, b, v)
        cond = np.linalg.cond(lcp.basis_matrix(b))
        # backward-stable LU plus a well-conditioned update (rcond(S) ≥ 1e-10 by
        # construction): the error is a modest multiple of cond(C)·eps
        assert np.max(np.abs(x - ref)) <= 1e3 * cond * 2.2e-16 * max(1.0, np.abs(ref).max())
        assert np.array_equal(F.basis, b)
    # the walk went beyond max_rank, so the base was refactorized, and updates were used
    assert max(ranks) <= 6 and min(ranks) == 0 and max(ranks) >= 3


def test_direction_is_memoized_per_vector(lcp_and_basis):
    lcp, basis = lcp_and_basis
    rng = np.random.default_rng(1)
    F = BasisFactor(lcp, basis)
    b = _walk(lcp, basis, rng, 3)[-1]
    G = F.with_basis(b)
    g1, g2 = rng.standard_normal(lcp.n), rng.standard_normal(lcp.n)
    for g in (g1, g2, g1):  # a new direction is solved for, not served from the memo
        assert np.allclose(G.direction(g), _direct(lcp, b, g), rtol=1e-9, atol=1e-12)
    g3 = g1.copy()
    expected = _direct(lcp, b, g3)
    g1[:] = 0.0  # the memo holds its own copy: mutating the caller's array is seen
    assert np.allclose(G.direction(g3), expected, rtol=1e-9, atol=1e-12)
    assert np.allclose(G.direction(g1), 0.0)


def test_toggled_gives_every_subset_by_woodbury(lcp_and_basis):
    lcp, basis = lcp_and_basis
    F = BasisFactor(lcp, basis)
    k = lcp.layout.k
    J = np.array([1, k + 1, 2 * k + 1, 4, k + 4])
    T, y = F.toggled(J), F.solve(lcp.r) / F.unit()  # in the scaled units
    checked = 0
    for mask in range(1, 2 ** J.size):
        sel = np.flatnonzero([(mask >> i) & 1 for i in range(J.size)])
        b = basis.copy()
        b[J[sel]] = ~b[J[sel]]
        C = lcp.basis_matrix(b)
        if np.linalg.cond(C) > 1e8:
            continue
        cap = np.eye(sel.size) + T[np.ix_(J[sel], sel)]
        x = (y - T[:, sel] @ np.linalg.solve(cap, y[J[sel]])) * F.unit(b)
        assert np.allclose(x, np.linalg.solve(C, lcp.r), rtol=1e-8, atol=1e-10)
        checked += 1
    assert checked >= 8  # most subsets are regular bases


def test_singular_basis_is_named(lcp_and_basis):
    lcp, basis = lcp_and_basis
    k = lcp.layout.k
    b = basis.copy()
    i = 2
    b[k + i], b[2 * k + i] = False, True  # D_T+ and D_T− both basic: columns ±e
    with pytest.raises(SingularBasis) as exc:
        BasisFactor(lcp, b)
    assert exc.value.label in (f"D_T+[{i}]", f"D_T-[{i}]")
    F = BasisFactor(lcp, basis)
    with pytest.raises(SingularBasis):
        F.with_basis(b, refactor=False)  # the update alone tells
    with pytest.raises(SingularBasis) as exc:
        F.with_basis(b)  # refactorized: the LU names the pair
    assert exc.value.label in (f"D_T+[{i}]", f"D_T-[{i}]")


def test_bad_basis_shape(lcp_and_basis):
    lcp, basis = lcp_and_basis
    with pytest.raises(InputError, match="basis"):
        BasisFactor(lcp, basis[:-1])
    with pytest.raises(InputError, match="basis"):
        BasisFactor(lcp, basis).with_basis(basis[:-1])

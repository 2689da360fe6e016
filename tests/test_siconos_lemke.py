"""Lemke on the Siconos test problems: independent cases written for other solvers."""

import numpy as np
import pytest
from brute import all_solutions

from lcpfric import Status, solve
from lcpfric.io import data_dir, read_siconos

DATA = data_dir()
pytestmark = pytest.mark.skipif(
    not DATA.is_dir(), reason=f"Siconos test data not found at {DATA} (set LCPFRIC_SICONOS_DATA)"
)

# Where Lemke's method cannot succeed, and why (each checked in the test below):
NO_SOLUTION = {"lcp_Pang_isolated_sol_perturbed"}  # enumeration finds no solution at all
LEMKE_LIMIT = {
    # bimatrix game (CPS 2009, ex. 4.4.23): M has a zero diagonal, so whichever row the
    # artificial enters on, the complement's column cannot block that row and w0 stays
    # fixed: from w = 0, a ray at the first pivot for any covering vector
    "lcp_CPS_3",
}
LCP_FILES = sorted(p.stem for p in (DATA / "lcp").glob("*.dat")) if DATA.is_dir() else []
# The 2020-contact granular flow (n = 6060; its W is printed with 6 digits, smallest
# eigenvalue −3.9e-3 of 1.7e4) decomposes into 572 independent parts (the largest n = 789),
# solved one by one in about 3 s (2.6–3.0 s measured, in a fresh process).
FC2D_FILES = sorted(p.stem for p in (DATA / "fc2d").glob("*.dat")) if DATA.is_dir() else []


@pytest.mark.parametrize("name", LCP_FILES)
def test_siconos_lcp(name):
    lcp = read_siconos(DATA / "lcp" / f"{name}.dat")
    s = solve(lcp)
    sols = all_solutions(lcp.M, lcp.r) if lcp.n <= 12 else None
    if name in NO_SOLUTION:
        assert sols == [] and not s.found and s.status is Status.RAY_TERMINATION
    elif name in LEMKE_LIMIT:
        # Lemke from w = 0 fails at once (and with other covering vectors too: each
        # restart's first pivot ends on a ray); the crash start (block pivoting) finds one
        plain = solve(lcp, crash_start=False, ray_restarts=0)
        assert sols and not plain.found and plain.status is Status.RAY_TERMINATION
        assert plain.iterations == 1 and np.all(np.diag(lcp.M) == 0)
        assert s.found and any(np.allclose(s.w, x, atol=1e-9) for x in sols)
    else:
        # Siconos' own tests pass at 1e-6 on this residual; ours is certified at 1e-10
        assert s.found and s.residuals.natural <= 1e-10
        if sols is not None:  # the answer is one of the basic solutions enumeration finds
            assert any(np.allclose(s.w, x, atol=1e-9) for x in sols)


@pytest.mark.parametrize("name", FC2D_FILES)
def test_siconos_fc2d(name):
    prob = read_siconos(DATA / "fc2d" / f"{name}.dat")
    lcp = prob.lcp()
    s = solve(lcp)
    assert s.found, s.summary()
    f = prob.forces(s)
    # Coulomb's law per contact, independently of the LCP variables (1e-9: forces are
    # O(1e-2 … 1e1) in these files and the certificate holds at 1e-10 relative)
    scale = max(1.0, float(np.abs(f.P).max()))
    assert np.all(f.P >= -1e-9 * scale)
    assert np.all(np.abs(f.S_T) <= prob.mu * f.P + 1e-9 * scale)
    assert np.all(np.abs(f.P * f.D_n) <= 1e-9 * scale * max(1.0, np.abs(f.D_n).max()))
    sliding = np.abs(f.D_T) > 1e-9 * max(1.0, np.abs(f.D_T).max())
    closed = f.P > 1e-9 * scale
    on = sliding & closed
    np.testing.assert_allclose(f.S_T[on], -prob.mu[on] * f.P[on] * np.sign(f.D_T[on]),
                               atol=1e-9 * scale)

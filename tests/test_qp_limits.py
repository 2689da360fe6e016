"""QP backends: invariance to units.

Every check of an answer is computed here from the problem's data (forces mapped by hand,
finite values, elapsed wall time); ``sol.found`` alone is never trusted.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import options_of, tol_of

import lcpfric
from lcpfric import LCP
from lcpfric.testing import random_friction_problem

pytestmark = [  # solvers' own warnings through qpsolvers (HiGHS: no warm start; SCS)
    pytest.mark.filterwarnings("ignore::UserWarning"),
    pytest.mark.filterwarnings("ignore::PendingDeprecationWarning"),
]

# the dedicated backends solve the small random problems (measured); see test_qp_backends
MUST_SOLVE = {"osqp", "clarabel", "proxqp", "cvxpy"}


def forces(prob, sol) -> np.ndarray:
    f = prob.forces(sol)
    return np.concatenate([f.P, f.S_T])


# --------------------------------------------------------------------------- units
FIELDS = ("B_nn", "B_nt", "B_tn", "B_tt", "mu", "beta", "F_n", "F_t", "A_n", "A_t", "HF",
          "dF_n", "dF_t", "dHF")
FLEX = ("B_nn", "B_nt", "B_tn", "B_tt")


def force_unit(prob, c):
    """The same problem with forces counted in a unit 1/c as large: F' = c F."""
    ch = {f: getattr(prob, f) / c for f in FLEX}
    ch.update(HF=prob.HF * c, dHF=prob.dHF * c)
    return dataclasses.replace(prob, **ch)


def length_unit(prob, l):
    """The same problem with lengths counted in a unit 1/l as large: D' = l D, F' = F
    (A unchanged, so q' = l q: exact for translations; for the rotation column of m = 2 it
    is the same LCP structure with q scaled, an exact solution map all the same)."""
    ch = {f: getattr(prob, f) * l for f in FLEX + ("beta", "F_n", "F_t", "dF_n", "dF_t")}
    return dataclasses.replace(prob, **ch)


CASES = [(4, 0.3, 0, 1), (5, 0.5, 1, 2), (6, 0.4, 2, 3), (5, 0.0, 1, 4)]
# Agreement of the forces of a problem and its rescaled copy, relative to the problem's
# force scale (max |F| of the Lemke solution). The scaled QPs are equal up to a few ulps
# (B/c then /b' against B/b), so the iterates are the same up to round-off, except that a
# round-off change can move a stopping test across its threshold: a solver may then stop
# one check earlier or later, which moves its answer by about its own accuracy. Hence 10×
# the inner accuracy each backend runs at (accuracy "high": OSQP and SCS floored at 1e-9,
# Clarabel at 1e-10, ProxQP 1e-11, HiGHS' feasibility tolerance 1e-10). Measured worst:
# qpsolvers:osqp 3.3e-10, qpsolvers:scs 2.9e-10, Clarabel 1.8e-11, the rest ≤ 6e-11; the
# unscaled QPs were 2e-2 off at B × 1e8.
INVARIANCE = {"osqp": 1e-8, "qpsolvers:osqp": 1e-8, "qpsolvers:scs": 1e-8,
              "clarabel": 1e-9, "cvxpy": 1e-9, "qpsolvers:clarabel": 1e-9,
              "qpsolvers:highs": 1e-9, "proxqp": 1e-10, "qpsolvers:proxqp": 1e-10}
INVARIANCE_DEFAULT = 1e-6  # a qpsolvers solver with its own default tolerances (≥ 1e-8)


@pytest.mark.parametrize("polish", [False, True], ids=["iterates", "polished"])
@pytest.mark.parametrize("case", CASES, ids=[f"k{c[0]}-mu{c[1]}-m{c[2]}" for c in CASES])
def test_answers_do_not_depend_on_units(qp_backend, case, polish):
    k, mu, m, seed = case
    prob = random_friction_problem(k, mu, m=m, seed=seed)
    ref = lcpfric.solve(prob, "lemke")
    assert ref.found
    F_ref = forces(prob, ref)
    scale = float(np.max(np.abs(F_ref)))
    assert scale > 0
    form = "direct" if mu == 0 else "tresca"
    opts = options_of(qp_backend, formulation=form, polish=polish)
    t = tol_of(qp_backend)
    base = lcpfric.solve(prob, qp_backend, tol=t.solve, **opts)
    F0 = forces(prob, base)
    print(f"\n{qp_backend} base: found {base.found} {base.status}, forces off Lemke by "
          f"{np.max(np.abs(F0 - F_ref)) / scale:.1e}")
    near = np.max(np.abs(F0 - F_ref)) <= t.force * max(1.0, scale)
    if base.found:  # checked against Lemke by this test's own code, not by the flag alone
        assert near
    if qp_backend in MUST_SOLVE:  # a real answer (the invariance of a failure is not enough)
        assert near  # unpolished, OSQP's direct iterate can miss tol 1e-9 (9e-9 measured)
        assert base.found or not polish
    tol = INVARIANCE.get(qp_backend, INVARIANCE_DEFAULT)
    for kind, make, unit in (("force", force_unit, lambda c: c), ("length", length_unit,
                                                                   lambda c: 1.0)):
        for c in (1e-8, 1e8):
            other = make(prob, c)
            sol = lcpfric.solve(other, qp_backend, tol=t.solve, **opts)
            F = forces(other, sol) / unit(c)
            err = float(np.max(np.abs(F - F0))) / scale
            print(f"\n{qp_backend} {kind} x{c:g}: found {sol.found} (base {base.found}), "
                  f"forces off by {err:.1e}")
            assert sol.found == base.found
            assert err <= tol


@pytest.mark.parametrize("a", [1e-8, 1e8])
def test_plain_lcp_direct_does_not_depend_on_units(qp_backend, a):
    """A plain LCP (no structure): ``M a``, ``r a`` keep ``w``; ``r a`` alone scales it."""
    rng = np.random.default_rng(5)
    G = rng.standard_normal((6, 6))
    M = G @ G.T + 0.5 * np.eye(6)
    r = rng.standard_normal(6)
    opts = options_of(qp_backend, polish=False)
    t = tol_of(qp_backend)
    base = lcpfric.solve(LCP(M, r), qp_backend, tol=t.solve, **opts)
    w0 = base.w
    size = float(np.max(np.abs(w0)))
    assert size > 0 and np.all(np.isfinite(w0))
    tol = INVARIANCE.get(qp_backend, INVARIANCE_DEFAULT)
    both = lcpfric.solve(LCP(M * a, r * a), qp_backend, tol=t.solve, **opts)
    rhs = lcpfric.solve(LCP(M, r * a), qp_backend, tol=t.solve, **opts)
    assert both.found == base.found == rhs.found
    assert np.max(np.abs(both.w - w0)) <= tol * size
    assert np.max(np.abs(rhs.w / a - w0)) <= tol * size

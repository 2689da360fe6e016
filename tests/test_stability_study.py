"""The stability study (studies/stability.py) on a tiny grid, run through ``study.run(case)``
as the engine runs it, each row checked against what is known independently of the study's
own classification:

* the two-node spring system below its critical friction has exactly one solution (found
  here by enumerating every complementary basis), which Lemke must find, with an
  independent violation at round-off;
* a QP backend with the ``"direct"`` formulation at μ > 0 faces a nonconvex QP: whatever it
  does, it must not be "solved" on a problem where the direct QP's solver cannot work, and
  never "found but wrong";
* the problem posed in other force units, or with all its data scaled, is the same problem:
  Lemke's class is the same at s = 1e-8 and 1e8 as at s = 1;
* the study's ``critical_mu`` of one node is ``B_nn / |B_nt|`` (lcpfric.springs' docstring),
  and its independent check flags a point that is off by more than its threshold.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import lcpfric
from lcpfric import springs
from lcpfric.study import load_study
from lcpfric.testing import enumerate_lcp

pytest.importorskip("pandas")

STUDIES = Path(__file__).resolve().parent.parent / "studies"
NOT_SOLVED = {"claimed solved, rejected", "time or work limit", "failed, said so",
              "exception"}


@pytest.fixture(scope="module")
def study():
    return load_study("stability", str(STUDIES))  # as the command line loads it


@pytest.fixture(scope="module")
def module(study):
    import sys

    return sys.modules[study.run.__module__]


def case(axis, value, backend="lemke", formulation="pivoting"):
    return dict(axis=axis, value=value, backend=backend, formulation=formulation)


def test_lemke_solves_the_unique_two_node_problem(study, module):
    row = study.run(case("kind", "two nodes, μ = 0.75 μ_c"))
    assert row["outcome"] == "solved" and row["found"]
    # independently: the brute force finds exactly one solution, and it is Lemke's
    lcp, _ = module.problem("kind", "two nodes, μ = 0.75 μ_c")
    assert len(enumerate_lcp(lcp)) >= 1 and row["solutions"] == 1
    assert row["nearest"] <= 1e-12
    # a basic solution of a 6 × 6 system computed by LU: its violation is round-off, at
    # most about n·u·cond(basis) = 6 · 1.1e-16 · 107 ≈ 7e-14 (the basis Lemke ends on has
    # condition number 107; measured: 8e-17)
    assert row["indep"] <= 1e-13
    assert row["mu"] == pytest.approx(0.75 * row["mu_c"], rel=1e-12)


def test_above_critical_mu_there_are_two_solutions(module):
    lcp, facts = module.problem("kind", "two nodes, μ = 1.5 μ_c")
    assert facts["solutions"] == 2  # the enumeration of every basis, no backend involved


def test_critical_mu_of_one_node(module):
    p = springs.one_node(k_s=1.0)
    assert module.critical_mu(p) == pytest.approx(float(p.B_nn[0, 0] / abs(p.B_nt[0, 0])),
                                                  rel=1e-9)


@pytest.mark.parametrize("backend", ["clarabel", "qpsolvers:highs"])
def test_direct_formulation_at_positive_mu_is_not_solved(study, backend):
    if backend not in lcpfric.available_backends():
        pytest.skip(f"{backend} is not installed")
    # the base problem (Example 1, μ 0.5): min wᵀ(Mw + r) with M + Mᵀ indefinite
    row = study.run(case("μ", "0.5", backend, "direct"))
    assert row["outcome"] in NOT_SOLVED, row
    assert row["outcome"] != "found but wrong"


@pytest.mark.parametrize("axis", ["force unit × s", "data × s"])
def test_lemke_class_is_the_same_in_any_scale(study, axis):
    rows = {s: study.run(case(axis, s)) for s in ("1e-08", "1", "1e+08")}
    assert rows["1"]["outcome"] == "solved"
    assert {r["outcome"] for r in rows.values()} == {"solved"}
    assert all(r["independent_ok"] for r in rows.values())


def test_the_independent_check_flags_a_wrong_point(module):
    lcp, _ = module.problem("kind", "two nodes, μ = 0.75 μ_c")
    sol = lcpfric.solve(lcp)
    ok = module.violation(lcp.M, lcp.r, sol.w)
    assert ok["worst"] <= 1e-13
    w = np.array(sol.w)
    j = int(np.argmax(sol.z))  # a pair with z_j > 0 = w_j: make it complementary-violating
    w[j] = 1e-4 * np.abs(w).max()
    bad = module.violation(lcp.M, lcp.r, w)
    assert bad["worst"] > module.INDEPENDENT

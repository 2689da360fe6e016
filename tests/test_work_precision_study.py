"""The work-precision study (studies/work_precision.py) on a tiny grid, against values known
independently of the library's certificate:

* Lemke against its own reference (Lemke at 1e-12 in the same process) has force error 0:
  the pivoting is deterministic and its answer does not depend on the certificate's
  tolerance (the same pivots from the same data give the same floating-point numbers);
* its independent-check violation is round-off: a basic solution computed by a
  backward-stable LU satisfies ``z = (M + ΔM) w + r`` with ``|ΔM| ≤ γ_n |M|``,
  ``γ_n ≈ n ε``, so every violation is below ``n ε ‖M‖∞‖w‖∞`` ≤ ``n ε S``: the check (in
  units of S) is ≤ ``c n ε``, c = 10 for the few operations beyond the solve; far below
  the study's ``CHECK_FACTOR × tol``;
* "direct" at μ > 0 is a nonconvex QP: OSQP refuses it (its KKT factorization fails), so
  the row is "not found" with status "nonconvex", never "found";
* the check itself on a 2 × 2 LCP whose solution is known by hand.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lcpfric.study import Study, load_study, run_study

pd = pytest.importorskip("pandas")

STUDIES = Path(__file__).resolve().parent.parent / "studies"
EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def study():
    return load_study("work_precision", str(STUDIES))  # as the command line loads it


@pytest.fixture(scope="module")
def module(study):
    import sys

    return sys.modules[study.run.__module__]


def solve_case(problem, backend, tol, formulation=""):
    return dict(kind="solve", problem=problem, backend=backend, formulation=formulation,
                tol=tol)


@pytest.mark.parametrize("problem", ["punch k=20", "Example 1, refine 1, preload",
                                     "fc2d FrictionContactProblem00394"])
@pytest.mark.parametrize("tol", [1e-2, 1e-10])
def test_lemke_against_its_reference(study, module, problem, tol):
    row = study.run(solve_case(problem, "lemke", tol))
    assert row["outcome"] == "found" and row["found"] is True
    assert row["ref_found"] is True
    assert row["force_err"] == 0.0  # the same deterministic pivots as the reference
    assert 0.0 <= row["indep"] <= 10 * row["n"] * EPS  # round-off of a backward-stable LU
    assert row["indep"] <= module.CHECK_FACTOR * tol
    assert row["repeats"] in (1, module.REPEATS) and row["wall_s"] > 0
    assert row["setup_s"] is None  # Lemke reports one solve time, no setup part


def test_direct_at_friction_is_not_found(study):
    pytest.importorskip("osqp")
    row = study.run(solve_case("punch k=20", "osqp", 1e-8, "direct"))
    assert row["outcome"] == "not found" and row["found"] is False
    assert row["sol_status"] == "nonconvex", row
    assert "nonconvex" in row["message"]


def test_qp_row_records_native_settings(study):
    pytest.importorskip("osqp")
    row = study.run(solve_case("punch k=20", "osqp", 1e-12, "tresca"))
    assert row["eps"] == 1e-12  # no accuracy=: the inner tolerance is tol
    assert row["native_eps"] == 1e-9  # OSQP's floor (lcpfric.backends.native)
    assert '"eps_abs": 1e-09' in row["native"]
    assert row["setup_s"] is not None and row["solve_s"] is not None
    if row["outcome"] == "found":
        assert row["indep"] <= 10 * 1e-12


def test_independent_check_by_hand(module):
    M, r = np.eye(2), np.array([-1.0, 1.0])  # solution w = (1, 0), z = (0, 1)
    assert module.independent_check(M, r, np.array([1.0, 0.0]))["indep"] == 0.0
    out = module.independent_check(M, r, np.zeros(2))  # z = r: z_1 = −1, S = ‖r‖∞ = 1
    assert out["indep_z"] == 1.0 and out["indep_w"] == 0.0
    out = module.independent_check(M, r, np.array([1.0, 0.5]))  # w_2 z_2 = 0.5·1.5
    assert out["indep_c"] == pytest.approx(0.5 / 2.0)  # min(0.5, 1.5) / (1·1 + 1)
    assert module.independent_check(M, r, np.array([np.nan, 0.0]))["indep"] == np.inf


def test_history_lemke_against_itself(study):
    row = study.run(dict(kind="history", problem="Example 1 history (paper mesh)",
                         backend="lemke", formulation="", tol=1e-10))
    assert row["outcome"] == "same events", row
    assert row["events"] == row["ref_events"] > 0
    assert row["missed"] == row["spurious"] == 0 and row["max_dlambda_rel"] == 0.0
    assert row["time_ratio"] > 0


def test_report_from_a_tiny_run(study, module, tmp_path):
    from work_precision_report import report

    cases = [solve_case("punch k=20", "lemke", t) for t in (1e-2, 1e-12)]
    png = tmp_path / "wp.png"
    res = run_study(Study("work_precision", cases, study.run, lambda df: report(df, str(png))),
                    tmp_path, progress=lambda s: None)
    md = res.report.read_text()
    assert "**0** of 2 rows the library certified" in md
    assert png.exists() and png.stat().st_size > 0
    first = png.read_bytes()
    again = report(pd.read_csv(res.csv), str(png))  # from the table alone: the same bytes
    assert again == md and png.read_bytes() == first

"""The history-agreement study (studies/history_agreement.py) on a tiny grid: Lemke against
itself gives the same events with Δλ 0 and no differing step (known independently: the same
deterministic pivots), a QP backend on the self-locking valve (μ = 0.3) fails, and the report
builds from a small table."""

from __future__ import annotations

from pathlib import Path

import pytest

from lcpfric.study import load_study

pd = pytest.importorskip("pandas")

STUDIES = Path(__file__).resolve().parent.parent / "studies"


@pytest.fixture(scope="module")
def study():
    return load_study("history_agreement", str(STUDIES))  # as the command line loads it


def test_lemke_against_itself(study):
    row = study.run(dict(history="two nodes", backend="lemke", check=True))
    assert row["outcome"] == "same events"
    assert row["events"] == row["ref_events"] > 0
    assert row["missed"] == row["spurious"] == 0
    assert row["max_dlambda"] == 0.0 and row["max_dlambda_rel"] == 0.0
    assert row["steps_differing"] == 0
    assert row["time_ratio"] > 0
    ref = study.run(dict(history="two nodes", backend="lemke"))
    assert ref["outcome"] == "reference"


def test_qp_fails_on_the_self_locking_valve(study):
    pytest.importorskip("osqp")
    row = study.run(dict(history="Example 2, μ 0.3", backend="osqp"))
    assert row["outcome"].startswith("failed: step 0,"), row["outcome"]
    assert row["ref_events"] > 0


def test_report_builds_from_rows(study, tmp_path):
    from history_agreement_report import report

    base = dict(status="ok", error="", tol=1e-9, accuracy="high", amplitude=1.0,
                ref_events=10, ref_steps=10, ref_solve_s=0.01)
    rows = [base | dict(history="two nodes", backend="lemke", tol=1e-10, accuracy="",
                        outcome="reference", events=10, missed=0, spurious=0,
                        max_dlambda_rel=0.0, steps_differing=0, solve_s=0.01,
                        time_ratio=1.0),
            base | dict(history="two nodes", backend="osqp", outcome="same events",
                        events=10, missed=0, spurious=0, max_dlambda_rel=1e-12,
                        steps_differing=0, solve_s=0.1, time_ratio=10.0),
            base | dict(history="two nodes", backend="clarabel", outcome="other events",
                        events=9, missed=2, spurious=1, max_dlambda_rel=1e-3,
                        steps_differing=None, solve_s=0.2, time_ratio=20.0),
            base | dict(history="Example 2, μ 0.3", backend="osqp",
                        outcome="failed: step 0, λ = 0: not converged")]
    png = tmp_path / "f.png"
    md = report(pd.DataFrame(rows), png=str(png))
    assert png.stat().st_size > 1000
    assert "1 of 2 backends reproduce" in md
    assert "2 missed, 1 spurious" in md
    assert "1 fail: at the first solve (λ = 0), not converged" in md
    assert "| osqp | 1e-09 | same events |" in md

"""The stepping study (studies/stepping.py) on the two-node spring history: the sensitivity
path against itself has event error 0 and final-state error 0 (known independently: the
same deterministic path twice), and fixed increments (N = 10) locate every event within one
increment, amplitude · (segment length) / 10."""

from __future__ import annotations

from pathlib import Path

import pytest

from lcpfric.study import load_study

pytest.importorskip("pandas")

STUDIES = Path(__file__).resolve().parent.parent / "studies"


@pytest.fixture(scope="module")
def study():
    return load_study("stepping", str(STUDIES))  # as the command line loads it


def test_sensitivity_against_itself(study):
    row = study.run(dict(history="two nodes", strategy="sensitivity", increments=0))
    assert row["error_text"] == ""
    assert row["ref_events"] == row["matched"] > 0 and row["missed"] == 0
    assert row["max_event_err"] == 0.0
    assert row["final_err"] == 0.0 and row["peak_err"] == 0.0


def test_fixed_ten_within_one_increment(study):
    row = study.run(dict(history="two nodes", strategy="fixed", increments=10))
    assert row["error_text"] == ""
    assert row["missed"] == 0 and row["matched"] == row["ref_events"] > 0
    # two_nodes over 0 → 1 → −1 → 1: amplitude 1, longest segment 2 (in units of λ)
    assert row["amplitude"] == 1.0 and row["max_segment"] == 2.0
    bound = row["amplitude"] * row["max_segment"] / 10
    assert 0.0 < row["max_event_err"] <= bound * (1 + 1e-12)
    assert row["steps"] == 1 + 3 * 10


@pytest.mark.slow
def test_out_of_phase_fixed_increments_find_every_event_once_fine_enough(study):
    """Non-proportional loading (two out-of-phase patterns, two periods): with N = 1000
    increments per piece every reference event is found, each within one increment of the
    longest piece (pseudo-time), and the final state agrees to round-off; with N = 10 some
    statuses that last less than one increment are never seen (missed > 0)."""
    fine = study.run(dict(history="two nodes, out of phase", strategy="fixed",
                          increments=1000))
    assert fine["error_text"] == "" and fine["missed"] == 0
    assert fine["matched"] == fine["ref_events"] > 0
    assert fine["max_event_err"] <= fine["max_segment"] / 1000 * (1 + 1e-12)
    assert fine["final_err"] < 1e-10  # 1000 · 3 solves of round-off, far below
    coarse = study.run(dict(history="two nodes, out of phase", strategy="fixed",
                            increments=10))
    assert coarse["missed"] > 0


def test_two_nodes_whose_end_state_depends_on_the_increments(study):
    """The path-dependent two-node history: fixed increments end in another state than the
    sensitivity path, far above round-off (1e-3 of the largest normal force at N = 10), and
    come closer as N grows (N = 100 at least five times closer): the gap is the path, not
    noise. The sensitivity path against itself: 0."""
    rows = {n: study.run(dict(history="two nodes, path-dependent", strategy="fixed",
                              increments=n)) for n in (10, 100)}
    assert all(r["error_text"] == "" for r in rows.values())
    assert rows[10]["final_err"] > 1e-3
    assert rows[100]["final_err"] < 0.2 * rows[10]["final_err"]
    same = study.run(dict(history="two nodes, path-dependent", strategy="sensitivity",
                          increments=0))
    assert same["final_err"] == 0.0 and same["missed"] == 0

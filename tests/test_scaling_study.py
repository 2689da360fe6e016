"""The scaling study (studies/scaling.py) on its smallest cases: the rows carry sizes known
independently (n = 3k for the punch and the chain, the two bodies' dofs of Example 1) and
times that are positive and add up; the growth fit returns the exponent of exact power
laws."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lcpfric.study import load_study

pytest.importorskip("pandas")

STUDIES = Path(__file__).resolve().parent.parent / "studies"


@pytest.fixture(scope="module")
def study():
    return load_study("scaling", str(STUDIES))


def test_cold_and_history_rows(study):
    row = study.run(dict(part="cold", backend="lemke", k=20))
    assert row["n"] == 60 and row["found"] and row["seconds_part"] > 0 and row["lu_s"] > 0
    row = study.run(dict(part="history", backend="lemke", k=20))
    # the chain over 0 → 1 → −1 → 1: every node changes status in each of the three
    # segments, so there are more steps than nodes
    assert row["n"] == 60 and row["found"] and row["steps"] > 20
    assert row["per_step_s"] == pytest.approx(row["seconds_part"] / row["steps"])


def test_example1_parts(study):
    from lcpfric.scenes.layer import layer

    row = study.run(dict(part="fe", backend="lemke", k=1))
    scene = layer(refine=1)
    assert row["dofs"] == sum(b.ndof for b in scene.built.model.bodies.values())
    assert row["n"] == scene.problem.lcp().n and row["found"]
    assert all(row[f"{p}_s"] >= 0 for p in ("meshes", "stiffness", "condensation",
                                              "problem", "history"))
    assert row["condensation_s"] > 0 and row["stiffness_s"] > 0


def test_growth_exponent_of_power_laws():
    import sys

    sys.path.insert(0, str(STUDIES))
    from scaling import exponent

    n = np.array([100.0, 300, 1000, 3000])
    assert exponent(n, 2e-9 * n**2.5, "n") == pytest.approx(2.5, abs=1e-12)
    # below the fit's range nothing is fitted
    assert exponent(np.array([10.0, 20]), np.array([1.0, 2.0]), "n") is None

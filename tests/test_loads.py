"""LoadHistory: knots, cycles, pseudo-time and validation."""

import numpy as np
import pytest

from lcpfric.errors import InputError
from lcpfric.stepping.loads import LoadHistory


def test_example1_history_and_cycles():
    h = LoadHistory([0, 2.353, -2.353, 2.353])
    assert h.segments == [(0.0, 2.353), (2.353, -2.353), (-2.353, 2.353)]
    h2 = LoadHistory([0, 1, -1, 1], cycles=3)
    # the cycle 1 → -1 → 1 repeats; the repeated knot 1 where cycles meet is dropped
    assert h2.knots.tolist() == [0, 1, -1, 1, -1, 1, -1, 1]
    # each further pass lasts as long as the first (3 time units)
    assert h2.knot_times.tolist() == [0, 1, 2, 3, 5, 6, 8, 9]


def test_load_at_and_time_of_are_inverse():
    h = LoadHistory([0, 1, -1], times=[0.0, 0.5, 2.0])
    assert h.load_at(0.25) == pytest.approx(0.5, abs=1e-15)  # linear: exact in floating point
    assert h.load_at(1.25) == pytest.approx(0.0, abs=1e-15)
    for seg, lam in ((0, 0.3), (1, -0.7)):
        assert h.load_at(h.time_of(seg, lam)) == pytest.approx(lam, abs=1e-14)  # round-off only
    assert np.allclose(h.load_at([0.0, 2.0]), [0.0, -1.0])


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(values=[]), "values"),
        (dict(values=[1.0]), "values"),
        (dict(values=[0, np.nan]), "values"),
        (dict(values=[0, 1, 2], times=[0, 2, 1]), "times"),  # non-monotone pseudo-time
        (dict(values=[0, 1], times=[0, 0]), "times"),
        (dict(values=[0, 1], times=[0]), "times"),
        (dict(values=[0, 1], cycles=0), "cycles"),
        (dict(values=[2, 2, 2]), "values"),  # nothing to follow
        (dict(values="ab"), "values"),
    ],
)
def test_bad_histories_name_the_field(kwargs, field):
    with pytest.raises(InputError, match=field):
        LoadHistory(**kwargs)

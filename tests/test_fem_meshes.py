"""``fem.columns``: meshes cut from one grid of column lines and rows share their nodes on
every shared line, slanted ones included, so node-to-node pairing matches them exactly."""

import numpy as np
import pytest

from lcpfric import fem
from lcpfric.errors import InputError

LINES = [0.0, 1.0, lambda y: 2.0 + 0.25 * y, 4.0]  # the third line is slanted
FRACTIONS = [2, [0.0, 0.3, 1.0], 3]
ROWS = np.linspace(0.0, 2.0, 5)


def test_elements_and_node_positions():
    m = fem.columns(LINES, FRACTIONS, ROWS, [(0, 0.0, 2.0), (2, 1.0, 2.0)])
    assert m.t.shape[1] == 2 * 4 + 3 * 2  # column 0 on every row, column 2 on two
    # column 2 (fractions 0, 1/3, 2/3, 1) between the slanted line x = 2 + y/4 and x = 4:
    # at y = 1.5 its nodes are 2.375 + f (4 − 2.375); nodes on the slant only where it is
    on_slant = np.isclose(m.p[0], 2.0 + 0.25 * m.p[1])
    assert set(np.round(m.p[1][on_slant], 12)) == {1.0, 1.5, 2.0}
    x = m.p[0][np.isclose(m.p[1], 1.5) & (m.p[0] > 2.0)]
    np.testing.assert_allclose(np.sort(x), 2.375 + np.arange(4) / 3 * (4 - 2.375))


def test_two_bodies_share_their_nodes_on_the_slanted_line():
    left = fem.columns(LINES, FRACTIONS, ROWS, [(0, 0.0, 2.0), (1, 0.0, 2.0)])
    right = fem.columns(LINES, FRACTIONS, ROWS, [(2, 0.5, 2.0)])
    on = [m.p[:, np.isclose(m.p[0], 2.0 + 0.25 * m.p[1])] for m in (left, right)]
    shared = on[0][:, on[0][1] >= 0.5 - 1e-12]
    np.testing.assert_array_equal(shared[:, np.argsort(shared[1])],
                                  on[1][:, np.argsort(on[1][1])])


@pytest.mark.parametrize("args, words", [
    ((LINES, FRACTIONS[:2], ROWS, [(0, 0.0, 2.0)]), "fraction lists"),
    ((LINES, [2, [0.0, 0.7, 0.5, 1.0], 3], ROWS, [(0, 0.0, 2.0)]), "rise from 0 to 1"),
    ((LINES, FRACTIONS, [0.0, 1.0, 0.5], [(0, 0.0, 1.0)]), "increasing heights"),
    (([0.0, 1.0, lambda y: 0.5 + 0 * y, 4.0], FRACTIONS, ROWS, [(0, 0.0, 2.0)]), "increase"),
    ((LINES, FRACTIONS, ROWS, [(1, 5.0, 6.0)]), "no element")])
def test_bad_grids_name_the_problem(args, words):
    with pytest.raises(InputError, match=words):
        fem.columns(*args)


def test_split_nests_the_refinement():
    s = fem.split([0.0, 1.0, 3.0], 3)
    np.testing.assert_allclose(s, [0, 1 / 3, 2 / 3, 1, 5 / 3, 7 / 3, 3])

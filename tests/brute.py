"""An independent reference: enumerate every complementary basis of a small LCP."""

from __future__ import annotations

import itertools

import numpy as np


def all_solutions(M, r, tol=1e-9):
    """Every basic solution ``w`` of ``z = M w + r`` over the 2ⁿ complementary bases
    (n ≤ 14), by dense solves independent of any backend."""
    M = np.asarray(M, float)
    r = np.asarray(r, float)
    n = r.size
    out = []
    for bits in itertools.product((False, True), repeat=n):
        b = np.array(bits)
        C = np.eye(n)
        C[:, b] = -M[:, b]
        if abs(np.linalg.det(C)) < 1e-12:
            continue
        x = np.linalg.solve(C, r)
        if x.min() >= -tol:
            out.append(np.where(b, x, 0.0))
    return out

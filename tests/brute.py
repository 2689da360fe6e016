"""Independent references: enumerate every complementary basis of a small LCP."""

from __future__ import annotations

import numpy as np

from lcpfric.layout import NodeStatus
from lcpfric.lcp import LCP
from lcpfric.solution import BackendResult, Status
from lcpfric.testing import complementary_bases


def all_solutions(M, r, tol=1e-9):
    """Every basic solution ``w`` of ``z = M w + r`` over the 2ⁿ complementary bases
    (n ≤ 14), by dense solves independent of any backend."""
    lcp = LCP(np.asarray(M, float), np.asarray(r, float))
    return [np.where(b, x, 0.0) for b, x in complementary_bases(lcp) if x.min() >= -tol]


def brute(lcp, *, tol, max_iter=None, warm_start=None):
    """Every complementary basis in turn (n ≤ 12): the first with x ≥ 0, else the one
    with the least negative basic value (round-off at degenerate points)."""
    best = None
    for b, x in complementary_bases(lcp):
        if best is None or x.min() > best[1].min():
            best = (b, x)
        if x.min() >= 0.0:
            break
    if best is not None and best[1].min() >= -1e-12 * max(1.0, np.abs(best[1]).max()):
        w, _ = lcp.point_from_basis(best[0], np.maximum(best[1], 0.0))
        return BackendResult(w=w, status=Status.SOLVED, basis=best[0])  # z = M w + r
    return BackendResult(w=np.zeros(lcp.n), status=Status.INFEASIBLE)


def independent_status(prob, sol, h, rel):
    """Node status from the forces alone, independent of the library's rule: open where P
    vanishes, slip where |D_T| exceeds ``rel`` times the increment's load displacement
    (``h`` times the load pattern: slip rates are of that order, round-off ≤ 1e-12)."""
    f = prob.forces(sol)
    big = rel * h * max(np.max(np.abs(prob.dF_n)), np.max(np.abs(prob.dF_t)),
                        np.max(np.abs(prob.dHF)) * np.max(np.abs(prob.B)) if prob.m else 0.0)
    out = []
    for P, DT in zip(f.P, f.D_T, strict=True):
        if P <= 1e-12 * max(1.0, np.max(f.P)):
            out.append(NodeStatus.OPEN)
        else:
            out.append(NodeStatus.SLIP_PLUS if DT > big else
                       NodeStatus.SLIP_MINUS if DT < -big else NodeStatus.STICK)
    return tuple(out)

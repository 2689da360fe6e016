"""The Lemke backend on an LCP whose ``M`` falls apart: the independent sub-problems solved
one by one (a pivot costs O(p²) in the size of the system it is made in)."""

from __future__ import annotations

import time

import numpy as np

from ..layout import Layout
from ..lcp import LCP
from ..solution import BackendResult, Status

# independent sub-problems are solved one by one from this n, when the largest is at most
# this fraction of n (a pivot costs O(p²), so then at least 4× less per pivot; below, the
# per-part overhead and the lost warm-start factor cost more: on the Siconos fc2d problem
# 00071, n = 267 in 13 parts, the largest 47 %, a split solve took 24 ms against 7.3 ms)
_SPLIT_FROM = 500
_SPLIT_GAIN = 0.5


def parts(lcp: LCP):
    """The index sets of the independent sub-problems (:func:`lcpfric.scaling.
    lcp_components`), when solving them one by one pays: a pivot costs O(p²) in the size of
    the system it is made in."""
    if lcp.n < _SPLIT_FROM:
        return None
    count, label = lcp.components
    if count < 2 or np.bincount(label).max() > _SPLIT_GAIN * lcp.n:
        return None
    order = np.argsort(label, kind="stable")
    return np.split(order, np.flatnonzero(np.diff(label[order])) + 1)


def sub_blocks(lcp: LCP, I: np.ndarray):
    """The layout of eq. (43) restricted to the indices ``I`` (sorted), when they hold
    whole nodes and whole pairs of rigid-body unknowns; None otherwise."""
    b = lcp.layout
    if b is None:
        return None
    parts = [I[(I >= s.start) & (I < s.stop)] - s.start
             for s in (b.P, b.T_plus, b.D_T_minus, b.q_plus, b.q_minus)]
    if not (np.array_equal(parts[0], parts[1]) and np.array_equal(parts[0], parts[2])
            and np.array_equal(parts[3], parts[4])):
        return None
    return Layout(parts[0].size, parts[3].size) if parts[0].size else None


def by_parts(lcp: LCP, parts, t0, opts, options, solve):
    """Each independent sub-problem solved on its own by ``solve`` (the backend's: cold, or
    from a crash basis), the answers put together; the first part that fails gives the
    status."""
    eq, pu = lcp.equilibration, lcp.pivot_units
    n = lcp.n
    w = np.zeros(n)
    basis = np.zeros(n, dtype=bool)
    status, msg, it = Status.SOLVED, "", 0
    counts: dict[str, int] = {}
    for j, I in enumerate(parts):
        left = opts["deadline"] - time.perf_counter()
        if left <= 0:
            status = status if status is not Status.SOLVED else Status.TIME_LIMIT
            msg = msg or f"time limit reached after {j} of {len(parts)} independent parts"
            break
        sub = LCP(lcp.M[np.ix_(I, I)], lcp.r[I], layout=sub_blocks(lcp, I))
        sub._shared["equilibration"] = eq.restricted(I)  # the same scales, not a new fit
        sub._shared["pivot_units"] = pu.restricted(I)
        sub._shared["units"] = lcp.units.restricted(I)  # judged in the whole one's units
        res = solve(sub, tol=opts["tol"], max_iter=opts["cap_iter"], time_limit=left,
                    **options)
        w[I] = res.w
        if res.basis is not None:
            basis[I] = res.basis
        it += int(res.iterations)
        counts[res.status.value] = counts.get(res.status.value, 0) + 1
        if res.status is not Status.SOLVED and status is Status.SOLVED:
            status, msg = res.status, f"independent part {j} (n = {I.size}): {res.message}"
    extras = {"warm_start": False, "reused_factor": False, "parts": len(parts),
              "largest_part": int(max(I.size for I in parts)), "part_status": counts}
    solved = status is Status.SOLVED
    return BackendResult(w=w, status=status, z=None, iterations=it,
                         solve_time=time.perf_counter() - t0,
                         basis=basis if solved else None, extras=extras, message=msg)

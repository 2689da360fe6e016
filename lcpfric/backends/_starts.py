"""The starts the Lemke backend tries in turn: a warm factor or basis, a cold run first
where that pays, the crash start, the pivoted-QR basis of the mixed LCP, cold, and cold
again with other covering vectors."""

from __future__ import annotations

import numpy as np

from ..lcp import LCP
from ._crash import crash
from ._kernel import auto
from ._scaling import _crash_basis, _Scaled, normalized, pivot_systems

# With the compiled loop a cold start pays below this n: measured on friction LCPs of eq.
# (43) (punch, studies/bench_lemke.py, ratios to one LU, default / cold): n = 6 9.6 / 4.1,
# 60 8.9 / 3.8, 300 7.7 / 6.3, 600 2.4 / 2.5, 1200 2.6 / 3.1, 2400 2.4 / 6.0; the crash's LUs
# cost more than the pivots they save until the pivots' O(p²) each add up
_COLD_BELOW = 600


def cold_first(lcp: LCP, engine: str, crash_start: bool, basis, d) -> int | None:
    """The pivot budget of a cold run tried before the crash start, or None (crash first).
    Only with the compiled loop, no rigid-body unknowns (whose mixed LCP starts from a basis
    with every ``q`` in it), below :data:`_COLD_BELOW`, no warm start nor covering given. The
    budget, n + 20 pivots, is above every cold run measured (≤ 0.63 n on the friction
    problems, 7 at n = 6), so it only cuts short a run that would go exponential (Murty's
    example), which the crash then settles."""
    if not crash_start or basis is not None or d is not None or lcp.n >= _COLD_BELOW:
        return None
    if lcp.layout is not None and lcp.layout.m:
        return None
    if engine == "numpy" or (engine == "auto" and auto() is None):
        return None
    return lcp.n + 20


def starts(lcp: LCP, basis, factor, scale: bool, mixed: bool, use_crash: bool, extras,
             restarts: int = 0, rng=None, cold_first: int | None = None):
    """(label, scaled system, starting basis, factor, pivot budget, covering) to try in
    turn: the mixed LCP with ``q`` free from the given basis, else from a crash basis; then
    the LCP as written, cold, and ``restarts`` times more with another covering vector.
    ``cold_first``: a pivot budget for a cold run before all of these (the crash is then
    computed only if that run fails)."""
    n, blocks = lcp.n, lcp.layout
    if cold_first is not None:
        yield "cold", pivot_systems(lcp, scale, mixed)[0], None, None, cold_first, None
    if factor is not None and factor.scaled is not None:
        yield "factor", factor_system(lcp, factor), reduce_basis(basis, factor.scaled,
                                                                 blocks), factor, None, None
    full, system = pivot_systems(lcp, scale, mixed)
    starts = [("basis", reduce_basis(basis, system, blocks), None, None)]
    if basis is None and use_crash:
        enough = max(8, n // 20)  # a near miss: used below this many infeasible values
        b, its, bad, block = crash(system, blocks, enough=enough)
        extras["crash"] = dict(iterations=its, solved=bad == 0, infeasible=bad,
                               updates=0 if block is None else block.updates)
        if b is not None and bad <= enough:
            # a near miss: Lemke from it, on a pivot budget (a far one costs more than cold),
            # with the inverse of its block when the crash holds it (no factorization)
            starts.append(("crash", b, 20 + 4 * bad, block))
    if system is not full:  # computed only if the starts before it fail
        starts.append(("qr-crash", lambda: _crash_basis(system, blocks), None, None))
    tried = []
    for label, b, budget, fac in starts:
        if callable(b):
            b = b()
        if b is not None and not any(np.array_equal(b, t) for t in tried):
            tried.append(b)
            yield label, system, b, fac, budget, None
    yield "cold", full, None, None, None, None
    for j in range(restarts):  # a ray proves nothing unless M is copositive-plus: other paths
        yield f"cold, covering {j + 2}", full, None, None, None, rng.uniform(1.0, 4.0, n)


def factor_system(lcp: LCP, factor) -> _Scaled:
    """The system a warm start from ``factor`` (a :class:`~lcpfric.backends._factor.
    LemkeFactor`) pivots on: the factor's scaled matrix with ``lcp``'s right-hand side,
    normalised (:func:`lcpfric.backends._scaling.normalized`)."""
    fs = factor.scaled
    keep = fs.keep if fs.keep is not None else slice(None)
    return normalized(_Scaled(fs.M, lcp.r[keep] / fs.dz, fs.dw, fs.dz, fs.keep, fs.free), lcp)


def reduce_basis(basis, sc: _Scaled, blocks):
    """A full-LCP basis restricted to the mixed system (None if some ``q`` is not basic)."""
    if basis is None or sc.keep is None:
        return basis
    b = basis[sc.keep].copy()
    q = blocks.q_plus
    b[q] = basis[q] | basis[blocks.q_minus]
    return b if b[q].all() else None

"""Lemke's complementary pivoting method, lexicographic, in a reduced revised form.

Method (Lemke 1965; Cottle, Pang & Stone, *The Linear Complementarity Problem*, §4.4): add an
artificial variable ``w0`` with covering vector ``d > 0``, ``z = M w + d w0 + r``; start from
``w = 0`` with ``w0`` just large enough to make ``z ≥ 0``, and pivot complementarily (the
complement of the variable that left enters next) until ``w0`` leaves the basis (a solution)
or the entering column has no blocking row (ray termination: the method stops without an
answer, which for a copositive-plus ``M`` proves the LCP infeasible).

Rules that matter on the LCPs of eq. (43):

* **Lexicographic ratio test.** Ties are broken by the rows of ``[x, C⁻¹]`` (``C`` the basis
  matrix), which keeps every basis lexicographically feasible. Among tied rows, pivots below
  a thousandth of the largest drop out first (that is where rounding lives).
* **The artificial variable leaves as soon as it ties**: the basis is then complementary and
  the point a solution; pivoting another tied variable out instead can run on to a false ray.
* **Rigid-body unknowns free** (``mixed=True``). In (43) the ``q−`` columns are the
  negatives of the ``q+`` columns, ``V− = −V+`` and ``V± = 0`` at every solution: degenerate
  by construction. The backend pivots instead on the mixed LCP with ``q`` free and ``V = 0``
  as equations (``q`` never blocks, so it never leaves), started from a basis where every
  ``q`` is basic (the given one, else a crash basis from a pivoted QR of the ``V`` rows). If
  that ends without a solution, it falls back to (43) as written, cold. ``extras["attempts"]``
  records what was tried.
* **Invariant to units** (``scale=True``). Positive diagonal scalings keep complementarity;
  the LCP of (43) in physical units mixes flexibilities ~1/E with the O(1) entries of the
  friction cone and the rigid-body rows. The backend pivots on ``M̃ = D_z⁻¹ M D_w`` in
  :attr:`LCP.pivot_units <lcpfric.LCP.pivot_units>` (the physical units of a contact
  problem, the covariant equilibration of :mod:`lcpfric.scaling` for another LCP, with
  every row's and column's largest entry 1), and the right-hand side of each connected
  component of ``M`` normalised to ``max |r̃| = 1``: the scaled problem, hence every pivot,
  tie and feasibility tolerance below, is the same in any units, and the covering vector
  is ``d̃ = 1`` in these units.

Representation (:mod:`lcpfric.backends._pivoting`). With ``X`` the basic variables whose
columns are not unit vectors and ``R`` the rows whose ``z_i`` is non-basic, ``C x = r``
reduces to the ``p × p`` system ``K x_X = r_R``; only ``K⁻¹`` is kept, updated per pivot in
O(p²) (column replaced, row replaced, bordered, deflated). Every ``check_every`` pivots the
drift ``‖K⁻¹K v − v‖`` is measured and ``K⁻¹`` rebuilt above ``refactor_tol``; basic values
are recomputed then and at the end (with one step of iterative refinement), and ``z = M w + r``
is recomputed by the certificate.

Warm start. From a complementary basis (booleans, True where ``w_i`` is basic) or a previous
:class:`~lcpfric.Solution`: if its basic values are non-negative it is the answer (no
pivot); otherwise Lemke starts from it with covering vector ``d = C·1``. A ``Solution`` from
this backend carries ``K⁻¹`` of its final basis in ``Solution.factor``; for an LCP with the
same ``M`` the warm start costs O(p²) and a few pivots, no factorization.

Crash start (``crash_start=True``). Without a warm start, a few block principal pivots
(:mod:`lcpfric.backends._crash`: an LU of the basic block each while bases change much, then
Schur-complement updates of its explicit inverse) guess a starting basis; Lemke then pivots
from it (often not at all), starting from the crash's inverse of its block when it holds
one (no factorization). ``extras["crash"]`` says how it went. With
``crash_start=False`` the method is Lemke's from ``w = 0``, pivot for pivot. With the
compiled loop and below n = 600 (no rigid-body unknowns) a cold run on a budget of n + 20
pivots comes first and the crash only if it fails: there the crash's LUs cost more than the
pivots they save (measured ratios in ``_COLD_BELOW``).

Restarts. Lemke's method can end on a ray although a solution exists unless ``M`` is
copositive-plus (Cottle, Pang & Stone, Thm 4.4.13), and the ``M`` of (43) is not for μ > 0.
A cold run that ends without a solution is repeated ``ray_restarts`` times (2) with another
covering vector (seeded by ``seed``), each a different path.

Engine (``engine="auto"``). The pivoting loop runs compiled by numba when it is installed
(``pip install 'lcpfric[fast]'``; :mod:`lcpfric.backends._kernel`), else in numpy
(:mod:`lcpfric.backends._pivoting`); ``"numba"`` or ``"numpy"`` chooses. Both take the same
pivots (``tests/test_kernel.py`` compares them with each other and with a textbook tableau).
The compiled loop saves the interpreter's 50–90 µs per pivot (3–5 µs per pivot remain at
n ≤ 150); at first use it costs a one-off compilation of about 6 s, cached on disk, and
then about 1 s per process to import numba and load it (``studies/bench_lemke.py``).

Native options: ``covering`` (``d``, in the units of the LCP as given; default: ones in the
scaled units; given, no restarts), ``ray_restarts`` (2), ``check_every`` (25), ``refactor_tol``
(1e-9), ``pivot_tol`` (1e-9: the smallest entry of the entering column, in the scaled
problem's units, that may block), ``artificial_leaves_on_tie`` (True; False shows what the
rule prevents), ``mixed`` (True), ``scale`` (True), ``blas_threads`` (1: every pivot is a
memory-bound BLAS-2 operation and a multi-threaded BLAS only adds synchronisation: 00727
measured 2.3× slower on a busy 2-core machine (:mod:`lcpfric.threads`); applied through
threadpoolctl when installed, n ≥ 200;
None leaves the BLAS alone). ``max_iter`` defaults to ``max(1000, 50 n)`` pivots;
``time_limit`` (seconds) stops the pivoting with ``Status.TIME_LIMIT`` (checked at every
pivot in numpy, every ``check_every`` pivots compiled, and between starts); ``engine``.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import scipy.linalg as sla

from ..errors import InputError
from ..layout import Layout
from ..lcp import LCP
from ..optional import check
from ..solution import BackendResult, Status
from ..threads import blas_limit
from ._crash import crash
from ._factor import LemkeFactor, warm_basis
from ._kernel import compiled
from ._pivoting import _run
from ._scaling import _crash_basis, _free_rigid_body, _Scaled, normalized

__all__ = ["solve", "LemkeFactor"]

_THREADS_FROM_N = 200  # below this size pinning costs more than it saves
# a run's end is polished (once more from its basis) unless its point passes the certificate
# at this fraction of the tolerance: the decision at tol then does not hang on round-off
_MARGIN = 0.01


def solve(
    lcp: LCP,
    *,
    tol: float = 1e-10,
    max_iter: int | None = None,
    warm_start: object = None,
    time_limit: float = math.inf,
    covering: np.ndarray | None = None,
    check_every: int = 25,
    refactor_tol: float = 1e-9,
    pivot_tol: float = 1e-9,
    seed: int = 0,
    artificial_leaves_on_tie: bool = True,
    blas_threads: int | None = 1,
    scale: bool = True,
    mixed: bool = True,
    crash_start: bool = True,
    ray_restarts: int = 2,
    engine: str = "auto",
) -> BackendResult:
    """Solve ``lcp`` by lexicographic Lemke (see the module docstring)."""
    t0 = time.perf_counter()
    n = lcp.n
    cap_iter = max(1000, 50 * n) if max_iter is None else int(max_iter)
    d = None if covering is None else np.asarray(covering, dtype=float)
    if d is not None and (d.shape != (n,) or not np.all(d > 0) or not np.all(np.isfinite(d))):
        raise InputError(f"covering: expected {n} positive finite entries")
    if engine not in ("auto", "numba", "numpy"):
        raise InputError(f"engine: expected 'auto', 'numba' or 'numpy', got {engine!r}")
    if engine == "numba" and compiled() is None:
        check("numba", "fast", "the compiled pivoting loop (engine='numba')")
    basis, factor = warm_basis(lcp, warm_start)
    rng = _LazyRng(seed)
    opts = dict(cap_iter=cap_iter, check_every=check_every, refactor_tol=refactor_tol,
                pivot_tol=pivot_tol, rng=rng, tol=tol, art_rule=artificial_leaves_on_tie,
                deadline=t0 + time_limit, engine=engine)
    opts["threads"] = blas_threads if n >= _THREADS_FROM_N else None
    if basis is None and d is None and scale:
        parts = _parts(lcp)
        if parts is not None:
            return _by_parts(lcp, parts, t0, opts, dict(
                check_every=check_every, refactor_tol=refactor_tol, pivot_tol=pivot_tol,
                seed=seed, artificial_leaves_on_tie=artificial_leaves_on_tie,
                blas_threads=blas_threads, mixed=mixed, crash_start=crash_start,
                ray_restarts=ray_restarts, engine=engine))
    try:
        sc, B, status, it, msg, extras, point = _attempts(
            lcp, basis, factor, d, scale, mixed, crash_start, opts, int(ray_restarts),
            _cold_first(lcp, engine, crash_start, basis, d))
    finally:
        rng.release()
    return _result(lcp, sc, B, status, it, msg, extras, t0, point)


# With the compiled loop a cold start pays below this n: measured on friction LCPs of eq.
# (43) (punch, studies/bench_lemke.py, ratios to one LU, default / cold): n = 6 9.6 / 4.1,
# 60 8.9 / 3.8, 300 7.7 / 6.3, 600 2.4 / 2.5, 1200 2.6 / 3.1, 2400 2.4 / 6.0; the crash's LUs
# cost more than the pivots they save until the pivots' O(p²) each add up
_COLD_BELOW = 600


def _cold_first(lcp: LCP, engine: str, crash_start: bool, basis, d) -> int | None:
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
    if engine == "numpy" or (engine == "auto" and compiled() is None):
        return None
    return lcp.n + 20


# independent sub-problems are solved one by one from this n, when the largest is at most
# this fraction of n (a pivot costs O(p²), so then at least 4× less per pivot; below, the
# per-part overhead and the lost warm-start factor cost more: on the Siconos fc2d problem
# 00071, n = 267 in 13 parts, the largest 47 %, a split solve took 24 ms against 7.3 ms)
_SPLIT_FROM = 500
_SPLIT_GAIN = 0.5


def _parts(lcp: LCP):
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


def _sub_blocks(lcp: LCP, I: np.ndarray):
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


def _by_parts(lcp: LCP, parts, t0, opts, options):
    """Each independent sub-problem solved on its own (cold, or from a crash basis), the
    answers put together; the first part that fails gives the status."""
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
        sub = LCP(lcp.M[np.ix_(I, I)], lcp.r[I], layout=_sub_blocks(lcp, I))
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


_IDLE = threading.local()  # per thread: seed -> (a generator not in use, its seeded state)


class _LazyRng:
    """``np.random.default_rng(seed)`` for one solve, made when first used (a run that never
    measures its drift, nor restarts, needs none): the same stream. Making a generator costs
    35 µs within a solve (10 alone); for an integer seed one is kept per thread and reset to
    its seeded state instead (1.5 µs), taken for one solve and given back by
    :meth:`release` (a solve within a solve makes its own)."""

    __slots__ = ("_seed", "_gen", "_state")

    def __init__(self, seed):
        self._seed, self._gen, self._state = seed, None, None

    def __getattr__(self, name):
        if self._gen is None:
            seed = self._seed
            if isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0:
                idle = _IDLE.__dict__.setdefault("generators", {})
                kept = idle.pop(seed, None)
                if kept is None:
                    gen = np.random.default_rng(seed)
                    kept = (gen, gen.bit_generator.state)
                else:
                    kept[0].bit_generator.state = kept[1]
                self._gen, self._state = kept
            else:
                self._gen = np.random.default_rng(seed)
        return getattr(self._gen, name)

    def release(self) -> None:
        """Give the generator back (the solve is over)."""
        if self._state is not None:
            _IDLE.__dict__.setdefault("generators", {})[self._seed] = (self._gen, self._state)
            self._gen = self._state = None


def _frozen(sc: _Scaled) -> _Scaled:
    for a in (sc.M, sc.r, sc.dw, sc.dz, sc.keep, sc.free):
        if a is not None:
            a.setflags(write=False)
    return sc


def _pivot_systems(lcp: LCP, scale: bool, mixed: bool):
    """``(full, system)``: the LCP in the units it is pivoted in and, with rigid-body
    unknowns, the mixed one (:func:`_free_rigid_body`); kept with the LCP (read-only), the
    scaled matrices with its ``M`` (every LCP of :meth:`~lcpfric.LCP.with_rhs` shares
    them)."""
    blocks = lcp.layout
    own = lcp.__dict__.setdefault("_own", {})
    key = ("lemke systems", scale, mixed)
    pu = lcp.pivot_units if scale else None
    hit = own.get(key)
    if hit is not None and hit[0] is pu:
        return hit[1], hit[2]
    n = lcp.n
    if scale:
        shared = lcp._shared.get("lemke scaled M")
        if shared is None or shared[0] is not pu:
            Ms = np.asfortranarray(pu.scaled(lcp.M))  # as the pivoting reads it: columns
            Ms.setflags(write=False)
            shared = lcp._shared["lemke scaled M"] = (pu, Ms, {})
        full = _frozen(normalized(_Scaled(shared[1], lcp.r / pu.dz, pu.dw, pu.dz), lcp))
    else:
        shared = None
        full = _frozen(_Scaled(lcp.M, lcp.r, np.ones(n), np.ones(n)))
    if mixed and blocks is not None and blocks.m:
        reduced = shared[2].get("mixed") if shared is not None else None
        system = _free_rigid_body(full, blocks, reduced)
        if shared is not None:
            shared[2]["mixed"] = system.M
        system = _frozen(system)
    else:
        system = full
    own[key] = (pu, full, system)
    return full, system


def _systems(lcp: LCP, basis, factor, scale: bool, mixed: bool, use_crash: bool, extras,
             restarts: int = 0, rng=None, cold_first: int | None = None):
    """(label, scaled system, starting basis, factor, pivot budget, covering) to try in
    turn: the mixed LCP with ``q`` free from the given basis, else from a crash basis; then
    the LCP as written, cold, and ``restarts`` times more with another covering vector.
    ``cold_first``: a pivot budget for a cold run before all of these (the crash is then
    computed only if that run fails)."""
    n, blocks = lcp.n, lcp.layout
    if cold_first is not None:
        yield "cold", _pivot_systems(lcp, scale, mixed)[0], None, None, cold_first, None
    if factor is not None and factor.scaled is not None:
        fs = factor.scaled
        keep = fs.keep if fs.keep is not None else slice(None)
        yield "factor", normalized(
            _Scaled(fs.M, lcp.r[keep] / fs.dz, fs.dw, fs.dz, fs.keep, fs.free), lcp
        ), _reduce(basis, fs, blocks), factor, None, None
    full, system = _pivot_systems(lcp, scale, mixed)
    starts = [("basis", _reduce(basis, system, blocks), None, None)]
    if basis is None and use_crash:
        b, its, bad, block = crash(system, blocks)
        extras["crash"] = dict(iterations=its, solved=bad == 0, infeasible=bad,
                               updates=0 if block is None else block.updates)
        if b is not None and bad <= max(8, n // 20):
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


def _reduce(basis, sc: _Scaled, blocks):
    """A full-LCP basis restricted to the mixed system (None if some ``q`` is not basic)."""
    if basis is None or sc.keep is None:
        return basis
    b = basis[sc.keep].copy()
    q = blocks.q_plus
    b[q] = basis[q] | basis[blocks.q_minus]
    return b if b[q].all() else None


def _attempts(lcp, basis, factor, d, scale, mixed, use_crash, opts, restarts=0,
              cold_first=None):
    """Lemke from each start of :func:`_systems` in turn, until one ends on a basis the
    certificate accepts, the starts run out or the time is up. Returns the system and the
    state of the last run, and its point when the certificate has judged it already."""
    extras = {"warm_start": basis is not None, "reused_factor": False, "attempts": []}
    it_total = 0
    last = None
    point = None
    systems = _systems(lcp, basis, factor, scale, mixed, use_crash, extras,
                       restarts if d is None else 0, opts["rng"], cold_first)
    cold_ended = None  # how a cold run ended: another one on the same path would end alike
    for label, sc, b, fac, budget, cover in systems:
        if label == "cold" and cold_ended is not None \
                and cold_ended is not Status.ITERATION_LIMIT:
            continue
        if last is not None and time.perf_counter() > opts["deadline"]:
            sc, B, _, _, point = last
            status, msg = Status.TIME_LIMIT, f"time limit reached after {it_total} pivots"
            break
        if cover is not None and cold_ended is not Status.RAY_TERMINATION:
            break  # restarts answer a cold ray only (not the work limit, nor a singular basis)
        from_factor = label == "factor"
        if cover is not None:
            dd = cover
        else:
            dd = np.ones(sc.n) if d is None else (d if sc.keep is None else d[sc.keep]) / sc.dz
        o = dict(opts)
        threads = o.pop("threads")
        if budget is not None:
            o["cap_iter"] = min(o["cap_iter"], budget)
        with blas_limit(threads):  # the pivots are BLAS-2; the crash's LUs are not pinned
            B, status, it, msg = _run(sc, basis=b, factor=fac, d=dd, **o)
            point = _holds(lcp, sc, B, _MARGIN * o["tol"]) if status is Status.SOLVED else None
            if status is Status.SOLVED and point is None:
                # an end infeasible by a little (the pivot tolerance lets a value whose rate
                # is below it drift, and a degenerate pivot decides on values that carry the
                # inverse's drift): Lemke once more from that very basis, on a budget
                extras["attempts"].append(dict(start=label, mixed=sc.keep is not None,
                                               status="short of the certificate's margin",
                                               pivots=it))
                it_total += it
                o2 = dict(o, cap_iter=min(o["cap_iter"], 20 + sc.n // 10), feas_tol=0.0)
                B2, status2, it, msg2 = _run(sc, basis=B.basis(), factor=None,
                                             d=np.ones(sc.n), **o2)
                label = "its final basis"
                if status2 is Status.SOLVED or not _holds(lcp, sc, B, o["tol"]):
                    B, status, msg = B2, status2, msg2
                if status is Status.SOLVED and not _holds(lcp, sc, B, o["tol"]):
                    status = Status.NUMERICAL_ERROR  # rejected: the next start
        it_total += it
        extras["attempts"].append(dict(start=label, mixed=sc.keep is not None,
                                       status=status.value, pivots=it))
        last = (sc, B, status, msg, point)
        if label == "cold":
            cold_ended = status
        if status in (Status.SOLVED, Status.TIME_LIMIT):
            extras["reused_factor"] = status is Status.SOLVED and from_factor
            break
    extras["restarted_cold"] = len(extras["attempts"]) > 1
    return sc, B, status, it_total, msg, extras, point


def _holds(lcp, sc, B, tol):
    """The final basis checked against the certificate of the LCP as given, and if it fails,
    again on a fresh ``K⁻¹``: the drift of the updated inverse can end a run on a basis that
    is infeasible by a little. A warm or crash start that still fails is followed by the
    next start; a cold run's point is left to the registry's certificate. Returns the point
    (:func:`_point`) that passed, or None."""
    point = _point(lcp, sc, B, True)
    if lcp.passes(point[0], None, tol):
        return point  # the common case: one residual, no refactorization
    try:
        B.refactor()
    except (np.linalg.LinAlgError, sla.LinAlgWarning, ValueError):
        return None
    point = _point(lcp, sc, B, True)
    return point if lcp.passes(point[0], None, tol) else None


def _point(lcp, sc, B, solved: bool):
    """``(w, basis)`` of the LCP as given, from the final state of a run on ``sc``."""
    wr = sc.dw * B.w()
    basis_r = B.basis()
    if solved:  # basic values are ≥ 0 up to round-off (free ones aside)
        wr = np.where(sc.free, wr, np.maximum(wr, 0.0)) if sc.free is not None else \
            np.maximum(wr, 0.0)
    if sc.keep is None:
        return wr, basis_r
    # back to (43): q = q+ − q−, with the one of the pair that is non-zero basic
    b = lcp.layout
    w = np.zeros(lcp.n)
    w[sc.keep] = wr
    q = wr[b.q_plus]
    w[b.q_plus], w[b.q_minus] = np.maximum(q, 0.0), np.maximum(-q, 0.0)
    basis = np.zeros(lcp.n, dtype=bool)
    basis[sc.keep] = basis_r
    # q+ or q− basic by the sign of q, as the layout's table has it (its node part unused)
    basis[b.rigid] = b.basis(np.zeros(b.k, dtype=np.int64), q_sign=q)[b.rigid]
    return w, basis


def _result(lcp, sc, B, status, it, msg, extras, t0, point=None):
    solved = status is Status.SOLVED
    w, basis = point if solved and point is not None else _point(lcp, sc, B, solved)
    if not solved:
        extras["artificial"] = B.artificial_value()
    p = B.p
    fac = None
    if solved:
        fac = LemkeFactor(lcp.M, B.xs[:p].copy(), B.rs[:p].copy(), B.Kinv.copy(), sc, basis,
                          lcp.layout)
    return BackendResult(
        w=w, status=status, z=None, iterations=it, solve_time=time.perf_counter() - t0,
        basis=basis if solved else None, extras=extras, message=msg,
        factor=fac,
    )

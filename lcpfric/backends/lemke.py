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
same ``M`` the warm start costs O(p²) and a few pivots, no factorization; where its basis
is the answer (no pivot), that is found without setting up a pivoting run (:func:`_at_once`).

Crash start (``crash_start=True``). Without a warm start, a few block principal pivots
(:mod:`lcpfric.backends._crash`: an LU of the basic block each while bases change much, then
Schur-complement updates of its explicit inverse) guess a starting basis; Lemke then pivots
from it (often not at all), starting from the crash's inverse of its block when it holds
one (no factorization). ``extras["crash"]`` says how it went. With
``crash_start=False`` the method is Lemke's from ``w = 0``, pivot for pivot. With the
compiled loop and below n = 600 (no rigid-body unknowns) a cold run on a budget of n + 20
pivots comes first and the crash only if it fails: there the crash's LUs cost more than the
pivots they save (the measured ratios are in :mod:`lcpfric.backends._starts`). That cold
run is made in one compiled call (:func:`_quick`), which saves the general path's per-run
set-up: the same pivots and answer, and where that call does not settle the problem the
general path starts over.

Restarts. Lemke's method can end on a ray although a solution exists unless ``M`` is
copositive-plus (Cottle, Pang & Stone, Thm 4.4.13), and the ``M`` of (43) is not for μ > 0.
A cold run that ends without a solution is repeated ``ray_restarts`` times (2) with another
covering vector (seeded by ``seed``), each a different path.

Engine (``engine="auto"``). The pivoting loop runs in numpy (:mod:`lcpfric.backends.
_pivoting`) or compiled by numba (``pip install 'lcpfric[fast]'``;
:mod:`lcpfric.backends._kernel`); ``"numba"`` or ``"numpy"`` chooses, and ``"auto"`` takes
the compiled loop once it is loaded, and loads it (numba installed) once the numpy loop has
spent 1 s pivoting in the process. Both take the same pivots (``tests/test_kernel.py``
compares them with each other and with a textbook tableau), so which one ran changes no
answer. The compiled loop saves the interpreter's 50–90 µs per pivot (a whole cold run in
it then takes about 1 µs per pivot at n = 60 and 9 µs at n = 300, on average over the run);
at first use it costs a one-off compilation of about 10 s, cached on disk, and then
0.5–0.8 s per process to import numba and load it (measured in a fresh interpreter that
has imported lcpfric): a process that pivots less than a second, such as one Example 1
history, never pays it.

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
import time

import numpy as np
import scipy.linalg as sla

from ..errors import InputError
from ..lcp import LCP
from ..optional import check
from ..solution import BackendResult, Status, made
from ..threads import blas_limit
from . import _kernel
from ._factor import LemkeFactor, warm_basis
from ._kernel import SOLVED, compiled
from ._parts import by_parts
from ._parts import parts as independent_parts
from ._pivoting import _BIG_AMONG_TIES, _TIE, _TIE_ABS, _run, basic_values, drift_of
from ._rng import LazyRng, seeded_normals
from ._scaling import _Scaled, scaled_matrix
from ._starts import cold_first, factor_system, starts

__all__ = ["solve", "LemkeFactor"]

_THREADS_FROM_N = 200  # below this size pinning costs more than it saves
# a run's end is polished (once more from its basis) unless its point passes the certificate
# at this fraction of the tolerance: the decision at tol then does not hang on round-off
_MARGIN = 0.01
# a cold run longer than one chunk is made in one compiled call (:func:`_quick`) only with
# more time than this left (the call checks no clock)
_QUICK_SECONDS = 1.0
_SOLVED = Status.SOLVED.value
_NO_DRAWS = np.zeros(0)  # the vectors of a run too short to check its drift (read-only, as
_NO_DRAWS.setflags(write=False)  # the kept normals are: one compiled variant for both)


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
    if factor is not None and d is None:
        done = _at_once(lcp, basis, factor, tol, seed, t0, blas_threads)
        if done is not None:
            return done
    parts = independent_parts(lcp) if basis is None and d is None and scale else None
    budget = cold_first(lcp, engine, crash_start, basis, d)
    if budget is not None and scale and parts is None:
        done = _quick(lcp, min(budget, cap_iter), check_every, refactor_tol, pivot_tol,
                      artificial_leaves_on_tie, tol, t0 + time_limit, seed, t0)
        if done is not None:
            return done
    rng = LazyRng(seed)
    opts = dict(cap_iter=cap_iter, check_every=check_every, refactor_tol=refactor_tol,
                pivot_tol=pivot_tol, rng=rng, tol=tol, art_rule=artificial_leaves_on_tie,
                deadline=t0 + time_limit, engine=engine)
    opts["threads"] = blas_threads if n >= _THREADS_FROM_N else None
    if parts is not None:
        return by_parts(lcp, parts, t0, opts, dict(
            check_every=check_every, refactor_tol=refactor_tol, pivot_tol=pivot_tol,
            seed=seed, artificial_leaves_on_tie=artificial_leaves_on_tie,
            blas_threads=blas_threads, mixed=mixed, crash_start=crash_start,
            ray_restarts=ray_restarts, engine=engine), solve)
    try:
        sc, B, status, it, msg, extras, point = _attempts(
            lcp, basis, factor, d, scale, mixed, crash_start, opts, int(ray_restarts),
            budget)
    finally:
        rng.release()
    return _result(lcp, sc, B, status, it, msg, extras, t0, point)


def _quick(lcp, budget, every, refactor_tol, pivot_tol, art_rule, tol, deadline, seed, t0):
    """The cold run that :func:`lcpfric.backends._starts.cold_first` puts first, in one
    compiled call (:func:`lcpfric.backends._kernel.cold`): the same pivots, drift checks,
    point and factor as that run in :func:`_attempts`, without the general path's per-run
    and per-chunk set-up in Python (with the compiled certificate, a solve of a dozen
    unknowns went from about 165 µs to 55, and to 45–50 with the records of its result made
    without their frozen ``__init__``, ``studies/bench_tiny.py``). It answers only
    when the run ends on a point that clears the certificate's margin; otherwise (a ray,
    the budget spent, a drift that needs a refactorization, a point short of the margin) it
    returns None and the general path starts over, at the cost of the pivots made here.
    The drift checks take their vectors from :func:`~lcpfric.backends._rng.seeded_normals`:
    those the solve's generator, still unused, would draw (an integer ``seed`` only). The
    call checks no clock: a run of more than one chunk is made here only with more than
    :data:`_QUICK_SECONDS` left (a cold run of 600 pivots at n = 599 takes about 60 ms)."""
    now = time.perf_counter()
    if now > deadline or lcp.n == 1:  # (n = 1: pivoted in numpy, see _pivoting._run)
        return None
    draws = budget >= every  # a drift check falls within the budget
    if draws and deadline - now < _QUICK_SECONDS:
        return None
    if draws:  # the vectors of the drift checks: at most n each, one per check
        normals = seeded_normals(seed, lcp.n * (budget // every))
        if normals is None:
            return None
    else:
        normals = _NO_DRAWS
    eq = lcp.pattern
    pu, Ms, _ = scaled_matrix(lcp)
    out, k, xs, rs, Kinv, wt, rt, level = _kernel.cold(
        Ms, lcp.r, pu.dz, eq.row_comp, eq.n_comp, budget, every, refactor_tol, normals,
        pivot_tol, bool(art_rule), _TIE, _TIE_ABS, _BIG_AMONG_TIES, tol)
    if out == SOLVED:
        if eq.n_comp == 1:
            dw, dz = pu.dw * level[0], pu.dz * level[0]
        else:
            dw, dz = pu.dw * level[eq.col_comp], pu.dz * level[eq.row_comp]
        w = dw * wt
        if lcp.passes(w, None, _MARGIN * tol):
            return _solved(lcp, w, xs, rs, Kinv, _Scaled(Ms, rt, dw, dz), "cold", k, t0)
    return None


def _at_once(lcp, basis, factor, tol, seed, t0, threads):
    """A warm start from a :class:`LemkeFactor` whose basis is the answer for ``lcp``'s
    right-hand side, with no pivot: the first start of :func:`_attempts` (``"factor"``,
    :func:`lcpfric.backends._pivoting._start_from`), its values, drift check (on the
    normals the solve's generator, still unused, would draw:
    :func:`~lcpfric.backends._rng.seeded_normals`), feasibility and margin, and the same
    point and factor, without setting up a pivoting run (at n = 60, the general path's
    warm re-solve with no pivot cost more than its cold solve). None, and the general path
    takes over from the start, where that start would pivot, refactor or fail the margin,
    and for the factor of a mixed LCP or of a crash start (its LU only)."""
    fs = factor.scaled
    if fs is None or fs.keep is not None or factor.pending:
        return None
    xs, rs = factor.xs, factor.rs
    idx = np.flatnonzero(basis)
    p = idx.size
    normals = seeded_normals(seed, p)
    if (normals is None or not p or not np.array_equal(np.sort(xs), idx)
            or not np.array_equal(np.sort(rs), idx)):
        return None
    sc = factor_system(lcp, factor)
    n = sc.n
    with blas_limit(threads if n >= _THREADS_FROM_N else None):
        AX = np.empty((n, p), order="F")  # as the pivoting keeps the basic columns
        AX[:] = -sc.M[:, xs]
        Kinv = np.array(factor.Kinv, dtype=float)
        xX, z = basic_values(Kinv.__matmul__, AX, rs, sc.r)
        if not drift_of(Kinv.__matmul__, AX, rs, normals[:p]) < 1e-8:
            return None
        feas = tol * max(1.0, float(np.max(np.abs(sc.r))))
        z_basic = np.ones(n, dtype=bool)
        z_basic[rs] = False
        if not (xX.min() >= -feas and z[z_basic].min(initial=np.inf) >= -feas):
            return None
        w = np.zeros(n)
        w[xs] = xX
        w = np.maximum(sc.dw * w, 0.0)
        if not lcp.passes(w, None, _MARGIN * tol):
            return None
    return _solved(lcp, w, xs.copy(), rs.copy(), Kinv, sc, "factor", 0, t0)


def _solved(lcp, w, xs, rs, Kinv, sc, start, pivots, t0) -> BackendResult:
    """The result of a shortcut (:func:`_quick`, :func:`_at_once`) whose one start, ``start``
    (``"cold"`` or ``"factor"``), ended on ``w``: the extras and factor :func:`_attempts`
    and :func:`_result` give that start."""
    basis = np.zeros(lcp.n, dtype=bool)
    basis[xs] = True
    warm = start == "factor"
    extras = {"warm_start": warm, "reused_factor": warm, "restarted_cold": False,
              "attempts": [{"start": start, "mixed": False, "status": _SOLVED,
                            "pivots": pivots}]}
    factor = made(LemkeFactor, {"M": lcp.M, "xs": xs, "rs": rs, "inverse": Kinv, "scaled": sc,
                                "basis": basis, "layout": lcp.layout, "lu": None})
    return made(BackendResult, {"w": w, "status": Status.SOLVED, "z": None,
                                "iterations": pivots, "solve_time": time.perf_counter() - t0,
                                "basis": basis, "extras": extras, "message": "",
                                "factor": factor})


def _attempts(lcp, basis, factor, d, scale, mixed, use_crash, opts, restarts=0,
              cold_first=None):
    """Lemke from each start of :func:`_systems` in turn, until one ends on a basis the
    certificate accepts, the starts run out or the time is up. Returns the system and the
    state of the last run, and its point when the certificate has judged it already."""
    extras = {"warm_start": basis is not None, "reused_factor": False, "attempts": []}
    it_total = 0
    last = None
    point = None
    systems = starts(lcp, basis, factor, scale, mixed, use_crash, extras,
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
        if B.pending is not None:  # a crash start that needed no pivot: its LU is the factor
            fac = LemkeFactor(lcp.M, B.xs[:p].copy(), B.rs[:p].copy(), None, sc, basis,
                              lcp.layout, lu=B.pending.lu)
        else:
            fac = LemkeFactor(lcp.M, B.xs[:p].copy(), B.rs[:p].copy(), B.Kinv.copy(), sc,
                              basis, lcp.layout)
    return BackendResult(
        w=w, status=status, z=None, iterations=it, solve_time=time.perf_counter() - t0,
        basis=basis if solved else None, extras=extras, message=msg,
        factor=fac,
    )

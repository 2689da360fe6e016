"""Work against precision: every backend and formulation along a tolerance ladder.

Every installed backend (``lcpfric.available_backends()``) and, for the QP backends, every
formulation ("tresca", "saxce", "direct") is run at each certificate tolerance of ``TOLS``
(1e-2 … 1e-12). The tolerance is passed as ``tol=`` and no ``accuracy=``, so a QP backend's
inner tolerance is ``tol`` itself (:mod:`lcpfric.backends.qp`), which each solver receives
as its own settings through the table of :mod:`lcpfric.backends.native` (floored there: OSQP
and SCS at 1e-9, Clarabel and HiGHS at 1e-10, ProxQP at 1e-12). The row records the inner
tolerance the result reports (``extras["eps"]``) and the native settings the table makes of
it (``native``).

Problems (``PROBLEMS``):

* Example 1 (the layer on a half-plane, ``lcpfric.scenes.layer.layer(refine=1)`` and
  ``refine=2``): the LCP its history solves first, the preload ``problem.lcp(None, 0)`` (at
  ``λ = history.start = 0``, :func:`lcpfric.stepping.follow`), and ``problem.lcp(None, λ₁)``,
  the whole first loading ``0 → λ₁`` in one increment (with slip);
* the friction LCPs of eq. (43) of a rigid punch, k = 20, 100, 400 contacts
  (``studies/bench_lemke.py::punch_problem``);
* the Siconos fc2d problems of ``lcpfric.io.data_dir()/"fc2d"`` with n ≤ 1200.

Per (problem, backend, formulation, tol): the library's ``found`` and status, the
certificate measure (``sol.residuals.relative``), the relative force error
``‖F − F_ref‖∞ / ‖F_ref‖∞`` over ``F = (P, S_T)`` (``layout.forces``) against Lemke solved at
1e-12 in the same process (once per problem and process), and an independent check written
here (:func:`independent_check`, not the library's certificate). A row the library calls
found and the check rejects is "found but wrong". Times (``time.perf_counter``): the whole
``lcpfric.solve`` call (certificate included) and, where the result reports them
(``Solution.solve_time`` a dict: the QP backends), its setup and solve parts; each the
minimum over ``REPEATS`` = 3 runs, except that a solve whose first run takes ``ONCE_ABOVE``
= 0.1 s or more is timed once (``repeats`` says which): three runs of every slow solve
would take the default grid past 20 minutes here. Every case runs on one BLAS thread. The
library's time limit is ``TIME_LIMIT`` = 5 s per solve. "direct" is nonconvex at μ > 0,
which every problem here has: it runs at ``DIRECT_TOLS`` (1e-2 and the default 1e-10)
only, once, with a time limit of 0.5 s (the library refuses it as nonconvex before any
solver runs; the row's outcome, not its time, is the point).

Headline, Example 1 (paper mesh): ``lcpfric.scenes.layer.run(scene, backend, tol=...,
formulation=...)`` (tresca and saxce: direct is
nonconvex here) over the whole history ``0 → λ₁ → −λ₁ → λ₁`` at each tolerance of the
ladder, its events compared with Lemke's (at 1e-12, same process) by
``history_agreement.compare``; the whole-history wall time (minimum of 3 runs) over Lemke's
(minimum of 3, in the same case).

Every failure (an exception, the library's time limit, a nonconvex refusal, a QP solve's
process killed after ``SOLVE_SECONDS`` = 20 s (``DIRECT_SECONDS`` = 3 s for "direct"), an
alarm after as long around a Lemke solve or a history) is the row's outcome, never the
study's crash. A QP backend's solves run in a forked child process (:func:`_in_child`):
an alarm cannot stop a solver inside native code.

Run: ``lcpfric study work_precision`` (2094 cases with the ten backends installed here;
17 min 42 s wall serially, measured with ``time`` on a 2-core machine shared with other
work), or ``python studies/work_precision.py [--quick]`` (a tiny grid, a subset of the
default one). Results: ``studies/results/work_precision.{jsonl,csv,md,png}``;
``lcpfric study work_precision --report`` rebuilds the table, the report and the figure from
the journal alone.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import os
import sys
import time
import warnings

import numpy as np

import lcpfric
from lcpfric.backends import capabilities
from lcpfric.backends.native import tol_floor, tolerances
from lcpfric.study import Study, run_study
from lcpfric.testing import time_limit
from lcpfric.threads import blas_limit

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from bench_lemke import punch_problem  # noqa: E402
from history_agreement import compare, events  # noqa: E402
from work_precision_report import (  # noqa: E402
    EX1_HISTORY,
    FORMULATIONS,
    TOLS,
    group_of,
    report,
)

OUT = os.path.join(HERE, "results")
REF_TOL = 1e-12  # Lemke's reference
REPEATS = 3
ONCE_ABOVE = 0.1  # seconds: a solve this slow is timed once
TIME_LIMIT = 5.0  # the library's time limit per solve (seconds)
#: "direct" is nonconvex at μ > 0, which every problem here has: the library refuses it
#: before any solver runs (a solver given it ran to its own limits: OSQP's 100 000
#: iterations, 2–3 s on Example 1), so a short limit; the outcome is what those rows measure
DIRECT_TIME_LIMIT = 0.5
#: ... and only at the loosest tolerance and the library's default: its outcome does not
#: follow the tolerance (measured on Example 1 and the punch, k = 20, at all six), and at six
#: it took half the default run's time
DIRECT_TOLS = (1e-2, 1e-10)
SOLVE_SECONDS = 20  # the alarm around one solve or one history (seconds); direct: 3
DIRECT_SECONDS = 3
SICONOS_MAX_N = 1200


def _siconos_files() -> list[str]:
    d = lcpfric.io.data_dir() / "fc2d"
    if not d.is_dir():
        return []
    out = []
    for f in sorted(d.glob("*.dat")):
        p = lcpfric.io.read_siconos(f)
        if p.lcp().n <= SICONOS_MAX_N:
            out.append(f.stem)
    return out


def _example1(refine: int, at_lambda1: bool):
    def build():
        from lcpfric.scenes.layer import layer
        sc = layer(refine=refine)
        lam = sc.params["lambda1"] if at_lambda1 else float(sc.history.knots[0])
        return sc.problem.lcp(None, lam)
    return build


@functools.cache
def problems() -> dict:
    """name → builder of its LCP (the names carry the group: ``group_of``)."""
    out = {}
    for r in (1, 2):
        out[f"Example 1, refine {r}, preload"] = _example1(r, False)
        out[f"Example 1, refine {r}, 0 → λ₁"] = _example1(r, True)
    for k in (20, 100, 400):
        out[f"punch k={k}"] = functools.partial(lambda k: punch_problem(k).lcp(), k)
    for stem in _siconos_files():
        out[f"fc2d {stem}"] = functools.partial(
            lambda s: lcpfric.io.read_siconos(lcpfric.io.data_dir() / "fc2d" / f"{s}.dat")
            .lcp(), stem)
    return out


def settings(backends=None) -> list[tuple[str, str]]:
    """(backend, formulation) pairs: a backend without formulations (Lemke) once, every QP
    backend (one that takes ``accuracy=``) with each formulation."""
    out = []
    for b in lcpfric.available_backends() if backends is None else backends:
        out += [(b, f) for f in FORMULATIONS] if capabilities(b).accuracy else [(b, "")]
    return out


def cases(quick: bool = False) -> list[dict]:
    if quick:
        probs = ["Example 1, refine 1, preload", "punch k=20"]
        sets = [s for s in settings() if s[0] in ("lemke", "osqp")
                and s[1] in ("", "tresca", "direct")]
        tols = (1e-2, 1e-8)
    else:
        probs, sets, tols = list(problems()), settings(), TOLS
    out = [dict(kind="solve", problem=p, backend=b, formulation=f, tol=t)
           for p in probs for b, f in sets
           for t in (tols if f != "direct" else [t for t in tols if t in DIRECT_TOLS])]
    hist = [s for s in sets if s[1] != "direct"]  # direct: nonconvex at μ > 0 (the rows)
    out += [dict(kind="history", problem=EX1_HISTORY, backend=b, formulation=f, tol=t)
            for b, f in hist for t in tols]
    return out


# ------------------------------------------------------------------ one solve
@functools.cache
def lcp_of(name: str):
    return problems()[name]()


def forces(lcp, w, z) -> np.ndarray:
    f = lcp.layout.forces(np.asarray(w), np.asarray(z))
    return np.concatenate([f.P, f.S_T])


@functools.cache
def reference(name: str):
    """Lemke at ``REF_TOL`` on problem ``name``, once per process: (solution, F_ref)."""
    lcp = lcp_of(name)
    sol = lcpfric.solve(lcp, "lemke", tol=REF_TOL)
    return sol, forces(lcp, sol.w, sol.z)


def independent_check(M: np.ndarray, r: np.ndarray, w: np.ndarray) -> dict:
    """The largest violation of ``w ≥ 0``, ``z ≥ 0`` and ``min(w, z) = 0`` with
    ``z = M w + r`` computed here, relative to the problem's own scale
    ``S = ‖M‖∞ ‖w‖∞ + ‖r‖∞`` (a bound on every ``|z_i|``); a ``w`` entry is measured by
    what it can contribute to ``z``, ``‖M‖∞ |w_j|``. Nothing of the library's certificate
    (its row and column scales, its units) is used."""
    w = np.asarray(w, dtype=float)
    if not np.all(np.isfinite(w)):
        return dict(indep=math.inf, indep_w=math.inf, indep_z=math.inf, indep_c=math.inf)
    z = M @ w + r
    Mn = float(np.max(np.sum(np.abs(M), axis=1)))
    S = Mn * float(np.max(np.abs(w), initial=0.0)) + float(np.max(np.abs(r), initial=0.0))
    if S == 0.0:
        return dict(indep=0.0, indep_w=0.0, indep_z=0.0, indep_c=0.0)
    vw = Mn * max(0.0, -float(np.min(w, initial=0.0))) / S
    vz = max(0.0, -float(np.min(z, initial=0.0))) / S
    vc = float(np.max(np.abs(np.minimum(Mn * w, z)), initial=0.0)) / S
    return dict(indep=max(vw, vz, vc), indep_w=vw, indep_z=vz, indep_c=vc)


def _native_solver(backend: str) -> str | None:
    if backend.startswith(lcpfric.backends.QPSOLVERS_PREFIX):
        return backend[len(lcpfric.backends.QPSOLVERS_PREFIX):]
    return {"osqp": "osqp", "clarabel": "clarabel", "proxqp": "proxqp",
            "cvxpy": "clarabel"}.get(backend)  # cvxpy: its default solver


def _timed(lcp, backend, tol, opts):
    limit = DIRECT_TIME_LIMIT if opts.get("formulation") == "direct" else TIME_LIMIT
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = lcpfric.solve(lcp, backend, tol=tol, time_limit=limit, **opts)
    return sol, time.perf_counter() - t0


def _parts(sol) -> tuple[float | None, float | None]:
    st = sol.solve_time
    if isinstance(st, dict):
        return float(st.get("setup", math.nan)), float(st.get("solve", math.nan))
    return None, None


def _iterations(sol) -> dict:
    it = sol.iterations
    if isinstance(it, dict):
        return dict(outer_it=it.get("outer"), inner_it=it.get("inner"))
    return dict(pivots=int(it))


def _in_child(fn, seconds: float):
    """``fn()`` in a forked child process, killed after ``seconds`` (an alarm cannot stop a
    solver inside native code: qpsolvers' ProxQP has no time limit, and one such solve of
    Example 1 ran 11 s past a 5 s alarm). Returns ``fn()``'s value, or raises
    ``TimeoutError``."""
    import multiprocessing as mp

    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)

    def child():
        try:
            send.send(("ok", fn()))
        except BaseException as exc:  # sent back as text (not every exception pickles)
            send.send(("raised", f"{type(exc).__name__}: {exc}"))

    p = ctx.Process(target=child, daemon=True)
    p.start()
    send.close()
    try:
        if not recv.poll(seconds):
            raise TimeoutError(f"no result in {seconds:g} s (killed)")
        kind, value = recv.recv()
    except EOFError:
        raise RuntimeError(f"the solving process died (exit code {p.exitcode})") from None
    finally:
        if p.is_alive():
            p.kill()
        p.join()
        recv.close()
    if kind == "raised":
        raise Raised(value)
    return value


class Raised(Exception):
    """An exception of the child process, as its text."""


def solve_case(case: dict) -> dict:
    name, backend, form, tol = case["problem"], case["backend"], case["formulation"], \
        case["tol"]
    lcp = lcp_of(name)
    ref, F_ref = reference(name)
    row = dict(group=group_of(name), n=lcp.n, k=lcp.layout.k, ref_found=ref.found,
               ref_cert=float(ref.residuals.relative))
    opts = dict(formulation=form) if form else {}
    def measured() -> dict:  # the runs and the row (plain values: it crosses a pipe)
        sol, wall = _timed(lcp, backend, tol, opts)
        walls, parts = [wall], [_parts(sol)]
        if wall < ONCE_ABOVE and form != "direct":  # direct: the outcome, not the time
            for _ in range(REPEATS - 1):
                s, t = _timed(lcp, backend, tol, opts)
                walls.append(t)
                parts.append(_parts(s))
        return _row(lcp, F_ref, backend, tol, sol, walls, parts)

    try:
        seconds = DIRECT_SECONDS if form == "direct" else SOLVE_SECONDS
        if backend == "lemke":
            with time_limit(seconds):
                return row | measured()
        return row | _in_child(measured, seconds)  # QP backends: a process that can be killed
    except TimeoutError as exc:
        return row | dict(outcome="time limit", message=f"stopped: {exc}")
    except Raised as exc:
        return row | dict(outcome="raised", message=str(exc)[:300])
    except Exception as exc:  # a backend's exception is a recorded outcome
        return row | dict(outcome="raised", message=f"{type(exc).__name__}: {exc}"[:300])


def _row(lcp, F_ref, backend, tol, sol, walls, parts) -> dict:
    setups = [p[0] for p in parts if p[0] is not None]
    solves = [p[1] for p in parts if p[1] is not None]
    chk = independent_check(lcp.M, lcp.r, sol.w)
    F = forces(lcp, sol.w, sol.z)
    scale = float(np.max(np.abs(F_ref), initial=0.0))
    err = float(np.max(np.abs(F - F_ref), initial=0.0))
    eps = sol.extras.get("eps")
    solver = _native_solver(backend)
    native = tolerances(solver, eps) if solver and eps is not None else {}
    floor = tol_floor(solver) if solver else None
    native_eps = max(float(eps), floor or 0.0) if eps is not None else None
    ok = chk["indep"] <= CHECK_FACTOR * tol
    outcome = ("found" if ok else "found but wrong") if sol.found else "not found"
    return chk | _iterations(sol) | dict(
        outcome=outcome, found=bool(sol.found), sol_status=str(sol.status),
        message=sol.message[:300], cert=float(sol.residuals.relative),
        natural=float(sol.residuals.natural), indep_pass=bool(ok),
        force_err=err / scale if scale > 0 else err, force_scale=scale,
        eps=eps, native_eps=native_eps, native=json.dumps(native, sort_keys=True),
        polished=sol.extras.get("polished"), native_status=str(sol.extras.get(
            "native_status", sol.extras.get("backend_status", ""))),
        repeats=len(walls), wall_s=min(walls), setup_s=min(setups) if setups else None,
        solve_s=min(solves) if solves else None)


#: How far above the certificate tolerance the independent check may be before a certified
#: row counts as wrong. The certificate bounds each ``z_i`` (and ``min(w, z)``) by ``tol``
#: times its row's scale ``max(s_z,i, T_i)``, ``T_i = Σ_j |M_ij||w_j| + |r_i| ≤ S``; the
#: problem scale ``s_z,i`` (σ times the row's unit) can exceed ``S`` where the units of the
#: rows differ (displacements against forces), by at most the spread of those units. 10:
#: the measured worst ratio of the check to the certificate measure on certified rows of
#: this study (the report gives it) is far below.
CHECK_FACTOR = 10.0


# ------------------------------------------------------------------ one history
def _history(backend: str, form: str, tol: float):
    from lcpfric.scenes.layer import layer, run
    opts = dict(formulation=form) if form else {}
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        path = run(layer(), backend, tol=tol, **opts).path
    return path, time.perf_counter() - t0


def _min_wall(backend, form, tol):
    path, best = _history(backend, form, tol)
    for _ in range(REPEATS - 1):
        best = min(best, _history(backend, form, tol)[1])
    return path, best


def history_case(case: dict) -> dict:
    backend, form, tol = case["backend"], case["formulation"], case["tol"]
    ref, ref_s = _min_wall("lemke", "", REF_TOL)
    row = dict(group="Example 1 history", ref_events=len(events(ref)),
               ref_steps=len(ref.steps), ref_wall_s=ref_s,
               amplitude=max(abs(s.load) for s in ref.steps))
    try:
        with time_limit(SOLVE_SECONDS):
            path, wall = _history(backend, form, tol)
            if not path.complete:
                raise RuntimeError(f"path ended early: {path.failure or path.stopped}")
            if wall < ONCE_ABOVE:
                for _ in range(REPEATS - 1):
                    wall = min(wall, _history(backend, form, tol)[1])
    except TimeoutError as exc:
        return row | dict(outcome="time limit", message=f"alarm: {exc}")
    except Exception as exc:  # SolveFailed and anything else: the row's outcome
        return row | dict(outcome="failed", message=f"{type(exc).__name__}: {exc}"[:300])
    c = compare(ref, path)
    return row | dict(outcome=c["outcome"], message="", events=c["events"],
                      missed=c["missed"], spurious=c["spurious"],
                      max_dlambda_rel=c["max_dlambda_rel"], steps=c["steps"],
                      wall_s=wall, time_ratio=wall / ref_s if ref_s > 0 else None)


def run_case(case: dict) -> dict:
    """One case, on one BLAS thread (the dense work here is small and BLAS-2 bound: on this
    busy 2-core machine two threads made a Lemke solve of Example 1 vary 2–27 ms)."""
    with blas_limit(1):
        return solve_case(case) if case["kind"] == "solve" else history_case(case)


STUDY = Study("work_precision", cases, run_case, report,
              description="Every backend and formulation along a tolerance ladder: force "
                          "error against Lemke, an independent check, time.")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a tiny grid (a subset of the "
                    "default one)")
    ap.add_argument("--out", default=OUT, help="results directory (default: %(default)s)")
    args = ap.parse_args(argv)
    png = os.path.join(args.out, "work_precision.png")
    study = Study("work_precision", cases(args.quick), run_case,
                  lambda df: report(df, png), description=STUDY.description)
    print(run_study(study, args.out).report.read_text())


if __name__ == "__main__":
    main()

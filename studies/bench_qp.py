"""QP backends against Lemke: time and force error on random friction problems, k = 20 … 400.

Run: ``python studies/bench_qp.py [--sizes 20 100 400] [--repeat 3] [--out DIR]``: prints
the table; with ``--out`` also writes ``DIR/bench_qp.csv`` (one row per problem, backend,
setting and formulation) and ``DIR/bench_qp.md`` (the committed ones are in
``studies/results``).

Problems: :func:`lcpfric.testing.random_friction_problem` with μ = 0.3, held (m = 0) and with
one rigid body (m = 1), given a tangential load pattern so that a second load step exists.
For the native backends (osqp, clarabel, proxqp), every accuracy setting (``low``,
``default``, ``high`` of :data:`lcpfric.backends.qp.ACCURACY`) and formulation (``tresca``,
``saxce``); for cvxpy and the ``qpsolvers:*`` backends (which rebuild the solver on every
call) ``default``/``tresca`` at k ≤ 100 only:

* ``cold``: the solve of the first step from scratch (median of ``--repeat``);
* ``warm``: the next load step, warm-started from the previous ``Solution`` (QP backends reuse
  their native solver; Lemke restarts from its basis);
* ``force error``: ``max|F − F_lemke| / max(1, max|F_lemke|)`` on ``F = (P, S_T)``;

each time as a ratio to Lemke's, measured in the same run just before each backend's runs,
on the same problem.
The certificate tolerance is the setting's inner tolerance (at least 1e-10); the basis polish
is on (the default).
"""

from __future__ import annotations

import argparse
import csv
import platform
import time

import numpy as np
from benchtools import out_option

import lcpfric
from lcpfric.backends.qp import ACCURACY
from lcpfric.testing import random_friction_problem

FIELDS = ("B_nn", "B_nt", "B_tn", "B_tt", "mu", "beta", "F_n", "F_t", "A_n", "A_t", "HF")


def problem(k: int, m: int) -> lcpfric.ContactProblem:
    p = random_friction_problem(k, 0.3, m=m, seed=0)
    fields = {f: getattr(p, f) for f in FIELDS if m or f not in ("A_n", "A_t", "HF")}
    return lcpfric.ContactProblem(**fields, dF_t=0.05 * np.ones(k), name=p.name)


def forces(prob, sol):
    f = prob.forces(sol)
    return np.concatenate([f.P, f.S_T])


def measure(prob, backend, repeat, **opts):
    """(cold time, warm time, first solution, second solution), medians of ``repeat``.

    Each repeat solves the first step anew and warm-starts the second from that solution:
    a QP backend's native solver is mutated by the warm solve, so re-using one first
    solution for several warm solves would time a problem already solved.
    """
    lcp0, lcp1 = prob.lcp(None, 0.0), prob.lcp(None, 1.0)
    tol = max(ACCURACY.get(opts.get("accuracy"), 1e-10), 1e-10)
    cold, warm = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        s0 = lcpfric.solve(lcp0, backend, tol=tol, **opts)
        t1 = time.perf_counter()
        s1 = lcpfric.solve(lcp1, backend, tol=tol, warm_start=s0, **opts)
        t2 = time.perf_counter()
        cold.append(t1 - t0)
        warm.append(t2 - t1)
    return float(np.median(cold)), float(np.median(warm)), s0, s1


NATIVE = ("osqp", "clarabel", "proxqp")  # the full grid; the others: default, k ≤ 100


def grid(backend, k):
    if backend in NATIVE:
        return [(a, f) for a in ("low", "default", "high") for f in ("tresca", "saxce")]
    return [("default", "tresca")] if k <= 100 else []


def run(sizes, repeat, backends):
    rows = []
    for k in sizes:
        for m in (0, 1):
            prob = problem(k, m)
            rep = repeat if k < 400 else 1
            measure(prob, "lemke", 1)  # first-call costs (imports, caches) out of the way
            for backend in backends:
                # Lemke interleaved: timed again before each backend's runs
                lc, lw, l0, l1 = measure(prob, "lemke", rep)
                for acc, form in grid(backend, k):
                    c, w, s0, s1 = measure(prob, backend, rep, accuracy=acc,
                                           formulation=form)
                    F0 = forces(prob, l0)
                    err = float(np.max(np.abs(forces(prob, s0) - F0))
                                / max(1.0, np.max(np.abs(F0))))
                    rows.append(dict(
                        k=k, m=m, backend=backend, accuracy=acc, formulation=form,
                        found=s0.found, found_warm=s1.found,
                        natural=s0.residuals.natural, force_error=err,
                        outer=s0.iterations["outer"], polished=s0.extras["polished"],
                        t_lemke=lc, t_cold=c, cold_ratio=c / lc,
                        t_lemke_warm=lw, t_warm=w, warm_ratio=w / lw))
                    r = rows[-1]
                    print(f"k={k:4d} m={m} {backend:20s} {acc:8s} {form:7s} "
                          f"found={r['found']!s:5s} err={err:.1e} "
                          f"cold×{r['cold_ratio']:.2f} warm×{r['warm_ratio']:.2f} "
                          f"(lemke {lc * 1e3:.1f} ms)", flush=True)
    return rows


def markdown(rows) -> str:
    head = ("| k | m | backend | accuracy | formulation | found | force error | outer | "
            "cold / Lemke | warm / Lemke | Lemke cold ms |")
    out = [head, "|" + "---|" * 11]
    for r in rows:
        out.append(
            f"| {r['k']} | {r['m']} | {r['backend']} | {r['accuracy']} | {r['formulation']} "
            f"| {'yes' if r['found'] else 'no'} | {r['force_error']:.1e} | {r['outer']} | "
            f"{r['cold_ratio']:.2f} | {r['warm_ratio']:.2f} | {r['t_lemke'] * 1e3:.1f} |")
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 100, 400])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--backends", nargs="+", default=None)
    out_option(ap)
    a = ap.parse_args(argv)
    backends = a.backends or [b for b in lcpfric.available_backends() if b != "lemke"]
    rows = run(a.sizes, a.repeat, backends)
    md = (f"# QP backends vs Lemke\n\nμ = 0.3, seed 0, median of {a.repeat} (1 at k = 400). "
          f"Python {platform.python_version()}, numpy {np.__version__}, "
          f"{platform.processor() or platform.machine()}.\n\n" + markdown(rows) + "\n")
    print(md)
    if a.out is None:
        return
    res = a.out
    res.mkdir(parents=True, exist_ok=True)
    name = "bench_qp" if a.backends is None else "bench_qp_" + "_".join(
        b.replace(":", "-") for b in a.backends)
    with open(res / f"{name}.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (res / f"{name}.md").write_text(md)


if __name__ == "__main__":
    main()

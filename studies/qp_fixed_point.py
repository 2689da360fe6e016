"""Where the convex fixed points of docs/formulation.md §4 stop converging: outer iterations vs μ.

Run: ``lcpfric study qp_fixed_point [--executor processes]`` (the defaults below), or
``python studies/qp_fixed_point.py [--backend proxqp] [--seeds 3] [--k 20]`` for another grid.
The study engine (:mod:`lcpfric.study`) journals each case as it finishes (an interrupted
run resumes) and writes ``studies/results/qp_fixed_point.{jsonl,csv,md}``.

For μ from 0.1 to 20, random friction problems (:func:`lcpfric.testing.random_friction_problem`,
k nodes, held (m = 0) or one rigid body (m = 1)), both fixed points (``tresca``, ``saxce``)
with and without under-relaxation ``ω``, are run with the basis polish off, so that what is
counted is the fixed point itself: a case converges when its mapped ``(w, z)`` passes the
certificate at ``--tol`` within ``--max-outer`` QPs. Lemke is run on the same LCP: where it
finds no solution either (a ray, at large μ where the LCP may have none), the case says so.
"""

from __future__ import annotations

import argparse
import platform
from pathlib import Path

import numpy as np

import lcpfric
from lcpfric.study import Study, run_study
from lcpfric.testing import random_friction_problem

HERE = Path(__file__).resolve().parent
MUS = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0)
RELAX = (1.0, 0.5, 0.25)


def cases(backend="proxqp", k=20, seeds=3, tol=1e-9, max_outer=500) -> list[dict]:
    return [dict(backend=backend, k=k, m=m, mu=mu, seed=seed, formulation=form, relax=omega,
                 tol=tol, max_outer=max_outer)
            for m in (0, 1) for mu in MUS for seed in range(seeds)
            for form in ("tresca", "saxce") for omega in RELAX]


def run_case(c: dict) -> dict:
    lcp = random_friction_problem(c["k"], c["mu"], m=c["m"], seed=c["seed"]).lcp()
    ref = lcpfric.solve(lcp, "lemke")
    s = lcpfric.solve(lcp, c["backend"], tol=c["tol"], formulation=c["formulation"],
                      relax=c["relax"], polish=False, outer_max_iter=c["max_outer"])
    return dict(found=s.found, outer=s.iterations["outer"], natural=s.residuals.natural,
                solve_status=s.status.value, lemke_found=ref.found)


def table(rows: list[dict], max_outer: int) -> str:
    """Median outer iterations over the converged seeds, and how many converged."""
    out = ["| m | formulation | ω | " + " | ".join(f"μ={mu:g}" for mu in MUS) + " |",
           "|---|---|---|" + "---|" * len(MUS)]
    keys = sorted({(r["m"], r["formulation"], r["relax"]) for r in rows},
                  key=lambda t: (t[0], t[1], -t[2]))
    for m, form, omega in keys:
        cells = []
        for mu in MUS:
            sel = [r for r in rows if (r["m"], r["formulation"], r["relax"], r["mu"])
                   == (m, form, omega, mu)]
            ok = [r["outer"] for r in sel if r["found"]]
            lem = sum(r["lemke_found"] for r in sel)
            cell = f"{int(np.median(ok))}" if ok else "—"
            cells.append(f"{cell} ({len(ok)}/{len(sel)}" + (f", L {lem})" if lem < len(sel)
                                                              else ")"))
        out.append(f"| {m} | {form} | {omega:g} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def report(df) -> str:
    ok = df[df.status == "ok"]
    rows = ok.to_dict("records")
    c = rows[0] if rows else dict(backend="?", k="?", tol=float("nan"), max_outer="?")
    failed = df[df.status == "failed"]
    return (f"# Fixed-point convergence vs μ\n\nBackend `{c['backend']}`, k = {c['k']}, "
            f"{ok.seed.nunique() if len(ok) else 0} seeds per cell, certificate tol "
            f"{c['tol']:g}, at most {c['max_outer']} QPs, basis polish off. Cell: median "
            f"outer iterations of the converged seeds (converged / run; `L n`: Lemke found a "
            f"solution for only n of them). Python {platform.python_version()}, numpy "
            f"{np.__version__}, {platform.machine()}.\n\n" + table(rows, c["max_outer"])
            + (f"\n\n{failed.case.nunique()} cases raised: see qp_fixed_point.csv\n"
               if len(failed) else "\n"))


STUDY = Study("qp_fixed_point", cases, run_case, report,
              description="Convex fixed points of the friction LCP: convergence against μ.")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", default="proxqp")
    ap.add_argument("--k", type=int, default=20)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--tol", type=float, default=1e-9)
    ap.add_argument("--max-outer", type=int, default=500)
    ap.add_argument("--executor", default="serial")
    a = ap.parse_args(argv)
    study = Study("qp_fixed_point", cases(a.backend, a.k, a.seeds, a.tol, a.max_outer),
                  run_case, report, description=STUDY.description)
    res = run_study(study, HERE / "results", executor=a.executor)
    print(res.report.read_text())


if __name__ == "__main__":
    main()

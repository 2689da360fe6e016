"""Where the convex fixed points of FORMULATION.md §4 stop converging: outer iterations vs μ.

Run: ``python studies/qp_fixed_point.py [--backend proxqp] [--seeds 3] [--k 20]``. Writes
``studies/results/qp_fixed_point.csv`` (one row per case) and ``qp_fixed_point.md``.

For μ from 0.1 to 20, random friction problems (:func:`lcpfric.testing.random_friction_problem`,
k nodes, held (m = 0) or one rigid body (m = 1)), both fixed points (``tresca``, ``saxce``)
with and without under-relaxation ``ω``, are run with the basis polish off, so that what is
counted is the fixed point itself: a case converges when its mapped ``(w, z)`` passes the
certificate at ``--tol`` within ``--max-outer`` QPs. Lemke is run on the same LCP: where it
finds no solution either (a ray, at large μ where the LCP may have none), the case says so.
"""

from __future__ import annotations

import argparse
import csv
import platform
from pathlib import Path

import numpy as np

import lcpfric
from lcpfric.testing import random_friction_problem

HERE = Path(__file__).resolve().parent
MUS = (0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0)
RELAX = (1.0, 0.5, 0.25)


def run(backend: str, k: int, seeds: int, tol: float, max_outer: int) -> list[dict]:
    rows = []
    for m in (0, 1):
        for mu in MUS:
            for seed in range(seeds):
                lcp = random_friction_problem(k, mu, m=m, seed=seed).lcp()
                ref = lcpfric.solve(lcp, "lemke")
                for form in ("tresca", "saxce"):
                    for omega in RELAX:
                        s = lcpfric.solve(lcp, backend, tol=tol, formulation=form,
                                          relax=omega, polish=False,
                                          outer_max_iter=max_outer)
                        rows.append(dict(
                            m=m, mu=mu, seed=seed, formulation=form, relax=omega,
                            found=s.found, outer=s.iterations["outer"],
                            natural=s.residuals.natural, status=s.status.value,
                            lemke_found=ref.found))
    return rows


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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backend", default="proxqp")
    ap.add_argument("--k", type=int, default=20)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--tol", type=float, default=1e-9)
    ap.add_argument("--max-outer", type=int, default=500)
    a = ap.parse_args(argv)
    rows = run(a.backend, a.k, a.seeds, a.tol, a.max_outer)
    res = HERE / "results"
    res.mkdir(exist_ok=True)
    with open(res / "qp_fixed_point.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    md = (f"# Fixed-point convergence vs μ\n\nBackend `{a.backend}`, k = {a.k}, {a.seeds} "
          f"seeds per cell, certificate tol {a.tol:g}, at most {a.max_outer} QPs, basis "
          f"polish off. Cell: median outer iterations of the converged seeds (converged / "
          f"run; `L n`: Lemke found a solution for only n of them). Python "
          f"{platform.python_version()}, numpy {np.__version__}, {platform.machine()}.\n\n"
          + table(rows, a.max_outer) + "\n")
    (res / "qp_fixed_point.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()

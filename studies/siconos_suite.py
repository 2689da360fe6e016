"""Every Siconos test problem with Lemke, or the backends named: status, residual, pivots, time.

Run: ``lcpfric study siconos_suite [--executor processes]`` (Lemke on every file; the
6060-unknown granular one takes about 3 s, as 572 independent parts), or
``python studies/siconos_suite.py [--backends lemke clarabel ...] [--skip-large]
[--tol 1e-10]`` for another grid. The study
engine (:mod:`lcpfric.study`) appends each case to ``studies/results/siconos_suite.jsonl``
as it finishes and skips the cases already there, so an interrupted run resumes; a case that
raises is recorded with its error and the run carries on. The CSV and the markdown table
beside it are rebuilt at the end.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import lcpfric
from lcpfric.io import data_dir, read_siconos
from lcpfric.study import Study, run_study

HERE = Path(__file__).resolve().parent
LARGE = ("02020",)  # fc2d_granularflowonwall_02020_00213: n = 6060


def cases(backends=("lemke",), large: bool = True, tol: float = 1e-10) -> list[dict]:
    out = []
    for sub in ("lcp", "fc2d"):
        for f in sorted((data_dir() / sub).glob("*.dat")):
            if not large and any(s in f.stem for s in LARGE):
                continue
            out += [dict(file=f.stem, kind=sub, backend=b, tol=tol) for b in backends]
    return out


def run_case(case: dict) -> dict:
    obj = read_siconos(data_dir() / case["kind"] / f"{case['file']}.dat")
    lcp = obj if hasattr(obj, "M") else obj.lcp()
    t0 = time.perf_counter()
    s = lcpfric.solve(lcp, case["backend"], tol=case["tol"])
    return dict(n=lcp.n, found=s.found, solve_status=s.status.value,
                relative=s.residuals.relative, natural=s.residuals.natural,
                iterations=str(s.iterations),
                solve_seconds=time.perf_counter() - t0)


def report(df) -> str:
    lines = ["# Siconos test problems", "",
             "`lcpfric study siconos_suite` (rows in `siconos_suite.csv`; a case that raised "
             "shows its error). *certificate*: the largest relative violation "
             "(`lcpfric/certificate.py`; found iff ≤ tol); *natural*: Siconos' own measure, "
             "for comparison.", "",
             "| file | n | backend | tol | found | status | certificate | natural | iterations "
             "| s |",
             "|" + "---|" * 10]
    for r in df.sort_values(["kind", "file", "backend"]).to_dict("records"):
        if r["status"] != "ok":
            lines.append(f"| {r['file']} | | {r['backend']} | {r['tol']:g} | False | "
                         f"error: {r['error']} | | | | |")
            continue
        lines.append(f"| {r['file']} | {int(r['n'])} | {r['backend']} | {r['tol']:g} | "
                     f"{r['found']} | {r['solve_status']} | {r['relative']:.1e} | "
                     f"{r['natural']:.3e} | "
                     f"{r['iterations']} | {r['solve_seconds']:.4f} |")
    return "\n".join(lines) + "\n"


STUDY = Study("siconos_suite", cases, run_case, report,
              description="Every Siconos LCP and fc2d test problem, certified at its tol.")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backends", nargs="*", default=["lemke"])
    ap.add_argument("--tol", type=float, default=1e-10)
    ap.add_argument("--skip-large", action="store_true", help="not the n = 6060 problem")
    ap.add_argument("--executor", default="serial")
    args = ap.parse_args(argv)
    study = Study("siconos_suite", cases(args.backends, not args.skip_large, args.tol), run_case,
                  report, description=STUDY.description)
    res = run_study(study, HERE / "results", executor=args.executor)
    print(res.report.read_text())


if __name__ == "__main__":
    main()

"""Every Siconos test problem with every installed backend: status, residual, pivots, time.

Run: ``python studies/siconos_suite.py [--backends lemke clarabel ...] [--skip-large]``.
Rows are appended to ``studies/results/siconos_suite.csv`` as each case finishes, and a case
already in the file is skipped, so an interrupted run resumes; a case that raises is
recorded with its error and the run carries on. The markdown table beside it is rebuilt
from the CSV.
"""

from __future__ import annotations

import argparse
import csv
import time
import traceback
from pathlib import Path

import lcpfric
from lcpfric.io import data_dir, read_siconos

HERE = Path(__file__).resolve().parent
OUT = HERE / "results" / "siconos_suite.csv"
FIELDS = ["file", "n", "backend", "found", "status", "natural", "iterations", "seconds", "error"]


def cases(skip_large: bool):
    for sub in ("lcp", "fc2d"):
        for f in sorted((data_dir() / sub).glob("*.dat")):
            if skip_large and "02020" in f.stem:
                continue
            yield f


def run_case(f: Path, backend: str, tol: float) -> dict:
    row = dict(file=f.stem, backend=backend, error="")
    try:
        obj = read_siconos(f)
        lcp = obj if hasattr(obj, "M") else obj.lcp()
        row["n"] = lcp.n
        t0 = time.perf_counter()
        s = lcpfric.solve(lcp, backend, tol=tol)
        row.update(seconds=f"{time.perf_counter() - t0:.4f}", found=s.found,
                   status=s.status.value, natural=f"{s.residuals.natural:.3e}",
                   iterations=s.iterations)
    except Exception as exc:  # recorded, and the study carries on
        row.update(found=False, status="error", error=f"{type(exc).__name__}: {exc}"[:200])
        traceback.print_exc()
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backends", nargs="*", default=["lemke"])
    ap.add_argument("--tol", type=float, default=1e-10)
    ap.add_argument("--skip-large", action="store_true")
    args = ap.parse_args(argv)
    OUT.parent.mkdir(exist_ok=True)
    done = set()
    if OUT.exists():
        with OUT.open() as fh:
            done = {(r["file"], r["backend"]) for r in csv.DictReader(fh)}
    new = not OUT.exists()
    with OUT.open("a", newline="") as fh:
        w = csv.DictWriter(fh, FIELDS)
        if new:
            w.writeheader()
        for f in cases(args.skip_large):
            for b in args.backends:
                if (f.stem, b) in done:
                    continue
                row = run_case(f, b, args.tol)
                w.writerow(row)
                fh.flush()
                print(row)
    with OUT.open() as fh:
        rows = list(csv.DictReader(fh))
    lines = ["| file | n | backend | found | status | natural | iterations | s |", "|" + "---|" * 8]
    lines += [f"| {r['file']} | {r['n']} | {r['backend']} | {r['found']} | {r['status']} | "
              f"{r['natural']} | {r['iterations']} | {r['seconds']} |" for r in rows]
    (OUT.with_suffix(".md")).write_text(
        f"# Siconos test problems (tol {args.tol:g})\n\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

"""The fixed cost of one ``lcpfric.solve(lcp)`` (Lemke) on tiny problems, certificate included.

Run: ``python studies/bench_tiny.py [--repeat 7] [--number 200] [--out DIR]``: prints the
table; with ``--out`` also writes ``DIR/bench_tiny.md``.

Problems: the Siconos fc2d problems of n = 6, 18 and 33 (``tests/data/siconos``), the punch
of :mod:`bench_lemke` with k = 2 … 7 and 20 nodes (n = 3k) and small random LCPs (a
positive definite ``M``, so that a solution exists and is unique).

Columns, in µs per call (the best of ``--repeat`` means over ``--number`` calls):
"solve", each call on its own :meth:`LCP.with_rhs <lcpfric.LCP.with_rhs>` copy of the
problem (the same ``M``, a new right-hand side, as a stepper or a re-solve with new data
makes: what depends on ``M`` alone is computed once, the certificate of each answer anew),
split into the time in the pivoting (``lcpfric.backends._kernel.cold`` on the one-call path
of a small cold solve, ``lcpfric.backends._pivoting._run`` on the general path) and outside
it; "same LCP", every call on one ``LCP`` object (its answer's
certificate is then remembered); "fresh LCP", each call on a new ``LCP(M, r, layout)``
(validation, the scales or components of ``M`` included). Baselines measured in the same
run: one ``scipy.linalg.lu_factor`` of the same ``M``, and the least work a certified
answer needs in Python (``z = M w + r`` and one residual, ``max |min(w, z)|``), with
"solve" as a ratio to each. One BLAS thread throughout.
"""

from __future__ import annotations

import argparse
import platform
import time
import timeit

import numpy as np
import scipy
import scipy.linalg as sla
from bench_lemke import punch_problem
from benchtools import load_compiled_loop, out_option, report

import lcpfric
from lcpfric import LCP
from lcpfric.backends import _kernel, lemke
from lcpfric.io import data_dir, read_siconos
from lcpfric.threads import blas_limit

SICONOS = ("FC2D_SliderCrankLagrangian00000", "FrictionContactProblem00394",
           "FrictionContactProblem00031")
PUNCH = (2, 3, 4, 5, 6, 7, 20)
RANDOM = (6, 12, 18)


def random_lcp(n: int, seed: int = 0) -> LCP:
    """A random LCP with a positive definite (non-symmetric) ``M`` and a mixed-sign ``r``."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    S = rng.standard_normal((n, n))
    M = A @ A.T / n + 0.1 * np.eye(n) + 0.3 * (S - S.T)
    return LCP(M, rng.standard_normal(n), name=f"random n={n}")


def problems():
    out = []
    for stem in SICONOS:
        f = data_dir() / "fc2d" / f"{stem}.dat"
        if f.is_file():
            out.append((stem, read_siconos(f).lcp()))
    out += [(f"punch k={k}", punch_problem(k).lcp()) for k in PUNCH]
    out += [(f"random n={n}", random_lcp(n)) for n in RANDOM]
    return out


def per_call(fn, number: int, repeat: int) -> float:
    """Seconds per call: the best of ``repeat`` means over ``number`` calls."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


class _Timed:
    """Time spent in, and calls of, one function (a wrapper around it)."""

    def __init__(self, inner):
        self.total, self.calls, self.inner = 0.0, 0, inner

    def __call__(self, *args, **kwargs):
        self.calls += 1
        t0 = time.perf_counter()
        try:
            return self.inner(*args, **kwargs)
        finally:
            self.total += time.perf_counter() - t0


def copies(lcp: LCP, count: int):
    """``count`` problems with the same ``M`` and data, each its own LCP (made beforehand)."""
    return iter([lcp.with_rhs(lcp.r) for _ in range(count)])


def measure(name: str, lcp: LCP, number: int, repeat: int) -> dict:
    sol = lcpfric.solve(lcp)
    n = lcp.n
    w = np.asarray(sol.w)
    M, r = lcp.M, lcp.r

    def minimal():
        z = M @ w + r
        return float(np.abs(np.minimum(w, z)).max())

    lu = per_call(lambda: sla.lu_factor(M, check_finite=False), number, repeat)
    least = per_call(minimal, number, repeat)
    batch = copies(lcp, number * repeat)
    call = per_call(lambda: lcpfric.solve(next(batch)), number, repeat)
    same = per_call(lambda: lcpfric.solve(lcp), number, repeat)
    few = max(1, number // 4)
    fresh = per_call(lambda: lcpfric.solve(LCP(M, r, layout=lcp.layout)), few, repeat)
    runs, one_call = _Timed(lemke._run), _Timed(_kernel.cold)
    batch = copies(lcp, number)
    lemke._run, _kernel.cold = runs, one_call
    try:
        t0 = time.perf_counter()
        for one in batch:
            lcpfric.solve(one)
        whole = time.perf_counter() - t0
    finally:
        lemke._run, _kernel.cold = runs.inner, one_call.inner
    # of the time in the pivoting, measured on its own loop
    share = (runs.total + one_call.total) / whole
    path = "one call" if one_call.calls and not runs.calls else "general"
    return dict(problem=name, n=n, pivots=int(sol.iterations), found=bool(sol.found), path=path,
                start=sol.extras["attempts"][-1]["start"] if sol.extras.get("attempts") else "",
                us=call * 1e6, pivot_us=call * share * 1e6, outside_us=call * (1 - share) * 1e6,
                same_us=same * 1e6, fresh_us=fresh * 1e6, lu_us=lu * 1e6, least_us=least * 1e6)


def table(rows) -> str:
    head = ("| problem | n | path | start | pivots | found | solve | in pivoting | outside | "
            "same LCP | fresh LCP | LU | least | solve / LU | solve / least |")
    lines = [head, "|" + "---|" * 15]
    for r in rows:
        lines.append(
            f"| {r['problem']} | {r['n']} | {r['path']} | {r['start']} | {r['pivots']} "
            f"| {r['found']} "
            f"| {r['us']:.0f} | {r['pivot_us']:.0f} | {r['outside_us']:.0f} "
            f"| {r['same_us']:.0f} | {r['fresh_us']:.0f} | {r['lu_us']:.1f} | {r['least_us']:.1f} "
            f"| {r['us'] / r['lu_us']:.0f} | {r['us'] / r['least_us']:.0f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--number", type=int, default=100)
    out_option(ap)
    args = ap.parse_args(argv)
    load_compiled_loop()  # as engine="auto" has it once a process has pivoted a second
    with blas_limit(1):
        rows = [measure(name, lcp, args.number, args.repeat) for name, lcp in problems()]
    text = (
        "# The fixed cost of one Lemke solve on tiny problems (same run)\n\n"
        f"numpy {np.__version__}, scipy {scipy.__version__}, Python "
        f"{platform.python_version()}, {platform.machine()}, one BLAS thread; best of "
        f"{args.repeat} means over {args.number} calls; times in µs\n\n" + table(rows) + "\n\n"
        "\"path\": \"one call\" where the cold run is made in one compiled call "
        "(`lemke._quick`: the cold run tried first, below n = 600 without rigid-body "
        "unknowns), else \"general\". \"solve\": a call on a new right-hand side of the "
        "same `M`; \"in pivoting\": its share in `_kernel.cold` or `_pivoting._run`; "
        "\"outside\": the rest (registry, scaled systems, crash start, certificate, "
        "results). \"least\": `M @ w + r` and one residual in Python. Goal: under 50 µs per "
        "solve for n ≤ 20.\n")
    return report(text, args.out, "bench_tiny.md")


if __name__ == "__main__":
    raise SystemExit(main())

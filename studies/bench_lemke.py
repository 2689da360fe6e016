"""Lemke's cost as a ratio to one dense LU of the same M, on friction LCPs of eq. (43).

Run: ``python studies/bench_lemke.py [--repeat 5] [--sizes 100 400] [--out DIR]``: prints
the table; with ``--out`` also writes ``DIR/bench_lemke.md`` (the committed one is in
``studies/results``).

Problems: a rigid parabolic punch pressed into an elastic half-plane (plane strain, closed-
form surface compliances integrated over each node's strip: Johnson, *Contact Mechanics*,
§2.2), then shifted tangentially so that part of the contact slips (Cattaneo–Mindlin). The
punch is rigid and the half-plane has ν = 0.3, so normal and tangential responses are coupled
(B_nt ≠ 0). About two thirds of the nodes close and a third of those slip. Also the
Siconos friction problems of similar sizes.

The baseline is ``scipy.linalg.lu_factor(M)`` timed in the same run, interleaved with the
Lemke runs, median of ``--repeat``, both on one BLAS thread (Lemke's default, and the goal's
condition); the machine is noisy, so only the ratio is reported.
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np
import scipy
import scipy.linalg as sla
from benchtools import out_option

from lcpfric import ContactProblem, solve
from lcpfric.threads import blas_limit

# The goal: the ratio to one LU that Siconos' C lexicographic Lemke takes on friction LCPs of
# eq. (43), timed side by side with it (the same M and r, one BLAS thread) on another machine;
# Siconos is not a dependency, so these are not re-measured here. n: (bound, as stated).
GOAL = {300: (2.8, "2.5–2.8×"), 1200: (6.0, "6×")}


def goal_lines(rows) -> list[str]:
    """Each measured problem within 15 % of a goal's size against that goal."""
    out = []
    for n_goal, (bound, text) in GOAL.items():
        for r in rows:
            if abs(r["n"] - n_goal) <= 0.15 * n_goal:
                met = "met" if r["ratio"] <= bound else "not met"
                out.append(f"- {r['problem']} (n = {r['n']}): Lemke takes {r['ratio']:.1f}× one "
                           f"LU; the goal at n = {n_goal} is {text}: {met}.")
    return out


def punch_problem(k: int, mu: float = 0.3, nu: float = 0.3, E: float = 1.0) -> ContactProblem:
    """Rigid parabolic punch on a half-plane, k nodes on [−1, 1], strip width h."""
    x = np.linspace(-1.0, 1.0, k)
    h = x[1] - x[0]
    d = x[:, None] - x[None, :]
    a, b = d - h / 2, d + h / 2  # strip [x_j − h/2, x_j + h/2] seen from x_i

    def xlogx(t):
        return np.where(t == 0, 0.0, t * np.log(np.abs(t) + (t == 0)))

    # mean of −ln(|x_i − s| / L) over the strip (L = 10: reference distance of the 2D rigid
    # offset, large compared with the contact)
    L = 10.0
    mean_log = -(xlogx(b) - xlogx(a) - h) / h + np.log(L)
    c_n = 2 * (1 - nu**2) / (np.pi * E)
    c_t = (1 - 2 * nu) * (1 + nu) / (2 * E)
    B_nn = c_n * mean_log * h
    B_tt = B_nn.copy()
    sgn = np.clip(d / (h / 2), -1.0, 1.0) * (np.abs(d) > 0)  # mean of sign over the strip
    B_tn = -c_t * sgn * h
    R, delta, shift = 2.0, 0.15, 0.02
    beta = x**2 / (2 * R) - delta
    return ContactProblem(B_nn=B_nn, B_nt=B_tn.T, B_tn=B_tn, B_tt=B_tt, mu=mu, beta=beta,
                          F_t=-shift * np.ones(k), name=f"punch k={k}")


def _median_time(fn, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), out


def measure(name, lcp, repeat):
    lu_t, lemke_t = [], []
    sol = None
    for _ in range(repeat):  # interleave so that machine noise hits both alike
        t, _ = _median_time(lambda: sla.lu_factor(lcp.M, check_finite=False), 1)
        lu_t.append(t)
        t, sol = _median_time(lambda: solve(lcp), 1)
        lemke_t.append(t)
    warm_t, warm = _median_time(lambda: solve(lcp, warm_start=sol), repeat)
    lu, lk = float(np.median(lu_t)), float(np.median(lemke_t))
    return dict(problem=name, n=lcp.n, pivots=sol.iterations, found=sol.found,
                natural=sol.residuals.natural, lu_ms=lu * 1e3, lemke_ms=lk * 1e3,
                ratio=lk / lu, warm_ratio=warm_t / lu, warm_pivots=warm.iterations)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--sizes", type=int, nargs="*", default=[100, 400])
    ap.add_argument("--no-siconos", action="store_true")
    out_option(ap)
    args = ap.parse_args(argv)
    rows = []
    with blas_limit(1):  # the LU too (threadpoolctl): the goal's condition
        for k in args.sizes:
            p = punch_problem(k)
            rows.append(measure(p.name, p.lcp(), args.repeat))
        if not args.no_siconos:
            from lcpfric.io import data_dir, read_siconos

            for stem in ("FrictionContactProblem00071", "FrictionContactProblem00727"):
                f = data_dir() / "fc2d" / f"{stem}.dat"
                if f.is_file():
                    rows.append(measure(stem, read_siconos(f).lcp(), args.repeat))
    head = ("| problem | n | pivots | found | natural residual | LU ms | Lemke ms | "
            "Lemke / LU | warm re-solve / LU (pivots) |")
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        lines.append(
            f"| {r['problem']} | {r['n']} | {r['pivots']} | {r['found']} | {r['natural']:.1e} "
            f"| {r['lu_ms']:.2f} | {r['lemke_ms']:.1f} | {r['ratio']:.1f} | "
            f"{r['warm_ratio']:.2f} ({r['warm_pivots']}) |"
        )
    table = "\n".join(lines)
    print(table)
    if args.out is None:
        return rows
    out = args.out / "bench_lemke.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(
        "# Lemke vs one dense LU (same run)\n\n"
        f"numpy {np.__version__}, scipy {scipy.__version__}, Python {platform.python_version()},"
        f" {platform.machine()}, one BLAS thread, repeat {args.repeat} (medians)\n\n"
        + table + "\n\n"
        "Goal: the ratio to one LU of Siconos' C lexicographic Lemke, timed side by side with "
        "it on friction LCPs of eq. (43) (the same M and r, one BLAS thread) on another "
        "machine, not re-measured here (Siconos is not a dependency): 2.5–2.8× at n = 300, "
        "6× at n = 1200.\n\n" + "\n".join(goal_lines(rows)) + "\n"
    )
    return rows


if __name__ == "__main__":
    main()

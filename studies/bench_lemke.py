"""Lemke's cost as a ratio to one dense LU of the same M, on friction LCPs of eq. (43).

Run: ``python studies/bench_lemke.py [--repeat 5] [--sizes 100 400] [--baseline REV]
[--rounds 3] [--out DIR]``: prints the table; with ``--out`` also writes
``DIR/bench_lemke.md`` (the committed one is in ``studies/results``). With ``--baseline
REV`` the default solve of every problem is also timed, against one LU, in fresh
interpreters on this checkout and on ``git archive REV`` in turn (``--rounds`` of each), and
a second table gives the two ratios side by side: before and after a change, in the same
run.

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
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy
import scipy.linalg as sla
from benchtools import checkout, load_compiled_loop, out_option, report, run_probe

from lcpfric import ContactProblem, solve
from lcpfric.threads import blas_limit

# Siconos' C lexicographic Lemke (lcp_lexicolemke) as a ratio to one LU of the same M, timed
# side by side with lcpfric on friction LCPs of eq. (43) (the same M and r, one BLAS thread) on
# another machine; Siconos is not a dependency, so these are the bar, not re-measured here.
SICONOS = {60: 0.86, 150: 2.3, 300: 2.8, 600: 4.4, 1200: 6.0, 2400: 20.0}
# the goals for lcpfric, as ratios to one LU at n (nearest size within 15 %)
GOAL = {60: 0.8, 300: 2.0, 1200: 1.0, 2400: 1.0}
# the ways of solving compared in one run: the numpy engine (before the compiled loop) and the
# default engine (compiled when numba is installed), each with the default start (crash) and
# cold from w = 0 (where every pivot is taken, hence the per-pivot time)
WAYS = {"numpy": dict(engine="numpy"), "default": dict(),
        "numpy cold": dict(engine="numpy", crash_start=False),
        "default cold": dict(crash_start=False)}


def goal_lines(rows) -> list[str]:
    """Each measured punch problem within 15 % of a goal's size against that goal and
    against Siconos' ratio there."""
    out = []
    for n_goal, bound in GOAL.items():
        for r in rows:
            if r["problem"].startswith("punch") and abs(r["n"] - n_goal) <= 0.15 * n_goal:
                ratio = r["default"]
                met = "met" if ratio <= bound else "not met"
                out.append(f"- {r['problem']} (n = {r['n']}): the default solve takes "
                           f"{ratio:.2f}× one LU; goal ≤ {bound}×: {met} (Siconos: "
                           f"{SICONOS[n_goal]}×).")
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


def problem(name: str):
    """The LCP of one problem of the table by its name: ``"punch k=K"`` or a Siconos fc2d
    file's stem."""
    if name.startswith("punch k="):
        return punch_problem(int(name.split("=")[1])).lcp()
    from lcpfric.io import data_dir, read_siconos

    return read_siconos(data_dir() / "fc2d" / f"{name}.dat").lcp()


# the default solve against one LU of the same M, in a fresh interpreter on the library in
# argv[1] (this script's directory argv[2] gives the problems): medians of argv[3] rounds
PROBE = r"""
import json, sys, time
code, studies, repeat, names = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4:]
sys.path.insert(1, studies)
import numpy as np
import scipy.linalg as sla
import lcpfric
assert lcpfric.__file__.startswith(code), (lcpfric.__file__, code)
from bench_lemke import problem
from benchtools import load_compiled_loop
from lcpfric.threads import blas_limit
load_compiled_loop()
out = {}
with blas_limit(1):
    for name in names:
        lcp = problem(name)
        lcpfric.solve(lcp)
        ratios = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            sla.lu_factor(lcp.M, check_finite=False)
            lu = time.perf_counter() - t0
            t0 = time.perf_counter()
            lcpfric.solve(lcp)
            ratios.append((time.perf_counter() - t0) / lu)
        out[name] = float(np.median(ratios))
print(json.dumps(out))
"""


def before_after(names, rev: str, repeat: int, rounds: int) -> list[str]:
    """The second table: each problem's default solve / LU on this checkout and at ``rev``,
    fresh interpreters in turn, the median over ``rounds`` of each one's median."""
    here, there = {n: [] for n in names}, {n: [] for n in names}
    studies = str(Path(__file__).resolve().parent)
    with tempfile.TemporaryDirectory() as tmp:
        base = checkout(rev, Path(tmp))
        for _ in range(rounds):
            for got, code in ((here, Path(studies).parent), (there, base)):
                for n, v in run_probe(PROBE, code, studies, str(repeat), *names).items():
                    got[n].append(v)
    lines = [f"| problem | default / LU, this checkout | default / LU at {rev} | "
             "this / that |", "|---|---|---|---|"]
    for n in names:
        a, b = float(np.median(here[n])), float(np.median(there[n]))
        lines.append(f"| {n} | {a:.2f} | {b:.2f} | {a / b:.2f} |")
    return lines


def _median_time(fn, repeat):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return float(np.median(ts)), out


def measure(name, lcp, repeat):
    """Medians over ``repeat`` rounds, the LU and each way timed in turn in every round so
    that machine noise hits all alike."""
    times = {way: [] for way in ("LU", *WAYS)}
    sols = {}
    for opts in WAYS.values():  # once untimed: the compiled loop is loaded
        solve(lcp, **opts)
    for _ in range(repeat):
        t, _ = _median_time(lambda: sla.lu_factor(lcp.M, check_finite=False), 1)
        times["LU"].append(t)
        for way, opts in WAYS.items():
            t, sols[way] = _median_time(lambda o=opts: solve(lcp, **o), 1)
            times[way].append(t)
    warm_t, warm = _median_time(lambda: solve(lcp, warm_start=sols["default"]), repeat)
    med = {k: float(np.median(v)) for k, v in times.items()}
    lu = med["LU"]
    row = dict(problem=name, n=lcp.n, lu_ms=lu * 1e3, found=all(s.found for s in sols.values()),
               natural=max(s.residuals.natural for s in sols.values()),
               pivots=sols["default"].iterations, cold_pivots=sols["default cold"].iterations,
               warm_ratio=warm_t / lu, warm_pivots=warm.iterations,
               same_pivots=sols["numpy cold"].iterations == sols["default cold"].iterations)
    for way in WAYS:
        row[way] = med[way] / lu
    for way in ("numpy cold", "default cold"):
        row[f"{way} us/pivot"] = med[way] / max(sols[way].iterations, 1) * 1e6
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--sizes", type=int, nargs="*", default=[20, 50, 100, 200, 400, 800],
                    help="numbers of contact nodes k of the punch problems (n = 3k)")
    ap.add_argument("--no-siconos", action="store_true")
    ap.add_argument("--baseline", default=None,
                    help="a revision whose default solves are timed too, in turn with these")
    ap.add_argument("--rounds", type=int, default=3,
                    help="fresh interpreters of each revision with --baseline")
    out_option(ap)
    args = ap.parse_args(argv)
    engine = load_compiled_loop()
    rows = []
    with blas_limit(1):  # the LU too (threadpoolctl): the goal's condition
        for k in args.sizes:
            p = punch_problem(k)
            rows.append(measure(p.name, p.lcp(), args.repeat))
        if not args.no_siconos:
            from lcpfric.io import data_dir, read_siconos

            for f in sorted((data_dir() / "fc2d").glob("*.dat")):
                lcp = read_siconos(f).lcp()
                rows.append(measure(f.stem, lcp, args.repeat))
    rows.sort(key=lambda r: (not r["problem"].startswith("punch"), r["n"]))
    head = ("| problem | n | LU ms | pivots (cold) | numpy / LU | default / LU | "
            "numpy cold / LU | default cold / LU | µs per pivot cold: numpy, default | "
            "Siconos / LU | warm re-solve / LU (pivots) | found | natural residual |")
    lines = [head, "|" + "---|" * 13]
    for r in rows:
        sic = SICONOS.get(r["n"]) if r["problem"].startswith("punch") else None
        lines.append(
            f"| {r['problem']} | {r['n']} | {r['lu_ms']:.3f} | {r['pivots']} "
            f"({r['cold_pivots']}{'' if r['same_pivots'] else ', engines differ'}) | "
            f"{r['numpy']:.2f} | {r['default']:.2f} | {r['numpy cold']:.2f} | "
            f"{r['default cold']:.2f} | {r['numpy cold us/pivot']:.1f}, "
            f"{r['default cold us/pivot']:.1f} | {'' if sic is None else sic} | "
            f"{r['warm_ratio']:.2f} ({r['warm_pivots']}) | {r['found']} | {r['natural']:.1e} |")
    table = "\n".join(lines)
    text = (
        "# Lemke against one dense LU of the same M (same run)\n\n"
        f"numpy {np.__version__}, scipy {scipy.__version__}, Python "
        f"{platform.python_version()}, {platform.machine()}, {engine}, one BLAS "
        f"thread, repeat {args.repeat} (medians)\n\n"
        "Ways: `numpy` is the pivoting loop in numpy (`engine=\"numpy\"`, the code before the "
        "compiled loop); `default` is `solve(lcp)` (the compiled loop when numba is "
        "installed); `cold` is from w = 0 without the crash start (`crash_start=False`), where "
        "every pivot is taken. Siconos / LU is the ratio of Siconos' C lexicographic Lemke on "
        "the same kind of problem, measured side by side on another machine (not re-measured "
        "here).\n\n" + table + "\n\n" + "\n".join(goal_lines(rows)) + "\n")
    if args.baseline:
        text += (
            f"\n## Before and after: this checkout and {args.baseline}, in the same run\n\n"
            f"The default solve against one LU, each in fresh interpreters (the compiled loop "
            f"loaded up front), {args.rounds} of each revision in turn, each the median of "
            f"{args.repeat} solves; the table gives the median over them.\n\n"
            + "\n".join(before_after([r["problem"] for r in rows], args.baseline,
                                      args.repeat, args.rounds)) + "\n")
    report(text, args.out, "bench_lemke.md")
    return rows


if __name__ == "__main__":
    main()

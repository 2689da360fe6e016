"""Per-event cost of the sensitivity stepper against a cold Lemke solve of the same problem.

Run: ``python studies/bench_stepper.py [--sizes 100 400] [--repeat 3]``. Writes
``studies/results/bench_stepper.md``.

Problem: :func:`lcpfric.springs.chain` (k nodes under a preload, then a full tangential cycle
0 → 1 → −1 → 1, every node slipping in turn), n = 3k. The baseline is one cold Lemke solve of
the preload LCP, timed in the same run; the ratio is (time of the whole path) / (steps ×
cold solve). Only ratios are reported: the machine is noisy.
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np

import lcpfric
from lcpfric import springs

HERE = Path(__file__).resolve().parent


def measure(k: int, repeat: int) -> dict:
    prob = springs.chain(k, seed=1)
    lcp = prob.lcp()
    cold = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        s = lcpfric.solve(lcp)
        cold.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    path = lcpfric.follow(prob, [0.0, 1.0, -1.0, 1.0])
    t_path = time.perf_counter() - t0
    steps = len(path.steps)
    events = sum(1 for _, e in path.events() if str(e.kind) == "status change")
    cold_t = float(np.median(cold))
    return dict(k=k, n=lcp.n, cold_ms=cold_t * 1e3, cold_pivots=s.iterations, steps=steps,
                events=events, path_s=t_path, per_step_ms=t_path / steps * 1e3,
                ratio=t_path / steps / cold_t, complete=path.complete)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[100, 400])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    rows = [measure(k, args.repeat) for k in args.sizes]
    lines = ["| k | n | cold solve ms (pivots) | steps | status-change events | path s | "
             "per step ms | per step / cold |", "|" + "---|" * 8]
    for r in rows:
        lines.append(f"| {r['k']} | {r['n']} | {r['cold_ms']:.1f} ({r['cold_pivots']}) | "
                     f"{r['steps']} | {r['events']} | {r['path_s']:.2f} | "
                     f"{r['per_step_ms']:.2f} | {r['ratio']:.3f} |")
    table = "\n".join(lines)
    print(table)
    out = HERE / "results" / "bench_stepper.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text("# Sensitivity stepper: cost per step vs a cold solve (same run)\n\n"
                   f"numpy {np.__version__}, Python {platform.python_version()}, "
                   f"{platform.machine()}\n\n{table}\n")
    return rows


if __name__ == "__main__":
    main()

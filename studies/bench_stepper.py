"""Per-event cost of the sensitivity stepper against a cold Lemke solve of the same problem.

Run: ``python studies/bench_stepper.py [--sizes 100 400] [--repeat 3] [--trial] [--out DIR]``:
prints the table; with ``--out`` also writes ``DIR/bench_stepper.md`` (the committed one is
in ``studies/results``).

Problem: :func:`lcpfric.springs.chain` (k nodes under a preload, then a full tangential cycle
0 → 1 → −1 → 1, every node slipping in turn), n = 3k. The baseline is one cold Lemke solve of
the preload LCP (median of at least 9), timed in the same run; the ratio is (time of the
whole path) / (steps × cold solve), the path timed as the median of ``repeat`` runs (of
one with ``--trial``). The last two columns take instead the median cold solve of 15 of the
path's own increment LCPs (the state at a step, the load of the next): what solving every
increment from scratch would cost. Rows: the default stepper (the next basis predicted from
the event's pivot, the backend called only where no prediction holds) and, with
``--trial``, the same path with a backend solve at a trial increment at every step
(``predict=False``). Only ratios are reported: the machine is noisy.

Products with M per step: the path run once more with M (and B, and the blocks of M the
basis factor keeps) replaced by an array subclass that tallies every product with it in
units of one ``M @ w`` (a rows × cols block times c columns counts rows·cols·c / n²), the
basis factor's LAPACK triangular solves counted by their size the same way. The last
column is the measured time per step over the time of one ``M @ w`` of the same n: the
whole cost of a step in those units, products and the rest.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time

import numpy as np
from benchtools import load_compiled_loop, out_option

import lcpfric
from lcpfric import springs
from lcpfric.problem import ContactState

CYCLE = [0.0, 1.0, -1.0, 1.0]


def _timed(fn, repeat):
    out, times = None, []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, float(np.median(times))


class _Counted(np.ndarray):
    """M (or B) that tallies the work of each product with it, in units of one ``M @ w``:
    a (rows × cols) block times c columns counts rows · cols · c / n²."""

    tally = [0.0]
    n = [1]

    def __array_ufunc__(self, ufunc, method, *inputs, **kw):
        plain = [np.asarray(a) if isinstance(a, _Counted) else a for a in inputs]
        if ufunc is np.matmul:
            a, b = inputs
            mat, other = (a, b) if isinstance(a, _Counted) and a.ndim == 2 else (b, a)
            if isinstance(mat, _Counted) and mat.ndim == 2:
                cols = 1 if np.ndim(other) == 1 else (np.shape(other)[-1] if mat is a
                                                        else np.shape(other)[0])
                self.tally[0] += mat.shape[0] * mat.shape[1] * cols / self.n[0] ** 2
        if "out" in kw:
            kw["out"] = tuple(np.asarray(o) if isinstance(o, _Counted) else o
                              for o in kw["out"])
        out = getattr(ufunc, method)(*plain, **kw)
        # blocks of M (the basis factor's M[Z, X], scaled) stay counted
        big = isinstance(out, np.ndarray) and out.ndim == 2 and out.size >= self.n[0] ** 2 / 16
        return out.view(_Counted) if big else out


def count_products(fn):
    """``(fn(), products)``: the products with M (or its blocks, or B) made by ``fn``, and
    the basis factor's triangular solves (LAPACK ``getrs``, counted by size), in units of
    one ``M @ w``."""
    import functools

    import lcpfric.lcp as lcp_mod
    import lcpfric.problem as problem_mod
    import lcpfric.stepping.basis as basis_mod

    post, getrs = lcp_mod.LCP.__post_init__, basis_mod.dgetrs
    B_prop = problem_mod.ContactProblem.B

    def counted_post(self):
        post(self)
        if self.M.ndim == 2 and not isinstance(self.M, _Counted):
            object.__setattr__(self, "M", self.M.view(_Counted))
            _Counted.n[0] = self.M.shape[0]

    def counted_getrs(lu, piv, b, *a, **kw):
        cols = 1 if b.ndim == 1 else b.shape[1]
        _Counted.tally[0] += lu.shape[0] ** 2 * cols / _Counted.n[0] ** 2
        return getrs(np.asarray(lu), piv, b, *a, **kw)

    B_new = functools.cached_property(lambda self: B_prop.func(self).view(_Counted))
    B_new.__set_name__(problem_mod.ContactProblem, "B")
    lcp_mod.LCP.__post_init__, basis_mod.dgetrs = counted_post, counted_getrs
    problem_mod.ContactProblem.B = B_new
    _Counted.tally[0] = 0.0
    try:
        out = fn()
    finally:
        lcp_mod.LCP.__post_init__, basis_mod.dgetrs = post, getrs
        problem_mod.ContactProblem.B = B_prop
    return out, _Counted.tally[0]


def _matvec_time(M) -> float:
    w = np.ones(M.shape[0])
    return _timed(lambda: M @ w, 50)[1]


def measure(k: int, repeat: int, predict: bool = True) -> dict:
    prob = springs.chain(k, seed=1)
    lcp = prob.lcp()
    s, cold_t = _timed(lambda: lcpfric.solve(lcp), max(repeat, 9))  # noisy: many
    path, t_path = _timed(lambda: lcpfric.follow(prob, CYCLE, predict=predict),
                          repeat if predict else 1)
    steps = len(path.steps)
    events = sum(1 for _, e in path.events() if str(e.kind) == "status change")
    path_cold = []
    for j in np.linspace(1, steps - 2, 15).astype(int):
        st, nxt = path.steps[j], path.steps[j + 1]
        state = ContactState(st.load, st.P, st.S_T, st.D_n, st.slip, st.q)
        lcp_j = prob.lcp(state, nxt.load)
        path_cold.append(_timed(lambda lcp_j=lcp_j: lcpfric.solve(lcp_j), 1)[1])
    solves = sum(st.solves for st in path.steps)
    counted, products = count_products(
        lambda: lcpfric.follow(springs.chain(k, seed=1), CYCLE, predict=predict))
    assert len(counted.steps) == steps  # the same path, counted
    return dict(products=products / steps, matvecs=t_path / steps / _matvec_time(lcp.M),
                k=k, n=lcp.n, mode="predicted" if predict else "trial solves",
                cold_ms=cold_t * 1e3, cold_pivots=s.iterations, steps=steps, events=events,
                solves=solves, path_s=t_path, per_step_ms=t_path / steps * 1e3,
                ratio=t_path / steps / cold_t, complete=path.complete,
                path_cold_ms=float(np.median(path_cold)) * 1e3,
                ratio_path=t_path / steps / float(np.median(path_cold)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[100, 400])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--trial", action="store_true",
                    help="also time the path with a trial solve at every step")
    out_option(ap)
    args = ap.parse_args(argv)
    load_compiled_loop()  # as engine="auto" has it once a process has pivoted a second
    rows = []
    for k in args.sizes:
        rows.append(measure(k, args.repeat))
        if args.trial:
            rows.append(measure(k, args.repeat, predict=False))
    lines = ["| k | n | stepper | cold solve ms (pivots) | steps | status-change events | "
             "backend solves | path s | per step ms | per step / cold | cold solve of path "
             "LCPs ms | per step / that | products with M per step | per step ÷ one M·w |",
             "|" + "---|" * 14]
    for r in rows:
        lines.append(f"| {r['k']} | {r['n']} | {r['mode']} | {r['cold_ms']:.1f} "
                     f"({r['cold_pivots']}) | {r['steps']} | {r['events']} | {r['solves']} | "
                     f"{r['path_s']:.2f} | {r['per_step_ms']:.2f} | {r['ratio']:.3f} | "
                     f"{r['path_cold_ms']:.1f} | {r['ratio_path']:.3f} | "
                     f"{r['products']:.2f} | {r['matvecs']:.1f} |")
    table = "\n".join(lines)
    print(table)
    if args.out is None:
        return rows
    out = args.out / "bench_stepper.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("# Sensitivity stepper: cost per step vs a cold solve (same run)\n\n"
                   f"numpy {np.__version__}, Python {platform.python_version()}, "
                   f"{platform.machine()}; `python studies/bench_stepper.py "
                   f"{' '.join(sys.argv[1:] if argv is None else argv)}`\n\n{table}\n")
    return rows


if __name__ == "__main__":
    main()

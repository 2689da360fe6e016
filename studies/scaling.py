"""How the cost grows with the problem: cold solves, one event step and whole histories
against n, and Example 1's parts against its mesh, with one dense LU of the same n as the
yardstick measured in the same case.

Cases (``part``):

* ``cold``: a cold solve of the friction LCP of eq. (43) of a rigid parabolic punch on an
  elastic half-plane with k contact nodes (``studies/bench_lemke.py::punch_problem``,
  n = 3k, k = 20 … 1000), by Lemke and by the two fastest QP backends installed (proxqp,
  osqp; the Tresca fixed point), each with ``lu_s``, one ``scipy.linalg.lu_factor`` of a
  random matrix of the same n, timed in the same case;
* ``history``: the sensitivity stepper on ``springs.chain(k, seed=1)`` over
  λ 0 → 1 → −1 → 1 (n = 3k; every node slips in turn), the whole history and its time per
  step, with the LU of its M;
* ``fe``: Example 1 (``lcpfric.scenes.layer``) at refine 1 … 20, CPU seconds of: the meshes
  and the pairing of the contact nodes; the stiffness assembly (scikit-fem, both bodies);
  the condensation; the rest of the build (B, the problem and its checks); the history.

Every time is the median of ``repeat`` runs (3; 1 for the largest FE meshes) on one BLAS
thread. The report fits a growth exponent per part (least squares of log t against log n
over the sizes from n ≥ 300, or dofs ≥ 10⁴ for the FE parts) and draws every part against
n with the LU beside it.

Run: ``lcpfric study scaling`` (writes ``studies/results/scaling.{jsonl,csv,md,png}``; about
10 minutes serially on a 2-core machine), ``python studies/scaling.py --quick`` (the small
sizes only). A case that fails is recorded, and the study carries on.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from bench_lemke import punch_problem  # noqa: E402

import lcpfric  # noqa: E402
from lcpfric.study import Study, machines, run_study  # noqa: E402

OUT = os.path.join(HERE, "results")
PNG = os.path.join(OUT, "scaling.png")
COLD_K = (20, 50, 100, 200, 400, 700, 1000)
QP_K = (20, 50, 100, 200, 400, 700)
QP = ("proxqp", "osqp")
CHAIN_K = (20, 50, 100, 200, 400, 1000)
REFINE = (1, 2, 4, 8, 12, 16, 20)
FIT_FROM = dict(n=300, dofs=1e4)


def cases(quick: bool = False) -> list[dict]:
    small = (lambda ks: [k for k in ks if k <= 100]) if quick else (lambda ks: list(ks))
    out = [dict(part="cold", backend="lemke", k=k) for k in small(COLD_K)]
    out += [dict(part="cold", backend=b, k=k) for b in QP
            if b in lcpfric.available_backends() for k in small(QP_K)]
    out += [dict(part="history", backend="lemke", k=k) for k in small(CHAIN_K)]
    out += [dict(part="fe", backend="lemke", k=r) for r in REFINE if not quick or r <= 2]
    return out


def _median(fn, repeat: int, clock=time.perf_counter):
    times, out = [], None
    for _ in range(repeat):
        t0 = clock()
        out = fn()
        times.append(clock() - t0)
    return statistics.median(times), out


def _lu(n: int, repeat: int = 3) -> float:
    """One dense LU of size n (a random matrix: the M of eq. (43) with rigid-body unknowns
    is singular by construction, its q− columns the negatives of the q+ ones)."""
    import scipy.linalg as sla

    A = np.random.default_rng(0).standard_normal((n, n))
    return _median(lambda: sla.lu_factor(A, check_finite=False), repeat)[0]


def run_case(case: dict) -> dict:
    from benchtools import load_compiled_loop

    from lcpfric.threads import blas_limit

    load_compiled_loop()  # what is timed is the loop, not when engine="auto" loads it

    with blas_limit(1):
        return {"cold": _cold, "history": _history, "fe": _fe}[case["part"]](case)


def _cold(case):
    lcp = punch_problem(case["k"]).lcp()
    opts = {} if case["backend"] == "lemke" else dict(tol=1e-8, time_limit=120.0)
    lcpfric.solve(lcp, case["backend"], **opts)  # loaded, compiled, warmed
    t, sol = _median(lambda: lcpfric.solve(lcp, case["backend"], **opts), 3)
    its = sol.iterations  # pivots, or a fixed point's {"outer": …, "inner": …}
    its = f"{its['outer']} outer, {its['inner']} inner" if isinstance(its, dict) else int(its)
    return dict(n=lcp.n, seconds_part=t, lu_s=_lu(lcp.n), found=bool(sol.found),
                iterations=its)


def _history(case):
    from lcpfric import springs

    prob = springs.chain(case["k"], seed=1)
    lcpfric.follow(prob, [0.0, 0.2])  # warmed
    t, path = _median(lambda: lcpfric.follow(prob, [0.0, 1.0, -1.0, 1.0]), 3)
    return dict(n=prob.lcp().n, seconds_part=t, per_step_s=t / len(path.steps),
                steps=len(path.steps), lu_s=_lu(prob.lcp().n), found=bool(path.complete))


def _fe(case):
    import lcpfric.fem.model as fem_model
    from lcpfric.scenes.layer import layer, run

    refine = case["k"]
    parts: dict[str, float] = {}
    condense, flexibility = fem_model.condense, fem_model.ContactModel.flexibility

    def timed_condense(body, *a, **kw):
        c = time.process_time()
        _ = body.K  # the stiffness is assembled when first asked for: here, timed alone
        c1 = time.process_time()
        out = condense(body, *a, **kw)
        parts["stiffness"] = parts.get("stiffness", 0.0) + c1 - c
        parts["condensation"] = parts.get("condensation", 0.0) + time.process_time() - c1
        return out

    def timed_flexibility(self):
        parts["meshes"] = (time.process_time() - parts.pop("_start") - parts["stiffness"]
                           - parts["condensation"])
        return flexibility(self)

    layer(refine=1)  # loaded
    repeat = 3 if refine <= 8 else 1
    rows = []
    fem_model.condense = timed_condense
    fem_model.ContactModel.flexibility = timed_flexibility
    try:
        for _ in range(repeat):
            parts.clear()
            parts["_start"] = c0 = time.process_time()
            scene = layer(refine=refine)
            c1 = time.process_time()
            res = run(scene)
            c2 = time.process_time()
            built = parts["meshes"] + parts["stiffness"] + parts["condensation"]
            rows.append(dict(meshes=parts["meshes"], stiffness=parts["stiffness"],
                             condensation=parts["condensation"], problem=c1 - c0 - built,
                             history=c2 - c1))
    finally:
        fem_model.condense, fem_model.ContactModel.flexibility = condense, flexibility
    lcp = scene.problem.lcp()
    dofs = sum(b.ndof for b in scene.built.model.bodies.values())
    med = {key: statistics.median(r[key] for r in rows) for key in rows[0]}
    return dict(n=lcp.n, dofs=dofs, steps=len(res.path.steps), lu_s=_lu(lcp.n),
                found=bool(res.path.complete), **{f"{k}_s": v for k, v in med.items()})


# ------------------------------------------------------------------------------ report
FE_PARTS = ("meshes", "stiffness", "condensation", "problem", "history")


def series(df):
    """(label, x name, x, seconds) of every curve of the study, and the LU's per part."""
    ok = df[(df.status == "ok")] if "status" in df else df
    out = []
    for (part, backend), g in ok.groupby(["part", "backend"], sort=False):
        g = g.sort_values("k")
        if part == "fe":
            for p in FE_PARTS:
                out.append((f"Example 1: {p}", "dofs", g.dofs.to_numpy(float),
                            g[f"{p}_s"].to_numpy(float)))
        elif part == "cold":
            out.append((f"cold solve: {backend}", "n", g.n.to_numpy(float),
                        g.seconds_part.to_numpy(float)))
        else:
            out.append(("history: chain, per step", "n", g.n.to_numpy(float),
                        g.per_step_s.to_numpy(float)))
            out.append(("history: chain, whole", "n", g.n.to_numpy(float),
                        g.seconds_part.to_numpy(float)))
    lu = ok[ok.part != "fe"].drop_duplicates("n").sort_values("n")
    out.append(("one dense LU of the same n", "n", lu.n.to_numpy(float),
                lu.lu_s.to_numpy(float)))
    return out


def exponent(x, t, xname) -> float | None:
    keep = (x >= FIT_FROM[xname]) & (t > 0)
    if np.count_nonzero(keep) < 2:
        return None
    return float(np.polyfit(np.log(x[keep]), np.log(t[keep]), 1)[0])


def figure(curves, png: str) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.4))
    FigureCanvasAgg(fig)
    a1, a2 = fig.subplots(1, 2)
    marks = "osD^v<>p"
    for i, (label, xname, x, t) in enumerate(curves):
        ax = a2 if xname == "dofs" else a1
        style = dict(color="k", ls="--") if label.startswith("one dense LU") else {}
        ax.loglog(x, t, marker=marks[i % 8], ms=4, label=label, **style)
    a1.set(xlabel="LCP size n", ylabel="seconds (median, one BLAS thread)",
           title="Solves and histories against n")
    a2.set(xlabel="degrees of freedom of both bodies", ylabel="CPU seconds",
           title="Example 1 (refine 1 … 20): the parts")
    for a in (a1, a2):
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def _g(v, fmt=".3g") -> str:
    return "—" if v is None or not math.isfinite(v) else format(v, fmt)


def report(df, png: str | None = PNG) -> str:
    from lcpfric.scenes.report import markdown_table

    curves = series(df)
    md = ["# Scaling: cost against problem size", "", machines(df), "",
          "Times are medians of repeated runs on one BLAS thread (FE parts: CPU seconds). "
          "Cold solves: friction LCPs of eq. (43) of a rigid punch on a half-plane, n = 3k; "
          "QP backends on the Tresca fixed point at tol 1e-8. History: the sensitivity "
          "stepper on `springs.chain(k, seed=1)` over λ 0 → 1 → −1 → 1. Example 1: the "
          "layer on a half-plane at refine 1 … 20.  Exponents: least squares of log t on log n "
          f"over n ≥ {FIT_FROM['n']} (FE: dofs ≥ {FIT_FROM['dofs']:.0e}).", ""]
    rows = []
    for label, xname, x, t in curves:
        rows.append({"part": label, "sizes": f"{xname} {int(x.min())} … {int(x.max())}",
                     "seconds at the largest": _g(float(t[-1])),
                     "growth exponent": _g(exponent(x, t, xname), ".2f")})
    md += [markdown_table(rows), ""]
    if png and curves:
        figure(curves, png)
        md += [f"![scaling]({os.path.basename(png)})", "",
               "*Figure: left, cold solves (Lemke and QP backends), the stepper's history "
               "on a spring chain (whole, and per step) and one dense LU of the same n "
               "(dashed) against n; right, Example 1's build parts and history against the "
               "bodies' degrees of freedom (log-log).*", ""]
    ok = df[df.status == "ok"] if "status" in df else df
    for part, title, cols in (
            ("cold", "Cold solves", ["backend", "k", "n", "iterations", "found",
                                     "seconds_part", "lu_s"]),
            ("history", "Histories", ["k", "n", "steps", "found", "seconds_part",
                                      "per_step_s", "lu_s"]),
            ("fe", "Example 1", ["k", "dofs", "n", "steps", "meshes_s", "stiffness_s",
                                 "condensation_s", "problem_s", "history_s", "lu_s"])):
        g = ok[ok.part == part]
        if len(g):
            recs = []
            for _, r in g.sort_values(["backend", "k"]).iterrows():
                rec = {c: (_g(float(r[c])) if isinstance(r[c], float) else r[c]) for c in cols}
                if "seconds_part" in rec:
                    rec["÷ LU"] = _g(float(r.seconds_part) / float(r.lu_s), ".2f")
                recs.append(rec)
            md += [f"## {title}", "", markdown_table(recs), ""]
    failed = df[df.status == "failed"] if "status" in df else df.iloc[:0]
    if len(failed):
        md += ["## Cases that failed", "",
               markdown_table(failed[["part", "backend", "k", "error"]].to_dict("records"))]
    return "\n".join(md)


STUDY = Study("scaling", cases, run_case, report,
              description="Cold solves, histories and Example 1's parts against size, with "
                          "one dense LU of the same n.")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=OUT)
    args = ap.parse_args(argv)
    study = Study("scaling", cases(args.quick), run_case, report,
                  description=STUDY.description)
    res = run_study(study, args.out)
    print(res.report.read_text())


if __name__ == "__main__":
    main()

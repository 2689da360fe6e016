"""Mesh convergence of Example 1 (layer on a half-plane) against Comninou & Barber (1983).

For refinements 1, 2, 4, 8 (39, 77, 153, 305 contact nodes; every mesh interval split in
``refine``, so the meshes are nested on the interface) at the default layer length and block
size, and at refine 4 with the layer's half-length and the half-plane block varied, it
records the first-slip λ, the back-slip onset, the slip-zone ends at A and B and the reload
threshold (the smallest λ₁ with slip on reloading, by bisection over λ₁). The goals (issue
6): first slip within 0.5 % of 2.03 at the finest mesh, slip-zone ends within 0.05a of
C&B's −1.4445 … −0.4 and 0.4039 … 1.4391, reload threshold within 2 % of 3.1. It also runs
every installed backend on the paper mesh and compares its events with Lemke's.

Run: ``lcpfric study layer_convergence [--executor processes]`` (18 cases; 31 s wall
serially, measured with ``time`` on a 2-core machine), or
``python studies/layer_convergence.py [--quick]`` (refine ≤ 2).
The study engine (:mod:`lcpfric.study`) journals each case as it finishes, so an interrupted
run resumes and a case that raises is recorded; it writes
``studies/results/layer_convergence.{jsonl,csv,md}``. The backend cases stop a backend after
``BACKEND_SECONDS`` (an alarm signal: serial and processes executors).
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings

import numpy as np
import pandas as pd

import lcpfric
from lcpfric.scenes.layer import COMNINOU_BARBER, layer, reload_threshold, run
from lcpfric.scenes.report import backend_rows, markdown_table
from lcpfric.study import Study, run_study
from lcpfric.testing import time_limit

OUT = os.path.join(os.path.dirname(__file__), "results")
CB = COMNINOU_BARBER
GOALS = dict(first_slip=0.005, zone=0.05, threshold=0.02)  # issue 6


def cases(quick: bool = False) -> list[dict]:
    refs = (1, 2) if quick else (1, 2, 4, 8)
    out = [dict(part="mesh", series="refine", refine=r) for r in refs]
    r = refs[-1] if quick else 4
    out += [dict(part="mesh", series="layer length", refine=r, half_length=h)
            for h in (8.0, 32.0)]
    out += [dict(part="mesh", series="block size", refine=r, block=b) for b in (40.0, 160.0)]
    out += [dict(part="backend", backend=b) for b in lcpfric.available_backends()]
    return out


def run_case(case: dict) -> dict:
    row = one(case) if case["part"] == "mesh" else backend(case["backend"])
    return {k: v for k, v in row.items() if k not in case}


def one(case: dict) -> dict:
    kw = {k: v for k, v in case.items() if k not in ("part", "series")}
    t0 = time.perf_counter()
    sc = layer(**kw)
    t1 = time.perf_counter()
    res = run(sc)
    t2 = time.perf_counter()
    thr, trials = reload_threshold(sc, rtol=2e-4)
    t3 = time.perf_counter()
    p = sc.params
    return dict(refine=p["refine"], nodes=sc.problem.k,
                quads_layer=sc.quads[0], quads_half=sc.quads[1],
                half_length=p["half_length"], block=p["block"],
                first_slip=res.first_slip, back_slip=res.back_slip,
                A_lo=_one(res.zones_A)[0], A_hi=_one(res.zones_A)[1],
                B_lo=_one(res.zones_B)[0], B_hi=_one(res.zones_B)[1],
                reload_slip=res.reload_slip, threshold=thr, trials=len(trials),
                steps=" ".join(map(str, res.steps)), build_s=t1 - t0, history_s=t2 - t1,
                threshold_s=t3 - t2)


def _one(zones):
    """The one slip zone at A or B (C&B's solution has one: a mesh that gives several is not
    what this table compares), else NaN ends."""
    return zones[0] if len(zones) == 1 else (float("nan"), float("nan"))


BACKEND_SECONDS = 120  # per backend; the slowest case that finishes took 0.8 s


def backend(name: str) -> dict:
    """One backend on the paper mesh against Lemke (the ``lemke`` case: the reference)."""
    sc = layer()
    ref = run(sc, "lemke")
    if name == "lemke":
        return backend_rows(ref, {})[0]
    try:
        with warnings.catch_warnings(), time_limit(BACKEND_SECONDS):
            warnings.simplefilter("ignore")
            res = run(sc, name, tol=1e-8, accuracy="high")
    except lcpfric.LcpfricError as exc:  # "step j: the solve at λ = … failed (why)"
        msg = str(exc)
        res = f"{msg.split(':', 1)[0]}, {msg.split('failed (', 1)[-1][:-1]}"
    except TimeoutError as exc:
        res = str(exc)
    return backend_rows(ref, {name: res})[1]


def goals(df: pd.DataFrame) -> list[dict]:
    f = df[df.series == "refine"].sort_values("refine").iloc[-1]
    zone_err = max(abs(f.A_lo - CB["zone_A"][0]), abs(f.A_hi - CB["zone_A"][1]),
                   abs(f.B_lo - CB["zone_B"][0]), abs(f.B_hi - CB["zone_B"][1]))
    rows = [
        ("first slip λ within 0.5 % of 2.03", f.first_slip / CB["first_slip"] - 1,
         GOALS["first_slip"], "relative"),
        ("slip-zone ends within 0.05a of C&B", zone_err, GOALS["zone"], "in a"),
        ("reload threshold within 2 % of 3.1", f.threshold / CB["reload_threshold"] - 1,
         GOALS["threshold"], "relative"),
    ]
    return [dict(goal=g, finest_mesh=f"{int(f.nodes)} nodes", error=f"{e:+.4g} ({u})",
                 met="yes" if abs(e) <= lim else "NO") for g, e, lim, u in rows]


def notes(df: pd.DataFrame, bk: list[dict]) -> list[str]:
    """What the series show, computed from the table."""
    ref = df[df.series == "refine"].sort_values("refine")
    mid = ref[ref.refine == 4] if (ref.refine == 4).any() else ref.iloc[[-1]]
    base = mid.iloc[0]
    out = ["## Notes", ""]
    d = np.diff(ref.first_slip.to_numpy())
    ends = ref[["A_lo", "A_hi", "B_lo", "B_hi"]].to_numpy()
    moves = np.abs(np.diff(ends, axis=0)).max(axis=1) / (0.25 / ref.refine.to_numpy()[:-1])
    out.append("- Refinement: the first-slip λ changes by "
               + ", ".join(f"{x:+.4f}" for x in d) + " per refinement "
               f"({', '.join(str(int(n)) for n in ref.nodes)} nodes); the slip-zone ends move "
               "by at most " + ", ".join(f"{x:.2f}" for x in moves) + " of the coarser "
               "spacing, and the threshold varies by "
               f"{np.ptp(ref.threshold.to_numpy()) / ref.threshold.mean():.2%} over the series.")
    for study, col in (("layer length", "half_length"), ("block size", "block")):
        sub = df[df.series == study]
        parts = [f"{col} {r[col]:g}: first slip {r.first_slip / base.first_slip - 1:+.2%}, "
                 f"threshold {r.threshold / base.threshold - 1:+.2%}" for _, r in sub.iterrows()]
        out.append(f"- Truncation ({study}, against {col} {base[col]:g} at "
                   f"{int(base.nodes)} nodes): " + "; ".join(parts) + ".")
    done = [r for r in bk[1:] if r["same_sequence"] in ("yes", "no")]
    same = [r["backend"] for r in done if r["same_sequence"] == "yes"]
    failed = [r["backend"] for r in bk[1:] if r not in done]
    out += [f"- Backends: {len(same)} of the {len(done)} that finish reproduce Lemke's event "
            f"sequence ({', '.join(same) or 'none'}); failed: {', '.join(failed) or 'none'} "
            "(the reason is in the table).", ""]
    return out


def report(df: pd.DataFrame) -> str:
    ok = df[df.status == "ok"]
    mesh = ok[ok.part == "mesh"].copy()
    mesh["order"] = mesh.series.map({"refine": 0, "layer length": 1, "block size": 2})
    mesh = mesh.sort_values(["order", "nodes", "half_length", "block"])
    bk = ok[ok.part == "backend"]
    bk = pd.concat([bk[bk.backend == "lemke"], bk[bk.backend != "lemke"]])
    bk = bk[["backend", "events", "same_sequence", "max_dlambda", "steps", "solve_s"]]
    bk = bk.astype(object).where(bk.notna(), "—").to_dict("records")
    failed = df[df.status == "failed"]
    show = mesh[["series", "nodes", "half_length", "block", "first_slip", "back_slip", "A_lo",
                 "A_hi", "B_lo", "B_hi", "threshold", "steps", "history_s"]]
    md = [
        "# Example 1: mesh convergence and truncation", "",
        f"`lcpfric study layer_convergence` on "
        f"{platform.processor() or platform.machine()}, Python {platform.python_version()}, "
        f"numpy {np.__version__}, lcpfric {lcpfric.__version__}. λ in units of P₀a, x in a; "
        "zone ends midway between the outermost slipping node and its sticking neighbour; "
        "threshold by bisection over λ₁ (relative bracket 2e-4); backend Lemke.", "",
        "Comninou & Barber (1983): first slip 2.03, zone A −1.4445 … −0.4, zone B 0.4039 … "
        "1.4391, threshold 3.1. Paper: 2.054, −1.5 … −0.5, back slip −2.057, 0.5 … 1.5, "
        "3.051.", "",
        "## Goals (finest mesh of the refinement series)", "", markdown_table(goals(mesh)),
        "## All cases", "", markdown_table(show.to_dict("records")), *notes(mesh, bk),
        "## Backends on the paper mesh (tresca fixed point, accuracy high, certificate 1e-8)",
        "", markdown_table(bk),
    ]
    if len(failed):
        md += ["## Cases that raised", "",
               markdown_table(failed[["part", "series", "backend", "error"]]
                              .astype(object).where(failed.notna(), "").to_dict("records"))]
    return "\n".join(md)


STUDY = Study("layer_convergence", cases, run_case, report,
              description="Example 1 against mesh size and truncation; every backend.")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--executor", default="serial")
    args = ap.parse_args(argv)
    study = Study("layer_convergence", cases(args.quick), run_case, report,
                  description=STUDY.description)
    res = run_study(study, OUT, executor=args.executor)
    print(res.report.read_text())


if __name__ == "__main__":
    main()

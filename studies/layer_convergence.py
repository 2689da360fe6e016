"""Mesh convergence of Example 1 (layer on a half-plane) against Comninou & Barber (1983).

For refinements 1, 2, 4, 8 (39, 77, 153, 305 contact nodes; every mesh interval split in
``refine``, so the meshes are nested on the interface) at the default layer length and block
size, and at refine 4 with the layer's half-length and the half-plane block varied, it
records the first-slip λ, the back-slip onset, the slip-zone ends at A and B and the reload
threshold (the smallest λ₁ with slip on reloading, by bisection over λ₁). The goals (issue
6): first slip within 0.5 % of 2.03 at the finest mesh, slip-zone ends within 0.05a of
C&B's −1.4445 … −0.4 and 0.4039 … 1.4391, reload threshold within 2 % of 3.1. It also runs
every installed backend on the paper mesh and compares its events with Lemke's.

Run: ``python studies/layer_convergence.py`` (about 10 minutes on a busy 2-core machine;
``--quick`` for refine ≤ 2; ``--reuse`` keeps the cases of the CSV and reruns only the
backends), writing ``studies/results/layer_convergence.{csv,md}``.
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
from lcpfric.testing import time_limit

OUT = os.path.join(os.path.dirname(__file__), "results")
CB = COMNINOU_BARBER
GOALS = dict(first_slip=0.005, zone=0.05, threshold=0.02)  # issue 6


def cases(quick: bool):
    refs = (1, 2) if quick else (1, 2, 4, 8)
    out = [dict(study="refine", refine=r) for r in refs]
    r = refs[-1] if quick else 4
    out += [dict(study="layer length", refine=r, half_length=h) for h in (8.0, 32.0)]
    out += [dict(study="block size", refine=r, block=b) for b in (40.0, 160.0)]
    return out


def one(case: dict) -> dict:
    kw = {k: v for k, v in case.items() if k != "study"}
    t0 = time.perf_counter()
    sc = layer(**kw)
    t1 = time.perf_counter()
    res = run(sc)
    t2 = time.perf_counter()
    thr, trials = reload_threshold(sc, rtol=2e-4)
    t3 = time.perf_counter()
    p = sc.params
    return dict(study=case["study"], refine=p["refine"], nodes=sc.problem.k,
                quads_layer=sc.quads[0], quads_half=sc.quads[1],
                half_length=p["half_length"], block=p["block"],
                first_slip=res.first_slip, back_slip=res.back_slip,
                A_lo=res.zone_A[0], A_hi=res.zone_A[1], B_lo=res.zone_B[0], B_hi=res.zone_B[1],
                reload_slip=res.reload_slip, threshold=thr, trials=len(trials),
                steps=" ".join(map(str, res.steps)), build_s=t1 - t0, history_s=t2 - t1,
                threshold_s=t3 - t2)


BACKEND_SECONDS = 120  # per backend; the slowest that finishes takes about 1 s


def backends() -> list[dict]:
    sc = layer()
    ref = run(sc, "lemke")
    others = {}
    for name in lcpfric.available_backends():
        if name == "lemke":
            continue
        try:
            with warnings.catch_warnings(), time_limit(BACKEND_SECONDS):
                warnings.simplefilter("ignore")
                others[name] = run(sc, name, tol=1e-8, accuracy="high")
        except lcpfric.LcpfricError as exc:  # "step j: the solve at λ = … failed (why)"
            msg = str(exc)
            others[name] = f"{msg.split(':', 1)[0]}, {msg.split('failed (', 1)[-1][:-1]}"
        except TimeoutError as exc:
            others[name] = str(exc)
    return backend_rows(ref, others)


def goals(df: pd.DataFrame) -> list[dict]:
    f = df[df.study == "refine"].iloc[-1]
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
    ref = df[df.study == "refine"]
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
        sub = df[df.study == study]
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


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--reuse", action="store_true",
                    help="take the cases from the committed CSV; rerun only the backends")
    args = ap.parse_args(argv)
    csv = os.path.join(OUT, "layer_convergence.csv")
    if args.reuse:
        df = pd.read_csv(csv)
    else:
        rows = []
        for c in cases(args.quick):
            rows.append(one(c))
            print({k: rows[-1][k] for k in ("study", "nodes", "half_length", "block",
                                             "first_slip", "threshold", "history_s")},
                  flush=True)
        df = pd.DataFrame(rows)
        os.makedirs(OUT, exist_ok=True)
        df.to_csv(csv, index=False)
    bk = backends()
    show = df[["study", "nodes", "half_length", "block", "first_slip", "back_slip", "A_lo",
               "A_hi", "B_lo", "B_hi", "threshold", "steps", "history_s"]]
    md = [
        "# Example 1: mesh convergence and truncation", "",
        f"`python studies/layer_convergence.py{' --quick' if args.quick else ''}"
        f"{' --reuse' if args.reuse else ''}` on "
        f"{platform.processor() or platform.machine()}, Python {platform.python_version()}, "
        f"numpy {np.__version__}, lcpfric {lcpfric.__version__}. λ in units of P₀a, x in a; "
        "zone ends midway between the outermost slipping node and its sticking neighbour; "
        "threshold by bisection over λ₁ (relative bracket 2e-4); backend Lemke.", "",
        "Comninou & Barber (1983): first slip 2.03, zone A −1.4445 … −0.4, zone B 0.4039 … "
        "1.4391, threshold 3.1. Paper: 2.054, −1.5 … −0.5, back slip −2.057, 0.5 … 1.5, "
        "3.051.", "",
        "## Goals (finest mesh of the refinement series)", "", markdown_table(goals(df)),
        "## All cases", "", markdown_table(show.to_dict("records")), *notes(df, bk),
        "## Backends on the paper mesh (tresca fixed point, accuracy high, certificate 1e-8)",
        "", markdown_table(bk),
    ]
    with open(os.path.join(OUT, "layer_convergence.md"), "w", encoding="utf-8") as f:
        f.write("\n".join(md))
    print("\n".join(md))


if __name__ == "__main__":
    main()

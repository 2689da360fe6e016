"""The report of ``studies/stepping.py``, built from its table alone: per history a table
over N, a summary computed from those tables (log-log slope of the event-load error, whether
the final state agrees, time ratios) and one figure (event-load error and final-state error
against N)."""

from __future__ import annotations

import math
import os
import platform

import numpy as np
import pandas as pd

import lcpfric
from lcpfric.scenes.report import markdown_table

OUT_OF_PHASE = "two nodes, out of phase"
PATH_DEPENDENT = "two nodes, path-dependent"
SPRINGS = ("two nodes", "chain of 20, seed 1", OUT_OF_PHASE, PATH_DEPENDENT)
HISTORIES = (*SPRINGS, "Example 1", "Example 2")
NS = (10, 30, 100, 300, 1000)
AGREE = 1e-8
WHAT = {"two nodes": "`springs.two_nodes()`, λ 0 → 1 → −1 → 1",
        "chain of 20, seed 1": "`springs.chain(20, seed=1)`, λ 0 → 1 → −1 → 1",
        OUT_OF_PHASE: "`springs.two_nodes()` under non-proportional loading: a normal pattern "
                      "N (amplitude 0, 0.5, 0, −0.3, 0 at t = 0 … 4) and the tangential one Q "
                      "(0, 1, −1, 0 at t = 0, 1.5, 3, 4) out of phase, two periods; loads "
                      "and event errors in pseudo-time t (A = 8, the end of the history)",
        PATH_DEPENDENT: "`springs.two_nodes(mu=0.7, k_c=1.75, k_s=1.2, …)` (an inclined "
                        "spring couples node 0's normal and tangential motion) under a normal "
                        "pattern (0, 0.9, −0.9, 0.9, 0 at t = 0 … 4) and a tangential one "
                        "(0, 1, −1, 0 at t = 0, 1.5, 3, 4) out of phase, two periods: a slip "
                        "that is not monotone inside an increment, so the fixed path's end "
                        "state depends on its increments (`studies/stepping.py`, "
                        "`path_dependent`)",
        "Example 1": "the layer on a half-plane, paper mesh, λ 0 → λ₁ → −λ₁ → λ₁",
        "Example 2": "the valve, cotter and retainer, default mesh, one lift cycle (μ 0.3)"}
PNG = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results", "stepping.png")


def _num(v) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and math.isfinite(v)


def _g(v, fmt=".3g") -> str:
    return format(float(v), fmt) if _num(v) else "—"


def _label(r) -> str:
    return "sensitivity" if r.strategy == "sensitivity" else f"fixed, N = {int(r.increments)}"


def history_table(h: pd.DataFrame) -> str:
    return markdown_table([{
        "strategy": _label(r), "steps": int(r.steps) if _num(r.get("steps")) else "—",
        "events found / ref.": f"{int(r.matched)} / {int(r.ref_events)}"
        if _num(r.get("matched")) else "—",
        "missed": int(r.missed) if _num(r.get("missed")) else "—",
        "max \\|Δλ_e\\| / A": _g(r.get("max_event_err_rel"), ".2g"),
        "mean \\|Δλ_e\\| / A": _g(r.get("mean_event_err_rel"), ".2g"),
        "final-state error": _g(r.get("final_err"), ".2g"),
        "peak-state error": _g(r.get("peak_err"), ".2g"),
        "wall (s)": _g(r.get("wall_s")), "sensitivity (s)": _g(r.get("ref_seconds")),
        "time ratio": _g(r.get("time_ratio")),
        "error": r.get("error_text") or ""} for _, r in h.iterrows()])


def _fixed(h: pd.DataFrame) -> pd.DataFrame:
    return h[(h.strategy == "fixed") & (h.error_text.fillna("") == "")].sort_values(
        "increments")


def slope(f: pd.DataFrame) -> float | None:
    """The log-log slope of the max event-load error against N (positive errors only)."""
    f = f[f.max_event_err_rel.astype(float) > 0]
    if len(f) < 3:
        return None
    return float(np.polyfit(np.log(f.increments.astype(float)),
                            np.log(f.max_event_err_rel.astype(float)), 1)[0])


def notes(df: pd.DataFrame, hist: list[str]) -> list[str]:
    out = ["## Summary", ""]
    for name in hist:
        h = df[df.history == name]
        f = _fixed(h)
        ref = h[h.strategy == "sensitivity"]
        r0 = h.iloc[0]
        s = f"- **{name}**"
        if _num(r0.get("ref_events")):
            s += (f" ({int(r0.ref_events)} reference events in {int(r0.ref_steps)} "
                  f"sensitivity steps)")
        bad = h[h.error_text.fillna("") != ""]
        if len(bad):
            s += "; failed: " + ", ".join(f"{_label(r)} ({r.error_text})"
                                          for _, r in bad.iterrows())
        if len(f):
            e = f.max_event_err_rel.astype(float)
            s += (f": max |Δλ_e|/A from {e.iloc[0]:.2g} (N = {int(f.increments.iloc[0])}) "
                  f"to {e.iloc[-1]:.2g} (N = {int(f.increments.iloc[-1])})")
            k = slope(f)
            s += f", log-log slope {k:.2f}" if k is not None else ", no slope fitted"
            b = (f.max_event_err.astype(float) <= f.max_segment.astype(float)
                 / f.increments.astype(float) * (1 + 1e-9)).all()
            over = f[f.max_event_err.astype(float) > f.max_segment.astype(float)
                     / f.increments.astype(float) * (1 + 1e-9)]
            s += ("; every error within one increment (longest segment / N)" if b else
                  "; the error exceeds one increment at N = "
                  + ", ".join(str(int(c)) for c in over.increments)
                  + (" (where events are missed, so the k-th arrival pairs with a later "
                     "reference event)" if (over.missed.astype(int) > 0).all() else ""))
            m = f.missed.astype(int)
            s += "; no event missed" if (m == 0).all() else (
                "; missed events " + ", ".join(f"{int(n)} at N = {int(c)}" for n, c in
                                                zip(m, f.increments, strict=True) if n))
            pe = np.maximum(f.final_err.astype(float), f.peak_err.astype(float))
            ok = f[pe.values <= AGREE]
            worst = float(pe.max())
            if len(ok) == len(f):
                s += (f"; final and peak states agree with the sensitivity path at every N "
                      f"(worst relative error {worst:.2g})")
            elif len(ok):
                s += (f"; final/peak states agree within {AGREE:g} at N = "
                      + ", ".join(str(int(c)) for c in ok.increments)
                      + ", not at N = " + ", ".join(str(int(c)) for c in f.increments
                                                    if c not in set(ok.increments))
                      + f" (worst {worst:.2g})")
            else:
                s += (f"; final/peak states differ at every N (from {pe.iloc[0]:.2g} at N = "
                      f"{int(f.increments.iloc[0])} to {pe.iloc[-1]:.2g} at N = "
                      f"{int(f.increments.iloc[-1])}): not within {AGREE:g} in this grid")
            if len(f) >= 2 and pe.iloc[-1] > 0 and pe.iloc[0] > 0:
                k = math.log(pe.iloc[-1] / pe.iloc[0]) / math.log(
                    f.increments.iloc[-1] / f.increments.iloc[0])
                trend = "falls" if k < -0.2 else "grows" if k > 0.2 else "is flat"
                s += (f"; the state error {trend} with N (log-log slope {k:.2f}"
                      + (": the fixed path converges to the sensitivity path's state, a "
                         "path dependence" if k < -0.5 else ": as per-solve round-off accumulating "
                         "over the increments would" if k > 0.2 else "") + ")")
            t = f.time_ratio.astype(float)
            s += f"; time ratio fixed/sensitivity {t.min():.3g}–{t.max():.3g}"
        if len(ref) and _num(ref.time_ratio.iloc[0]):
            s += f"; sensitivity run twice: ratio {ref.time_ratio.iloc[0]:.3g} (noise)"
        out.append(s + ".")
    return out + [""]


def figure(df: pd.DataFrame, hist: list[str], png: str) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12.5, 4.2))
    FigureCanvasAgg(fig)
    a1, a2 = fig.subplots(1, 2)
    marks = "osD^v<>"
    for i, name in enumerate(hist):
        f = _fixed(df[df.history == name])
        if not len(f):
            continue
        n = f.increments.astype(float)
        e = f.max_event_err_rel.astype(float)
        a1.loglog(n[e > 0], e[e > 0], marker=marks[i % 7], label=name)
        pe = np.maximum(f.final_err.astype(float), f.peak_err.astype(float))
        a2.loglog(n, np.maximum(pe, 1e-17), marker=marks[i % 7], label=name)
    ns = np.array([min(NS), max(NS)], float)
    a1.loglog(ns, 2.0 / ns, "k--", lw=1, label="2/N (one increment of a\nsegment of length 2A)")
    a1.set(xlabel="increments per segment N", ylabel="max |Δλ_e| / A",
           title="Event-load error of the fixed path")
    a2.axhline(AGREE, color="grey", ls=":", lw=1)
    a2.text(min(NS), AGREE * 1.6, f"{AGREE:g}", color="grey", fontsize=8)
    a2.set(xlabel="increments per segment N", ylabel="max(e_final, e_peak)",
           title="State error at the end and at the load peaks")
    for a in (a1, a2):
        a.grid(True, which="both", alpha=0.3)
    # one legend for both panels (the same histories), beside them: inside it hid curves
    handles, labels = a1.get_legend_handles_labels()
    fig.legend(handles, labels, loc="center right", fontsize=8)
    fig.tight_layout(rect=(0, 0, 0.78, 1))
    fig.savefig(png, dpi=120)


def report(df: pd.DataFrame, png: str | None = PNG) -> str:
    failed = df[df.status == "failed"] if "status" in df else df.iloc[:0]
    ok = df[df.status == "ok"] if "status" in df else df
    if "error_text" not in ok:
        ok = ok.assign(error_text="")
    hist = [h for h in HISTORIES if h in set(ok.history)] + sorted(set(ok.history)
                                                                    - set(HISTORIES))
    ok = ok.assign(_h=ok.history.map(hist.index),
                   _n=ok.increments.astype(float)).sort_values(["_h", "_n"])
    md = ["# Fixed load increments against the sensitivity stepper", "",
          f"`lcpfric study stepping` on {platform.processor() or platform.machine()} "
          f"({os.cpu_count()} CPUs), Python {platform.python_version()}, numpy "
          f"{np.__version__}, pandas {pd.__version__}, lcpfric {lcpfric.__version__}; "
          "Lemke for every solve. Fixed, N: N equal increments per segment, one exact LCP "
          "each; sensitivity: the stepper from one status change to the next (the "
          "reference, run first in every case; its own row runs it twice). Δλ_e: for each "
          "reference status change (segment, node, new status) at load λ_ref, the load of "
          "the fixed path's first step in that segment at whose end the node has the new "
          "status, minus λ_ref (the k-th such arrival for the k-th reference event of the "
          "key); A: the amplitude max |λ|; missed: reference events the fixed path never "
          "shows. Final-state error: max(|P − P_ref|, |S_T − S_T_ref|) at the last step over "
          "the largest reference normal force max |P_ref|; peak-state error: the same, worst "
          "over the segments' last steps. Wall: `time.perf_counter` around `follow`; time "
          "ratio: the fixed path's wall time over the sensitivity path's.", ""]
    if len(ok):
        md += notes(ok, hist)
        if png:
            figure(ok, hist, png)
            md += [f"![stepping]({os.path.basename(png)})", "",
                   "*Figure: left, the largest event-load error |Δλ_e| over the amplitude A "
                   "against the increments per segment N (log-log; dashed: 2/N, one "
                   "increment of a segment of length 2A); a zero error is not drawn. Right, "
                   "the larger of the final-state error e_final and the peak-state error "
                   "e_peak (both relative to max |P_ref|; a zero drawn at 1e-17); dotted: "
                   f"the agreement threshold {AGREE:g}.*", ""]
        for name in hist:
            md += [f"## {name}", "", WHAT.get(name, ""), "",
                   history_table(ok[ok.history == name])]
    if len(failed):
        md += ["## Cases that raised", "",
               markdown_table(failed[["history", "strategy", "increments",
                                      "error"]].to_dict("records"))]
    return "\n".join(md)

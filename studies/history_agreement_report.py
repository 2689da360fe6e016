"""The report of ``studies/history_agreement.py``, built from its table alone: per history a
table of every backend against Lemke, a summary computed from those tables, and a heatmap
(histories × backends, colour the outcome class, the time ratio written where the events
match)."""

from __future__ import annotations

import math
import os
import platform
import re

import numpy as np
import pandas as pd

import lcpfric
from lcpfric.scenes.report import markdown_table

SPRINGS = ("two nodes", "three nodes", "block, 9 feet", "chain of 20, seed 1")
HISTORIES = (*SPRINGS, "Example 1", "Example 2, μ 0.3", "Example 2, μ 0.1")
WHAT = {"two nodes": "`springs.two_nodes()`, λ 0 → 1 → −1 → 1",
        "three nodes": "`springs.three_nodes()`, λ 0 → 1 → −1 → 1",
        "block, 9 feet": "`springs.block(9)` (two rigid-body unknowns), λ 0 → 1 → −1 → 1",
        "chain of 20, seed 1": "`springs.chain(20, seed=1)`, λ 0 → 1 → −1 → 1",
        "Example 1": "the layer on a half-plane, paper mesh, λ 0 → λ₁ → −λ₁ → λ₁",
        "Example 2, μ 0.3": "the valve, default mesh, one lift cycle, μ = 0.3 (the paper's; "
                            "the cone is self-locking, μ > tan 7°)",
        "Example 2, μ 0.1": "the valve, default mesh, one lift cycle, μ = 0.1 (< tan 7°)"}
CLASSES = ("reference", "same events", "other events", "failed", "time limit")
COLOURS = ("#9e9e9e", "#4caf50", "#ff9800", "#e53935", "#7e57c2")
PNG = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results",
                   "history_agreement.png")


def _num(v) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and math.isfinite(v)


def klass(outcome: str) -> str:
    return "failed" if str(outcome).startswith("failed") else str(outcome)


def _order(df: pd.DataFrame) -> tuple[list[str], list[str]]:
    hist = [h for h in HISTORIES if h in set(df.history)]
    hist += sorted(set(df.history) - set(hist))
    names = list(dict.fromkeys(["lemke", *lcpfric.available_backends(), *sorted(df.backend)]))
    return hist, [b for b in names if b in set(df.backend)]


def _g(v, fmt=".3g") -> str:
    return format(float(v), fmt) if _num(v) else "—"


def history_table(h: pd.DataFrame) -> str:
    rows = []
    for _, r in h.iterrows():
        rows.append({"backend": r.backend, "certificate": _g(r.get("tol"), "g"),
                     "outcome": r.outcome,
                     "events": int(r.events) if _num(r.get("events")) else "—",
                     "missed": int(r.missed) if _num(r.get("missed")) else "—",
                     "spurious": int(r.spurious) if _num(r.get("spurious")) else "—",
                     "max Δλ / amplitude": _g(r.get("max_dlambda_rel"), ".2g"),
                     "steps differing": int(r.steps_differing)
                     if _num(r.get("steps_differing")) else "—",
                     "solve (s)": _g(r.get("solve_s")),
                     "Lemke (s)": _g(r.get("ref_solve_s")),
                     "time ratio": _g(r.get("time_ratio"))})
    return markdown_table(rows)


def _span(v, fmt=".3g") -> str:
    v = sorted(float(x) for x in v)
    lo, hi = format(v[0], fmt), format(v[-1], fmt)
    return lo if lo == hi else f"{lo}–{hi}"


_FAIL = re.compile(r"failed: step (\d+), λ = (\S+): (.*?)(?: after \d+ QPs)?"
                   r"(?: at certificate measure (\S+))?$")


def _failures(fail: pd.DataFrame, every: bool) -> list[str]:
    """The failures grouped by where and why (the backends named unless they are all)."""
    groups: dict[tuple, list] = {}
    for _, r in fail.iterrows():
        m = _FAIL.match(str(r.outcome))
        key = (m[1], m[2], m[3]) if m else (None, None, str(r.outcome))
        groups.setdefault(key, []).append((r.backend, m[4] if m and m[4] else None))
    out = []
    for (step, lam, why), who in groups.items():
        names = "" if every else ", ".join(f"`{b}`" for b, _ in who) + " "
        where = (" at the first solve" if step == "0" else f" at step {step}") \
            + f" (λ = {lam})" if step is not None else ""
        ms = [float(x) for _, x in who if x]
        out.append(f"{names}{where.strip()}, {why.removeprefix('not converged: ')}"
                   + (f" at a certificate measure {_span(ms, '.3g')}" if ms else ""))
    return out


def notes(df: pd.DataFrame, hist: list[str]) -> list[str]:
    """The summary, every number from the table."""
    out = ["## Summary", ""]
    for name in hist:
        h = df[df.history == name]
        qp = h[h.backend != "lemke"]
        k = qp.outcome.map(klass)
        same = qp[k == "same events"]
        r0 = h.iloc[0]
        s = (f"- **{name}** ({int(r0.ref_events)} events in {int(r0.ref_steps)} steps, "
             f"amplitude {r0.amplitude:.4g}): {len(same)} of {len(qp)} backends reproduce "
             "Lemke's events")
        if len(same):
            j = same.max_dlambda_rel.astype(float).idxmax()
            d = same.steps_differing.astype(float)
            s += (f"; worst |Δλ|/amplitude {same.max_dlambda_rel[j]:.2g} "
                  f"(`{same.backend[j]}`), "
                  + ("no step's status differs from Lemke's" if (d == 0).all() else
                     f"{int(d.max())} steps differ at most")
                  + f"; time ratio {_span(same.time_ratio.astype(float))}")
        other = qp[k == "other events"]
        if len(other):
            s += "; other events: " + ", ".join(
                f"`{r.backend}` ({int(r.missed)} missed, {int(r.spurious)} spurious, worst "
                f"matched |Δλ|/amplitude {r.max_dlambda_rel:.2g})" for _, r in other.iterrows())
        fail = qp[k == "failed"]
        if len(fail):
            s += f"; {'all ' if len(fail) == len(qp) > 1 else ''}{len(fail)} fail: " + "; ".join(
                _failures(fail, len(fail) == len(qp)))
        tl = qp[k == "time limit"]
        if len(tl):
            s += f"; {len(tl)} hit the time limit ({', '.join(tl.backend)})"
        lem = h[h.backend == "lemke"]
        if len(lem) and _num(lem.time_ratio.iloc[0]):
            s += f"; Lemke run again: time ratio {lem.time_ratio.iloc[0]:.3g} (noise)"
        out.append(s + ".")
    qp = df[df.backend != "lemke"]
    same = qp[qp.outcome.map(klass) == "same events"]
    if len(same):
        out.append(f"- Over all histories: {len(same)} of {len(qp)} (history, backend) runs "
                   f"reproduce Lemke's events; their worst |Δλ|/amplitude is "
                   f"{same.max_dlambda_rel.astype(float).max():.2g} and their time ratios "
                   f"span {_span(same.time_ratio.astype(float))}.")
    return out + [""]


def figure(df: pd.DataFrame, hist: list[str], names: list[str], png: str) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    grid = np.full((len(hist), len(names)), np.nan)
    fig = Figure(figsize=(1.0 * len(names) + 2.6, 0.62 * len(hist) + 2.2))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    marks = {}
    for _, r in df.iterrows():
        i, j = hist.index(r.history), names.index(r.backend)
        c = klass(r.outcome)
        grid[i, j] = CLASSES.index(c) if c in CLASSES else np.nan
        ratio = r.get("time_ratio")
        marks[i, j] = (f"×{ratio:.0f}" if c in ("reference", "same events") and _num(ratio)
                       and ratio >= 10 else
                       f"×{ratio:.2g}" if c in ("reference", "same events") and _num(ratio)
                       else "≠" if c == "other events" else "F" if c == "failed"
                       else "T" if c == "time limit" else "?")
    ax.imshow(np.ma.masked_invalid(grid), cmap=ListedColormap(COLOURS), vmin=-0.5,
              vmax=len(CLASSES) - 0.5, aspect="auto")
    for (i, j), t in marks.items():
        ax.text(j, i, t, ha="center", va="center", fontsize=9,
                color="white" if grid[i, j] in (3, 4) else "black")
    ax.set_xticks(range(len(names)), names, rotation=35, ha="right", fontsize=9)
    ax.set_yticks(range(len(hist)), hist, fontsize=9)
    ax.set_xticks(np.arange(len(names) + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(len(hist) + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="white", linewidth=2)
    ax.tick_params(which="minor", length=0)
    ax.set_title("Event sequences against Lemke's (×: solve-time ratio to Lemke)", fontsize=10)
    ax.legend(handles=[Patch(color=c, label=n) for n, c in zip(CLASSES, COLOURS, strict=True)],
              loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(png, dpi=130)


def report(df: pd.DataFrame, png: str | None = PNG) -> str:
    failed = df[df.status == "failed"] if "status" in df else df.iloc[:0]
    ok = df[df.status == "ok"] if "status" in df else df
    hist, names = _order(ok)
    ok = ok.assign(_h=ok.history.map(hist.index), _b=ok.backend.map(names.index)) \
        .sort_values(["_h", "_b"])
    md = ["# Every backend on the same load histories, against Lemke", "",
          f"`lcpfric study history_agreement` on "
          f"{platform.processor() or platform.machine()}, Python "
          f"{platform.python_version()}, numpy {np.__version__}, lcpfric "
          f"{lcpfric.__version__}. Each case runs Lemke (certificate 1e-10) and then the "
          "backend on the same history in the same process; the QP backends with the tests' "
          "tolerance table (`tests/tolerances.py`: certificate and accuracy "
          + ", ".join(sorted({f"{_g(t, 'g')} {a}" for t, a in zip(ok.tol, ok.accuracy,
                                                                  strict=True)
                               if isinstance(a, str) and a}))
          + "). An event is one status change (segment, node, new status); \"same events\": "
          "all of Lemke's in Lemke's order. Missed / spurious: Lemke's events the backend "
          "lacks / the backend's that Lemke lacks (`difflib.SequenceMatcher`). "
          "Max Δλ / amplitude: the largest difference of a matched event's load from Lemke's, "
          "over the history's load amplitude (max |λ|). Steps differing: steps whose status "
          "tuple differs from Lemke's step at the same position (when the events match). "
          "Time ratio: the whole history's solve time over Lemke's; Lemke's own row runs "
          "it a second time, so its ratio is the timing noise (its case is the first of the "
          "history, so the first of those two runs may pay a warm-up the second does not).",
          ""]
    if len(ok):
        md += notes(ok, hist)
        if png:
            figure(ok, hist, names, png)
            md += [f"![outcomes]({os.path.basename(png)})", "",
                   "*Figure: histories (rows) × backends (columns), coloured by outcome: grey "
                   "reference (Lemke), green same events, orange other events, red failed, "
                   "purple time limit. ×r: the backend's solve time is r times Lemke's on "
                   "the same history (in Lemke's own cell: a second Lemke run, the noise); "
                   "≠: other events; F: failed; T: time limit.*", ""]
        for name in hist:
            md += [f"## {name}", "", WHAT.get(name, ""), "",
                   history_table(ok[ok.history == name])]
    if len(failed):
        md += ["## Cases that raised", "",
               markdown_table(failed[["history", "backend", "error"]].to_dict("records"))]
    return "\n".join(md)

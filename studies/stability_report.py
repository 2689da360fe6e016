"""The report of ``studies/stability.py``, built from its table alone: the found-but-wrong
count, the fraction solved per backend, formulation and axis, where and why each method
fails, and one figure (a panel per backend: axis values × formulations, coloured by outcome
class)."""

from __future__ import annotations

import math
import os
import re

import numpy as np
import pandas as pd

import lcpfric
from lcpfric.scenes.report import markdown_table

KINDS = ("random k = 20, m = 2", "block(9), λ = 1", "r = 0", "exact zeros in r",
         "one node at the slip limit", "every closed node at the slip limit", "grazing nodes",
         "two nodes, μ = 0.75 μ_c", "two nodes, μ = 1.5 μ_c")
SCALES = ("1e-08", "0.0001", "1", "10000", "1e+08")
#: Every axis and its values (labels, as the cases carry them), in report order.
AXES = {"μ": ("0.05", "0.1", "0.3", "0.5", "1", "2", "5", "20"), "mesh": ("1", "2", "4"),
        "E ratio": ("1", "10", "100", "1000", "10000"), "force unit × s": SCALES,
        "data × s": SCALES, "kind": KINDS}
#: The --quick subset (the same case ids as the full grid's).
QUICK = {"μ": ("5",), "mesh": ("1",), "E ratio": ("10000",),
         "force unit × s": ("1e-08", "1e+08"), "data × s": ("1e-08", "1e+08"),
         "kind": KINDS[-2:]}
FORMULATIONS = ("tresca", "saxce", "direct")
#: The independent check's threshold on a found answer (stability.py's docstring).
INDEPENDENT = 1e-6
#: Axis values at which the LCP has no solution (known from the data, not from a solver).
NO_SOLUTION = {("μ", "0.05"): "Q = 2.353 P₀a > μ ΣP = 1.6 P₀a: the layer slides away"}
#: The base problem's value on each axis: those rows are the same LCP.
BASE = {"μ": "0.5", "mesh": "1", "E ratio": "1", "force unit × s": "1", "data × s": "1"}
CLASSES = ("solved", "found but wrong", "claimed solved, rejected", "time or work limit",
           "failed, said so", "exception")
COLOURS = ("#4caf50", "#000000", "#ff9800", "#7e57c2", "#ef9a9a", "#5d4037")
MARKS = ("", "W", "C", "T", "F", "E")
BACKEND_ORDER = ("lemke", "osqp", "clarabel", "proxqp", "cvxpy")
PNG = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results", "stability.png")
WHAT = {"μ": "Example 1 (paper mesh) at friction μ; base μ = 0.5",
        "mesh": "Example 1 with every mesh interval split in r (39 r + 1 contact nodes)",
        "E ratio": "Example 1 with E_half-plane / E_layer = ratio (half-plane at 200000)",
        "force unit × s": "Example 1 with every force × s (B / s), lengths unchanged",
        "data × s": "Example 1 with every load and gap × s (r × s, M unchanged)",
        "kind": "problems of other structure (stability.py's docstring)"}


def _num(v) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and math.isfinite(v)


def _g(v, fmt=".2g") -> str:
    return format(float(v), fmt) if _num(v) else "—"


def _backends(df: pd.DataFrame) -> list[str]:
    have = set(df.backend)
    return [b for b in BACKEND_ORDER if b in have] + sorted(have - set(BACKEND_ORDER))


def _forms(df: pd.DataFrame, b: str) -> list[str]:
    have = set(df.formulation[df.backend == b])
    return [f for f in ("pivoting", *FORMULATIONS) if f in have] + sorted(
        have - {"pivoting", *FORMULATIONS})


def _rows(df: pd.DataFrame) -> list[tuple[str, str]]:
    """(axis, value) in report order: the known ones, then any other on record."""
    have = set(zip(df.axis, df.value.astype(str), strict=True))
    out = [(a, v) for a, vs in AXES.items() for v in vs if (a, v) in have]
    return out + sorted(have - set(out))


def _label(df: pd.DataFrame, axis: str, value: str) -> str:
    name = value if axis == "kind" else f"{axis} = {value}" if axis != "mesh" \
        else f"refine {value}"
    if BASE.get(axis) == value:
        name += " (base)"
    if (axis, value) in NO_SOLUTION:
        name += " (no solution)"
    h = df[(df.axis == axis) & (df.value.astype(str) == value)]
    if "solutions" in h and _num(h.solutions.iloc[0]) and h.solutions.iloc[0] > 1:
        name += f" ({int(h.solutions.iloc[0])} solutions)"
    return name


def _pattern(msg: str) -> str:
    """A failure message with its numbers and trailing details dropped, for grouping."""
    msg = str(msg or "").split("; best point returned")[0].split("; no usable iterate")[0]
    msg = re.sub(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?", "#", " ".join(msg.split()))
    return msg.strip()[:110]


def _why(r) -> str:
    if r.outcome == "exception":
        return f"{r.error_type}: {_pattern(r.message)}"
    st = str(r.solve_status)
    p = _pattern(r.message)
    return f"{st}" + (f" ({p})" if p else "")


def solved_table(df: pd.DataFrame, rows: list[tuple[str, str]]) -> str:
    """Per backend and formulation: solved / cases per axis (the axis values without a
    solution left out of the count), and all axes together."""
    axes = list(dict.fromkeys(a for a, _ in rows))
    out = []
    for b in _backends(df):
        for f in _forms(df, b):
            h = df[(df.backend == b) & (df.formulation == f)]
            rec = {"backend": f"`{b}`", "formulation": f}
            tot = [0, 0]
            for a in axes:
                g = h[(h.axis == a) & ~h.apply(lambda r: (r.axis, str(r.value)) in NO_SOLUTION,
                                                axis=1)]
                k = int((g.outcome == "solved").sum())
                rec[a] = f"{k}/{len(g)}" if len(g) else "—"
                tot[0] += k
                tot[1] += len(g)
            rec["all"] = f"{tot[0]}/{tot[1]} ({100 * tot[0] / max(1, tot[1]):.0f} %)"
            out.append(rec)
    return markdown_table(out)


def failures(df: pd.DataFrame, rows: list[tuple[str, str]]) -> list[str]:
    """Per backend and formulation, the cases it did not solve, grouped by class and
    reason (numbers dropped), each group with its axis values."""
    out = []
    for b in _backends(df):
        for f in _forms(df, b):
            h = df[(df.backend == b) & (df.formulation == f) & (df.outcome != "solved")]
            if not len(h):
                out.append(f"- `{b}` {f}: solves every case.")
                continue
            groups: dict[tuple, list[str]] = {}
            for _, r in h.iterrows():
                groups.setdefault((r.outcome, _why(r)), []).append(
                    _label(df, r.axis, str(r.value)))
            order = {lab: i for i, lab in enumerate(_label(df, a, v) for a, v in rows)}
            parts = [f"{cls} ({why}): {', '.join(sorted(v, key=order.get))}"
                     for (cls, why), v in sorted(groups.items(), key=lambda kv: -len(kv[1]))]
            out.append(f"- `{b}` {f}: " + "; ".join(parts) + ".")
    return out


def passes(df: pd.DataFrame) -> pd.Series:
    """Whether each row's answer passes the independent check (both measures; the one
    relative to ‖r‖∞ is absent when r = 0)."""
    d = df.indep_data.astype(float) if "indep_data" in df else pd.Series(np.nan, df.index)
    return (df.indep.astype(float) <= INDEPENDENT) & (d.isna() | (d <= INDEPENDENT))


def headline(df: pd.DataFrame) -> list[str]:
    found = df[df.found.astype(str) == "True"] if "found" in df else df.iloc[:0]
    wrong = df[df.outcome == "found but wrong"]
    out = [f"**Found but wrong: {len(wrong)}** of {len(found)} answers the library's "
           f"certificate accepted (independent check above {INDEPENDENT:g} of "
           "‖M‖∞‖w‖∞ + ‖r‖∞ or of ‖r‖∞, as posed or equilibrated)."]
    if len(found):
        j = found.indep.astype(float).idxmax()
        r = found.loc[j]
        out[-1] += (f" The largest independent violation of a found answer is "
                    f"{_g(r.indep)} (`{r.backend}` {r.formulation}, "
                    f"{_label(df, r.axis, str(r.value))}); by backend: "
                    + ", ".join(f"`{b}` {_g(found.indep[found.backend == b].astype(float).max())}"
                                for b in _backends(found)) + ".")
        if "indep_data" in found:
            dd = found.indep_data.astype(float)
            if dd.notna().any():
                r = found.loc[dd.idxmax()]
                out[-1] += (f" Relative to ‖r‖∞ alone the largest is {_g(dd.max())} "
                            f"(`{r.backend}` {r.formulation}, "
                            f"{_label(df, r.axis, str(r.value))}).")
    for _, r in wrong.iterrows():
        out.append(f"- found but wrong: `{r.backend}` {r.formulation} on "
                   f"{_label(df, r.axis, str(r.value))}: independent {_g(r.indep)} "
                   f"({r.indep_which}), certificate {_g(r.certificate)}.")
    counts = df.outcome.value_counts()
    out += ["", "Outcomes over all " + str(len(df)) + " cases: " + ", ".join(
        f"{c} {int(counts.get(c, 0))}" for c in CLASSES) + "."]
    rej = df[df.outcome == "claimed solved, rejected"]
    if len(rej):
        good = rej[passes(rej)]
        out[-1] += (f" Of the {len(rej)} answers a backend claimed and the certificate "
                    f"rejected, {len(good)} pass the independent check (the certificate, "
                    "which judges every row on its own scale, is the stricter test).")
    return out


def notes(df: pd.DataFrame) -> list[str]:
    out = []
    ns = df[(df.axis == "μ") & (df.value.astype(str) == "0.05")]
    if len(ns):
        cl = ns.outcome.value_counts()
        out.append("- **μ = 0.05 has no solution** (" + NO_SOLUTION["μ", "0.05"] + "); "
                   + ", ".join(f"{int(n)} {c}" for c, n in cl.items())
                   + (f"; Lemke: {ns[ns.backend == 'lemke'].solve_status.iloc[0]}"
                      if (ns.backend == "lemke").any() else "") + ".")
    for kind in ("two nodes, μ = 0.75 μ_c", "two nodes, μ = 1.5 μ_c"):
        h = df[(df.axis == "kind") & (df.value == kind)]
        if not len(h) or not _num(h.mu_c.iloc[0]):
            continue
        solved = h[h.outcome == "solved"]
        near = solved.nearest.astype(float)
        line = (f"- **{kind}**: μ_c = {h.mu_c.iloc[0]:.6g} from the data "
                f"(`critical_mu`), μ = {h.mu.iloc[0]:.6g}; enumeration finds "
                f"{int(h.solutions.iloc[0])} distinct solution(s); "
                f"{len(solved)} of {len(h)} backend runs solve it, each answer within "
                f"{_g(near.max())} (relative force distance) of an enumerated solution")
        if "P_node0" in solved and len(solved):
            by = {}
            for _, r in solved.iterrows():
                by.setdefault(round(float(r.P_node0), 9) + 0.0, []).append(
                    f"`{r.backend}`" + ("" if r.formulation == "pivoting"
                                        else f" {r.formulation}"))
            line += "; node 0's normal force in the answers: " + "; ".join(
                f"P₀ = {p:.6g} ({len(v)}: {', '.join(v)})" for p, v in sorted(by.items()))
        out.append(line + ".")
    ex = df[df.outcome == "exception"]
    if len(ex):
        grp = ex.groupby(["backend", "formulation", "error_type"]).size()
        out.append("- **Exceptions** (a backend is to raise nothing for a failed solve, "
                   "`lcpfric.backends`' contract item 4): " + "; ".join(
                       f"`{b}` {f}: {t} in {n} cases" for (b, f, t), n in grp.items()) + ".")
    rej = df[df.outcome == "claimed solved, rejected"]
    rej = rej[passes(rej)]
    if len(rej):
        out.append("- **Claimed solved, rejected, yet passing the independent check** "
                   "(judged on ‖M‖∞‖w‖∞ + ‖r‖∞, while the certificate judges each row on "
                   "its own scale): " + "; ".join(
                       f"`{r.backend}` {r.formulation} on {_label(df, r.axis, str(r.value))} "
                       f"(certificate {_g(r.certificate)}, independent {_g(r.indep)}, "
                       f"over ‖r‖∞ {_g(r.get('indep_data'))})"
                       for _, r in rej.iterrows()) + ".")
    z = df[(df.axis == "kind") & (df.value == "r = 0") & (df.outcome != "solved")]
    if len(z):
        out.append("- **r = 0** (the solution is zero forces, w = 0 up to equal q⁺ = q⁻; "
                   "with no data to give a scale the certificate judges round-off against "
                   "itself): not solved by " + ", ".join(
                       f"`{r.backend}` {r.formulation}" for _, r in z.iterrows()) + ".")
    d = df[(df.formulation == "direct")]
    if len(d):
        cl = d.outcome.value_counts()
        st = d.solve_status.replace("", "(raised)").value_counts()
        out.append("- **formulation \"direct\"** (nonconvex at μ > 0): "
                   + ", ".join(f"{int(n)} {c}" for c, n in cl.items()) + "; statuses "
                   + ", ".join(f"{s} {int(n)}" for s, n in st.items()) + ".")
    return out


def figure(df: pd.DataFrame, rows: list[tuple[str, str]], png: str) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    names = _backends(df)
    forms = {b: _forms(df, b) for b in names}
    widths = [len(forms[b]) for b in names]
    fig = Figure(figsize=(0.42 * sum(widths) + 0.35 * len(names) + 4.2,
                          0.24 * len(rows) + 2.6))
    FigureCanvasAgg(fig)
    gs = fig.add_gridspec(1, len(names), width_ratios=widths, wspace=0.12,
                          left=3.0 / (0.42 * sum(widths) + 0.35 * len(names) + 4.2),
                          right=0.985, top=1 - 1.05 / (0.24 * len(rows) + 2.6),
                          bottom=0.95 / (0.24 * len(rows) + 2.6))
    axes_of = [a for a, _ in rows]
    breaks = [i for i in range(1, len(rows)) if axes_of[i] != axes_of[i - 1]]
    cmap = ListedColormap(COLOURS)
    for j, b in enumerate(names):
        ax = fig.add_subplot(gs[0, j])
        grid = np.full((len(rows), len(forms[b])), np.nan)
        h = df[df.backend == b]
        for _, r in h.iterrows():
            key = (r.axis, str(r.value))
            if key not in rows or r.formulation not in forms[b] or r.outcome not in CLASSES:
                continue
            i, k = rows.index(key), forms[b].index(r.formulation)
            c = CLASSES.index(r.outcome)
            grid[i, k] = c
            if MARKS[c]:
                ax.text(k, i, MARKS[c], ha="center", va="center", fontsize=7,
                        color="white" if c in (1, 3, 5) else "black")
        ax.imshow(np.ma.masked_invalid(grid), cmap=cmap, vmin=-0.5, vmax=len(CLASSES) - 0.5,
                  aspect="auto", interpolation="nearest")
        ax.set_xticks(range(len(forms[b])), forms[b], rotation=90, fontsize=7)
        ax.set_xticks(np.arange(len(forms[b]) + 1) - 0.5, minor=True)
        ax.set_yticks(np.arange(len(rows) + 1) - 0.5, minor=True)
        ax.grid(which="minor", color="white", linewidth=1.0)
        ax.tick_params(which="minor", length=0)
        ax.tick_params(which="major", length=0)
        for i in breaks:
            ax.axhline(i - 0.5, color="#212121", linewidth=1.6)
        ax.set_title(b.replace("qpsolvers:", "qpsolvers:\n"), fontsize=8)
        if j == 0:
            ax.set_yticks(range(len(rows)), [_label(df, a, v) for a, v in rows], fontsize=7)
        else:
            ax.set_yticks(range(len(rows)), [""] * len(rows))
    fig.suptitle("Outcome per backend (panels), formulation (columns) and problem (rows; "
                 "thick lines separate the axes)", fontsize=9)
    count = df.outcome.value_counts()
    fig.legend(handles=[Patch(facecolor=c, edgecolor="#9e9e9e",
                              label=f"{m + '  ' if m else ''}{n} ({int(count.get(n, 0))})")
                        for n, c, m in zip(CLASSES, COLOURS, MARKS, strict=True)],
               loc="lower center", ncol=len(CLASSES), fontsize=7, frameon=False)
    fig.savefig(png, dpi=130)


def detail_table(df: pd.DataFrame, rows) -> str:
    h = df[df.outcome != "solved"].copy()
    h["_o"] = [rows.index((a, str(v))) if (a, str(v)) in rows else len(rows)
               for a, v in zip(h.axis, h.value, strict=True)]
    names = _backends(df)
    h["_b"] = h.backend.map(names.index)
    h = h.sort_values(["_o", "_b", "formulation"])
    return markdown_table([{
        "problem": _label(df, r.axis, str(r.value)), "backend": f"`{r.backend}`",
        "formulation": r.formulation, "outcome": r.outcome, "status": r.solve_status,
        "certificate": _g(r.get("certificate")), "independent": _g(r.get("indep")),
        "indep. / ‖r‖∞": _g(r.get("indep_data")), "‖w‖∞": _g(r.get("w_inf")),
        "wall (s)": _g(r.get("wall_s"), ".3g"),
        "message": (f"{r.error_type}: " if r.error_type else "")
        + str(r.message or "")[:140].replace("|", "\\|")} for _, r in h.iterrows()])


def report(df: pd.DataFrame, png: str | None = PNG) -> str:
    failed = df[df.status == "failed"]
    ok = df[(df.status == "ok") & df.outcome.notna()] if "outcome" in df else df.iloc[:0]
    ok = ok.assign(value=ok.value.astype(str), error_type=ok.error_type.fillna(""),
                   message=ok.message.fillna(""))
    rows = _rows(ok) if len(ok) else []
    md = ["# Stability map: every backend and formulation along one axis at a time", "",
          f"`lcpfric study stability`, lcpfric {lcpfric.__version__}. Base problem: Example 1 "
          "(paper mesh, μ 0.5), the LCP of its first loading step 0 → λ₁ taken as one "
          "increment (n = 123); each axis varies one thing. Backends with the tests' "
          "tolerance table (`tests/tolerances.py`, accuracy \"high\"; Lemke 1e-10), the QP "
          "backends with each formulation. Classes: *solved* (the library's certificate "
          "found it), *claimed solved, rejected* (the backend's own status said solved, the "
          "certificate refused it), *time or work limit*, *failed, said so* (another "
          "status), *exception* (the call raised), and *found but wrong* (found, but the "
          "study's independent check, the largest violation of w ≥ 0, z = Mw + r ≥ 0, "
          f"min(w, z) = 0 over ‖M‖∞‖w‖∞ + ‖r‖∞, or over ‖r‖∞ alone, as posed or "
          f"equilibrated, exceeds {INDEPENDENT:g}).", "", "## Headline", ""]
    if len(ok):
        md += headline(ok) + ["", "### Solved / cases, per axis", "",
                              "(μ = 0.05, which has no solution, is left out of the counts. "
                              "A solve that ends near its time or iteration limit can land "
                              "either side of it from one run to the next.)",
                              "", solved_table(ok, rows), "", "### Notes", ""]
        md += notes(ok) + [""]
        if png:
            figure(ok, rows, png)
            md += [f"![outcomes]({os.path.basename(png)})", "",
                   "*Figure: one panel per backend; columns its formulations (Lemke: "
                   "pivoting), rows the problems, grouped by axis; the legend counts the "
                   "cases of each class. Colour and letter: green "
                   "(no letter) solved; W black: found but wrong; C orange: claimed solved "
                   "by the backend, rejected by the certificate; T purple: time or work "
                   "limit; F pink: failed and said so; E brown: exception. (no solution): "
                   "the LCP has none, so F is the right answer there; (base): the base "
                   "problem itself (the same LCP on every axis).*", ""]
        md += ["## Where each method fails, and why", "",
               "Reasons as the library reports them (numbers dropped to group them).", ""]
        md += failures(ok, rows) + [""]
        md += ["## The axes", ""] + [f"- **{a}**: {WHAT.get(a, '')}" for a in
                                     dict.fromkeys(a for a, _ in rows)] + [""]
        md += ["## Every case not solved", "", detail_table(ok, rows), ""]
    if len(failed):
        md += ["## Cases that raised in the engine", "",
               markdown_table(failed[["axis", "value", "backend", "formulation",
                                      "error"]].to_dict("records")), ""]
    return "\n".join(md)

"""The report of ``studies/work_precision.py``, built from its table alone: the Example 1
headline (the loosest tolerance at which each backend reproduces Lemke's events over the
history, and its time there), the "found but wrong" count, success rates and shifted
geometric means of time per (backend, formulation, tolerance), the work-precision figure
(one panel per problem group), the failures and why, and per problem the force error of
every setting along the ladder."""

from __future__ import annotations

import math
import os
import platform
import re

import numpy as np
import pandas as pd

import lcpfric
from lcpfric.scenes.report import markdown_table

TOLS = (1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12)
FORMULATIONS = ("tresca", "saxce", "direct")
EX1_HISTORY = "Example 1 history (paper mesh)"
GROUPS = ("Example 1", "friction (43), punch", "Siconos fc2d")
SHIFT = 0.010  # seconds: the shift of the geometric means of time
FLOOR = 1e-17  # where a force error of 0 is drawn
CEIL = 10.0  # where a force error above it is drawn (failed points' returned garbage)
DEFAULT_TOL = 1e-10  # lcpfric.solve's default certificate tolerance
_KNOWN = ("lemke", "osqp", "clarabel", "proxqp", "cvxpy")
PNG = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results",
                   "work_precision.png")


def group_of(problem: str) -> str:
    if problem.startswith("Example 1"):
        return GROUPS[0]
    if problem.startswith("punch"):
        return GROUPS[1]
    return GROUPS[2]


def _num(v) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and math.isfinite(v)


def _g(v, fmt=".2g") -> str:
    return format(float(v), fmt) if _num(v) else "—"


def _tol(t) -> str:
    return f"1e{int(round(math.log10(float(t)))):+03d}".replace("+", "")


def _at(df: pd.DataFrame, tol: float) -> pd.DataFrame:
    """The rows of ``df`` at tolerance ``tol`` (relative comparison: the ladder spans 1e-12)."""
    return df[np.isclose(df.tol.astype(float), tol, rtol=1e-9, atol=0.0)]


def _tols(df: pd.DataFrame) -> list[float]:
    """The ladder's tolerances on record in ``df``, loosest first."""
    return [t for t in TOLS if len(_at(df, t))]


def sgm(times, shift: float = SHIFT) -> float:
    """The shifted geometric mean ``exp(mean(log(t + shift))) − shift``."""
    t = np.asarray([x for x in times if _num(x)], dtype=float)
    return float(np.exp(np.mean(np.log(t + shift))) - shift) if len(t) else math.nan


def label(backend: str, formulation) -> str:
    return f"{backend}/{formulation}" if isinstance(formulation, str) and formulation \
        else backend


def _order(df: pd.DataFrame) -> list[tuple[str, str]]:
    """The (backend, formulation) settings on record: Lemke, the dedicated backends, then
    the qpsolvers ones, each with its formulations in FORMULATIONS' order."""
    form = df.formulation.astype(object).where(df.formulation.notna(), "").astype(str)
    pairs = set(zip(df.backend, form, strict=True))
    names = sorted({b for b, _ in pairs},
                   key=lambda b: (_KNOWN.index(b) if b in _KNOWN else len(_KNOWN), b))
    rank = {f: i for i, f in enumerate(("", *FORMULATIONS))}
    return [p for b in names for p in sorted((p for p in pairs if p[0] == b),
                                             key=lambda p: (rank.get(p[1], 9), p[1]))]


def _tidy(df: pd.DataFrame) -> pd.DataFrame:
    out = df.copy()
    f = out.formulation.astype(object)
    out["formulation"] = f.where(f.notna(), "").astype(str)
    out["setting"] = [label(b, f) for b, f in zip(out.backend, out.formulation, strict=True)]
    return out


# ------------------------------------------------------------------ messages
_NUM = re.compile(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?")


def why(message: str) -> str:
    """A failure message without its numbers and its "best point returned" tail, so that
    the same reason groups across tolerances and problems."""
    m = str(message).split("; best point returned")[0].split("; no usable iterate")[0]
    m = re.sub(r"\s+", " ", m.split("CVXPY note")[0])
    m = re.sub(r"^SolveFailed: step \d+: the solve at λ = \S+ failed \(", "", m)
    m = re.sub(r"\s*\(no progress in \d+ QPs; inner accuracy.*$", "", m)
    m = _NUM.sub("#", m)
    return m.strip().rstrip(")")[:140]


def _where(message: str) -> str:
    m = re.search(r"step (\d+): the solve at λ = (\S+) failed \((.*)", str(message))
    if not m:
        return why(message)
    reason = m[3].split("; best point returned")[0].split(" (no progress")[0]
    return f"step {m[1]} (λ = {float(m[2]):.4g}): {reason}"[:150]


_CODES = {"not converged": "nc", "nonconvex": "NC", "time limit": "tl",
          "numerical error": "num", "certificate failed": "cf", "iteration limit": "it",
          "infeasible": "inf", "ray termination": "ray"}


def _cell(r) -> str:
    if r.outcome == "found":
        return _g(max(float(r.force_err), 0.0), ".0e") if float(r.force_err) > 0 else "0"
    if r.outcome == "found but wrong":
        return f"**W** {_g(r.force_err, '.0e')}"
    if r.outcome == "not found":
        return f"✗{_CODES.get(str(r.sol_status), str(r.sol_status))}"
    return "✗R" if r.outcome == "raised" else "✗T"


# ------------------------------------------------------------------ the headline
def headline(h: pd.DataFrame, order) -> tuple[list[str], list[dict]]:
    """Per setting: the ladder's outcomes, the loosest tolerance reproducing Lemke's events
    (and the loosest from which every tighter one does), its time ratio and Δλ there."""
    mark = {"same events": "✓", "other events": "≠", "failed": "✗", "time limit": "T"}
    rows, facts = [], []
    for b, f in order:
        s = h[(h.backend == b) & (h.formulation == f)]
        if not len(s):
            continue
        by = {float(r.tol): r for r in s.itertuples()}
        tols = [t for t in TOLS if t in by]
        same = [t for t in tols if by[t].outcome == "same events"]
        loose = max(same) if same else None
        steady = None
        for t in reversed(tols):  # tightest first: the run of ✓ ending at the tightest
            if by[t].outcome != "same events":
                break
            steady = t
        r = by[loose] if loose is not None else None
        d = by.get(DEFAULT_TOL)
        rows.append({"setting": label(b, f),
                     "ladder " + " ".join(_tol(t) for t in tols):
                         " ".join(mark.get(by[t].outcome, "?") for t in tols),
                     "loosest reproducing": _tol(loose) if loose else "none",
                     "time ratio there": _g(r.time_ratio, ".3g") if r is not None else "—",
                     "max Δλ/amp there": _g(r.max_dlambda_rel, ".1e") if r is not None
                     else "—",
                     "every tighter too from": _tol(steady) if steady else "none",
                     f"at {_tol(DEFAULT_TOL)}": (d.outcome if d.outcome != "failed" else
                                                 "failed: " + _where(d.message))
                     if d is not None else "—"})
        facts.append(dict(setting=label(b, f), loose=loose, ratio=r.time_ratio
                          if r is not None else None, steady=steady))
    return rows, facts


# ------------------------------------------------------------------ the summary tables
def setting_table(sol: pd.DataFrame, order) -> list[dict]:
    """Per setting and tolerance: found (and independently confirmed) / problems, and the
    shifted geometric mean of the wall time per solve over every problem."""
    rows = []
    for b, f in order:
        s = sol[(sol.backend == b) & (sol.formulation == f)]
        if not len(s):
            continue
        row = {"setting": label(b, f)}
        for t in _tols(sol):
            st = _at(s, t)
            ok = int((st.outcome == "found").sum())
            row[_tol(t)] = f"{ok}/{len(st)}, {sgm(st.wall_s) * 1e3:.3g} ms" if len(st) \
                else "—"
        rows.append(row)
    return rows


def failure_digest(sol: pd.DataFrame, order) -> list[str]:
    """Per setting, its failures grouped by reason (numbers stripped), with the problems and
    tolerances they occur at."""
    out = []
    fail = sol[sol.outcome != "found"]
    for b, f in order:
        s = fail[(fail.backend == b) & (fail.formulation == f)]
        if not len(s):
            continue
        groups: dict[tuple, list] = {}
        for r in s.itertuples():
            key = (r.outcome, str(r.sol_status) if _isstr(r.sol_status) else "",
                   why(r.message) if _isstr(r.message) else "")
            groups.setdefault(key, []).append(r)
        parts = []
        for (oc, st, msg), rs in sorted(groups.items(), key=lambda kv: -len(kv[1])):
            probs = sorted({r.problem for r in rs})
            tl = sorted({float(r.tol) for r in rs}, reverse=True)
            parts.append(f"{len(rs)}× {oc}" + (f" ({st})" if st and oc != st else "")
                         + (f": “{msg}”" if msg else "")
                         + f" — tol {', '.join(_tol(t) for t in tl)}; "
                         + (f"{len(probs)} problems" if len(probs) > 3 else ", ".join(probs)))
        total = int(((sol.backend == b) & (sol.formulation == f)).sum())
        out.append(f"- **{label(b, f)}** ({len(s)} of {total}): " + "; ".join(parts))
    return out


def _isstr(v) -> bool:
    return isinstance(v, str) and v != ""


def problem_table(p: pd.DataFrame, order) -> str:
    rows = []
    for b, f in order:
        s = p[(p.backend == b) & (p.formulation == f)]
        if not len(s):
            continue
        row = {"setting": label(b, f)}
        for t in _tols(p):
            st = _at(s, t)
            row[_tol(t)] = _cell(st.iloc[0]) if len(st) else "—"
        last = _at(s, 1e-12)
        row["time at 1e-12"] = _g(last.wall_s.min() * 1e3, ".3g") + " ms" if len(last) \
            else "—"
        rows.append(row)
    return markdown_table(rows)


# ------------------------------------------------------------------ the figure
def figure(sol: pd.DataFrame, order, png: str) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    groups = [g for g in GROUPS if g in set(sol.group)]
    backends = list(dict.fromkeys(b for b, _ in order))
    colours = {b: c for b, c in zip(backends, [
        "#000000", "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
        "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#aec7e8"], strict=False)}
    styles = {"tresca": "-", "saxce": "--", "direct": ":"}
    fig = Figure(figsize=(6.0 * len(groups), 6.6))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(groups), squeeze=False)[0]
    for ax, g in zip(axes, groups, strict=True):
        s = sol[sol.group == g]
        probs = sorted(set(s.problem))
        ns = s.drop_duplicates("problem").n.astype(int)
        for b, f in order:
            st = s[(s.backend == b) & (s.formulation == f)]
            if not len(st):
                continue
            pts = []
            for t in TOLS:
                x = _at(st, t)
                if not len(x):
                    continue
                e = x.force_err.astype(float)
                if not e.notna().any():
                    continue
                pts.append((t, min(max(float(e.max()), FLOOR), CEIL), sgm(x.wall_s),
                            bool((x.outcome == "found").all())))
            if not pts:
                continue
            if b == "lemke":  # one point: its answer does not depend on the tolerance
                t, e, y, ok = pts[-1]
                ax.plot([e], [y], marker="*", ms=15, color=colours[b], ls="none",
                        mfc=colours[b] if ok else "white", zorder=5)
                ax.annotate("Lemke\n(error 0)", (e, y), textcoords="offset points",
                            xytext=(0, 9), fontsize=8, ha="center", va="bottom")
                continue
            xs, ys = [p[1] for p in pts], [p[2] for p in pts]
            ax.plot(xs, ys, ls=styles.get(f, "-"), color=colours[b], lw=1.2, alpha=0.85)
            for t, e, y, ok in pts:
                mk = "^" if t == max(TOLS) else "s" if t == min(TOLS) else "o"
                ax.plot([e], [y], marker=mk, ms=5.5 if ok else 6.5, ls="none",
                        color=colours[b], mfc=colours[b] if ok else "white",
                        mew=1.0 if ok else 1.4, zorder=4)
        ax.axvline(1e-16, color="#999999", lw=0.8, ls=":")
        ax.text(1.15e-16, 0.98, "round-off", transform=ax.get_xaxis_transform(),
                fontsize=7, color="#666666", va="top")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(FLOOR / 3, 3.0 * CEIL)
        ax.set_xlabel("relative force error ‖F − F_Lemke‖∞ / ‖F_Lemke‖∞\n"
                      "(worst over the group's problems; 1: no force right; ≥ 10 drawn at 10)",
                      fontsize=9)
        ax.set_ylabel(f"wall time per solve (s), shifted geometric mean\nover the group "
                      f"(shift {SHIFT * 1e3:g} ms)", fontsize=9)
        size = f"n = {ns.min()}" if ns.min() == ns.max() else f"n = {ns.min()}–{ns.max()}"
        ax.set_title(f"{g}: {len(probs)} LCP{'s' if len(probs) > 1 else ''}, {size}",
                     fontsize=10)
        ax.grid(True, which="major", color="#dddddd", lw=0.6)
    handles = [Line2D([], [], color=colours[b], marker="*" if b == "lemke" else "o",
                      ls="-" if b != "lemke" else "none", label=b, ms=8 if b == "lemke"
                      else 5) for b in backends]
    handles += [Line2D([], [], color="#444444", ls=styles[f], label=f"formulation {f}")
                for f in FORMULATIONS if any(o[1] == f for o in order)]
    handles += [Line2D([], [], color="#444444", marker="^", ls="none", label="tol = 1e-2"),
                Line2D([], [], color="#444444", marker="s", ls="none", label="tol = 1e-12"),
                Line2D([], [], color="#444444", marker="o", ls="none",
                       label="every problem found"),
                Line2D([], [], color="#444444", marker="o", mfc="white", ls="none",
                       label="some problem not found (its returned point's error counts)")]
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 7), fontsize=8,
               frameon=False)
    fig.suptitle("Work against precision: each curve follows one backend and formulation "
                 "through tol = 1e-2 (▲), 1e-4, 1e-6, 1e-8, 1e-10, 1e-12 (■)", fontsize=10)
    fig.tight_layout(rect=(0, 0.11, 1, 0.96))
    fig.savefig(png, dpi=110)


# ------------------------------------------------------------------ the report
def report(df: pd.DataFrame, png: str | None = PNG) -> str:
    failed = df[df.status == "failed"] if "status" in df else df.iloc[:0]
    ok = _tidy(df[df.status == "ok"] if "status" in df else df)
    sol = ok[ok.kind == "solve"].copy()
    hist = ok[ok.kind == "history"].copy()
    order = _order(ok)
    md = ["# Work against precision: every backend along a tolerance ladder", "",
          f"`lcpfric study work_precision` on {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, numpy {np.__version__}, lcpfric "
          f"{lcpfric.__version__}, on a 2-core machine shared with other work: times are "
          "for comparison with each other (ratios), not absolute.", "",
          "Each (problem, backend, formulation, tol) is one `lcpfric.solve(lcp, backend, "
          "tol=tol, formulation=…, time_limit=5)`; \"direct\", nonconvex at μ > 0 on every "
          "problem here (the library refuses it as nonconvex before any solver runs), only at "
          "1e-2 and 1e-10, once, with `time_limit=0.5`; no `accuracy=`, so a QP backend's inner "
          "tolerance is `tol` itself, which `lcpfric.backends.native` turns into each "
          "solver's settings (floored: OSQP and SCS 1e-9, Clarabel, cvxpy's Clarabel and "
          "HiGHS 1e-10, ProxQP 1e-12; the table's `native` column gives them). "
          "**Found**: the library's certificate passes at `tol` *and* the study's own check "
          "agrees. **Force error**: ‖F − F_ref‖∞ / ‖F_ref‖∞ over F = (P, S_T), F_ref Lemke's "
          "at 1e-12 in the same process. **Independent check** (not the library's "
          "certificate): with z = M w + r computed by the study and S = ‖M‖∞‖w‖∞ + ‖r‖∞, "
          "the largest of ‖M‖∞·max(−w, 0), max(−z, 0) and |min(‖M‖∞ w, z)|, over S; a "
          "certified row whose check exceeds 10 × tol is **found but wrong**. **Time**: "
          "wall time of the whole call (certificate included), minimum of 3 runs (a solve "
          "of 0.1 s or more: one run; column `repeats` of the table); setup and solve "
          "parts are in the table for the QP backends, which report them. Shifted "
          f"geometric mean: exp(mean log(t + s)) − s with s = {SHIFT * 1e3:g} ms, over "
          "every problem of the setting (failed solves at the time they took).", ""]
    if len(hist):
        md += _headline_section(hist, order)
    if len(sol):
        md += _solve_sections(sol, order, png)
    if len(failed):
        md += ["## Cases that raised in the engine", "",
               markdown_table(failed[["kind", "problem", "backend", "formulation", "tol",
                                      "error"]].to_dict("records"))]
    return "\n".join(md)


def _headline_section(hist: pd.DataFrame, order) -> list[str]:
    r0 = hist.iloc[0]
    rows, facts = headline(hist, order)
    lem = hist[hist.backend == "lemke"]
    lem_ratio = _span(lem.time_ratio) if len(lem) else "—"
    qp = [f for f in facts if not f["setting"].startswith("lemke")]
    repro = [f for f in qp if f["loose"] is not None]
    never = [f["setting"] for f in qp if f["loose"] is None]
    md = ["## Headline: Example 1's whole history", "",
          f"`lcpfric.scenes.layer.run(layer(), backend, tol=tol, formulation=…)` over "
          f"0 → λ₁ → −λ₁ → λ₁ (paper mesh; Lemke at 1e-12: {int(r0.ref_events)} events in "
          f"{int(r0.ref_steps)} steps, amplitude {r0.amplitude:.4g}), its events (segment, "
          "node, new status) against Lemke's by `history_agreement.compare`. Ladder: "
          "✓ same events, ≠ other events, ✗ failed, T alarm. *Loosest reproducing*: the "
          "largest tol with ✓; *every tighter too from*: the largest tol from which every "
          "tighter one is ✓ as well (the ladder is not monotone). Time ratio: the whole "
          "history's wall time (minimum of 3 runs) over Lemke's at 1e-12 in the same case "
          f"(Lemke's own rows, Lemke at that tol over Lemke at 1e-12: {lem_ratio}; the "
          "noise, and the stepper's work, which depends on tol).", "",
          f"- {len(repro)} of {len(qp)} QP settings reproduce Lemke's events at some "
          "tolerance (the loosest such, and the time ratio there; not necessarily at every "
          "tighter one: see the ladder)" + (": " + ", ".join(
              f"{f['setting']} at {_tol(f['loose'])} (×{_g(f['ratio'], '.3g')})"
              for f in repro) if repro else "") + ".",
          f"- Never at any tolerance: {', '.join(never) if never else 'none'}.", "",
          markdown_table(rows), ""]
    return md


def _span(v, fmt=".3g") -> str:
    v = sorted(float(x) for x in v if _num(x))
    if not v:
        return "—"
    lo, hi = format(v[0], fmt), format(v[-1], fmt)
    return lo if lo == hi else f"{lo}–{hi}"


def _solve_sections(sol: pd.DataFrame, order, png) -> list[str]:
    wrong = sol[sol.outcome == "found but wrong"]
    certified = sol[sol.found.astype(str).isin(["True", "true", "1", "1.0"])]
    ratio = (certified.indep.astype(float) / certified.tol.astype(float))
    lem = sol[sol.backend == "lemke"]
    lem_err = lem.force_err.astype(float)
    passed_not = sol[(sol.outcome == "not found") & sol.indep_pass.astype(str).isin(
        ["True", "true"])]
    n_prob = sol.problem.nunique()
    md = ["## Found but wrong", "",
          f"**{len(wrong)}** of {len(certified)} rows the library certified are rejected by "
          "the independent check (this class must be empty)"
          + (": " + ", ".join(f"{r.problem} {r.setting} at {_tol(r.tol)} (check "
                              f"{_g(r.indep)})" for r in wrong.itertuples()) if len(wrong)
             else "") + ". "
          f"Over the certified rows the check is at most {_g(ratio.max())} × tol "
          f"(median {_g(ratio.median())}); {len(passed_not)} rows the library did *not* "
          "certify pass the check at 10 × tol (the check is the weaker of the two: one "
          "scale for the whole problem). Lemke against its own reference: force error at "
          f"most {_g(lem_err.max())} over {len(lem)} rows.", "",
          "## Success rate and time per setting", "",
          f"Found / problems ({n_prob} problems) and the shifted geometric mean of the wall "
          "time per solve, per setting and tolerance.", "",
          markdown_table(setting_table(sol, order)), ""]
    best = _best(sol, order)
    if best:
        md += best
    if png:
        figure(sol, order, png)
        md += [f"![work against precision]({os.path.basename(png)})", "",
               "*Figure: one panel per problem group. Each curve is one backend and "
               "formulation (colour: backend; solid tresca, dashed saxce, dotted direct) "
               "through the tolerance ladder 1e-2 … 1e-12; a point's x is the worst "
               "relative force error over the group's problems at that tolerance (of the "
               "point each backend returned, found or not), its y the shifted geometric "
               f"mean (shift {SHIFT * 1e3:g} ms) of the wall time per solve. Filled: every "
               "problem of the group found; hollow: at least one not (a failed solve's "
               "returned point; 1 when it returned nothing usable, w = 0; errors above 10 "
               "drawn at 10). Lemke is one "
               "star: its answer does not depend on tol, and its error against its own "
               f"reference is 0, drawn at {FLOOR:g}; errors below the dotted line (1e-16) "
               "are round-off.*", ""]
    md += ["## Failures, and why", "",
           "Every row that is not *found*, grouped per setting by reason (the message "
           "with its numbers replaced by #).", "", *failure_digest(sol, order), ""]
    md += ["## Per problem", "",
           "Force error of each setting along the ladder (found rows); ✗: not found — nc "
           "not converged, NC nonconvex, tl time limit, num numerical error, cf "
           "certificate failed (the backend claimed success), it iteration limit, R "
           "raised, T alarm; **W**: found but wrong. Last column: the wall time at "
           "tol 1e-12.", ""]
    for p in sorted(set(sol.problem), key=lambda p: (GROUPS.index(group_of(p)),
                                                     int(sol[sol.problem == p].n.iloc[0]),
                                                     p)):
        s = sol[sol.problem == p]
        r0 = s.iloc[0]
        lt = s[(s.backend == "lemke")]
        md += [f"### {p}", "",
               f"n = {int(r0.n)}, k = {int(r0.k)} contacts; Lemke's reference at 1e-12: "
               f"found {r0.ref_found}, certificate measure {_g(r0.ref_cert)}"
               + (f", wall {_g(lt.wall_s.min() * 1e3, '.3g')} ms" if len(lt) else "")
               + ".", "", problem_table(s, order), ""]
    return md


def _best(sol: pd.DataFrame, order) -> list[str]:
    """Per group, the settings that found every problem at some tolerance: the fastest
    such (setting, tol) by shifted geometric mean, against Lemke's."""
    out = []
    for g in GROUPS:
        s = sol[sol.group == g]
        if not len(s):
            continue
        lem = s[s.backend == "lemke"]
        lem = _at(lem, float(lem.tol.min())) if len(lem) else lem  # its tightest tol
        lt = sgm(lem.wall_s) if len(lem) else math.nan
        cands = []
        for (b, f, t), x in s.groupby(["backend", "formulation", "tol"]):
            if b != "lemke" and (x.outcome == "found").all():
                cands.append((sgm(x.wall_s), label(b, f), float(t),
                              float(x.force_err.astype(float).max())))
        cands.sort()
        if cands:
            t0, name, tol, err = cands[0]
            out.append(f"- {g}: {len(cands)} QP (setting, tol) pairs find every problem; "
                       f"the fastest is {name} at {_tol(tol)} ({t0 * 1e3:.3g} ms, worst "
                       f"force error {err:.1g}), Lemke {lt * 1e3:.3g} ms (ratio "
                       f"{t0 / lt:.3g}).")
        else:
            out.append(f"- {g}: no QP setting finds every problem at any tolerance; Lemke "
                       f"{lt * 1e3:.3g} ms.")
    return out + [""] if out else []

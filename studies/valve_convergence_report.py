"""The report of ``studies/valve_convergence.py``, built from its table alone: the mesh
convergence of Example 2 (resultants, peak and end pressures, slip onsets, increments,
dissipation) and every backend against Lemke, with why the QP backends fail at μ = 0.3.
"""

from __future__ import annotations

import math
import platform

import numpy as np
import pandas as pd

import lcpfric
from lcpfric.scenes.report import markdown_table
from lcpfric.scenes.valve import REGIONS

TAG = dict(zip(REGIONS, ("vc1", "vc2", "cr"), strict=True))  # column suffix per region
CYCLES = 2
MUS = (0.3, 0.1)  # the paper's, and one below tan 7° = 0.123
RELAX = (0.7, 0.5)  # around the ω below which the relaxed fixed point contracts at μ = 0.3
BACKEND_TOL = 1e-8  # the QP backends' certificate (accuracy "high")
SEGMENTS = ("loading A → B", "unloading B → C", "reloading C → D", "unloading D → E")
#: What the ends of each face are (coordinate r on region 1, z on regions 2 and 3).
ENDS = {"vc1": ("the bead's inner edge", "the bead's outer edge, on the stem's surface"),
        "vc2": ("the cotter's lower end", "the groove's lower edge"),
        "cr": ("the retainer's lower edge", "the retainer's top edge")}


def _num(v) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and math.isfinite(v)


def _rel(a, b):
    """(b − a)/|a|, or None."""
    return (b - a) / abs(a) if _num(a) and _num(b) and a != 0 else None


def _pct(x, digits: int = 3) -> str:
    return "—" if x is None else f"{100 * x:+.{digits}g} %"


def _cell(v) -> str:
    return "none" if not _num(v) else f"{v:.5g}"


def _series(m: pd.DataFrame, col: str) -> list:
    return [None if pd.isna(v) else v for v in m[col]]


def quantity_table(m: pd.DataFrame, key: str, points=("B", "C"), where: bool = False,
                   regions=REGIONS) -> str:
    """Rows: region (× point); columns: each refine and the change between the last two."""
    refs = [int(r) for r in m.refine]
    rows = []
    for name, tag in ((n, TAG[n]) for n in regions):
        for pt in points:
            col = f"{key}_{pt}_{tag}" if pt else f"{key}_{tag}"
            v = _series(m, col)
            row = {"region": name} | ({"point": pt} if pt else {})
            row |= {f"refine {r}": _cell(x) for r, x in zip(refs, v, strict=True)}
            row[f"Δ {refs[-2]} → {refs[-1]}"] = _pct(_rel(v[-2], v[-1]))
            if where:
                ax = m[f"axis_{tag}"].iloc[0]
                row["where (mm)"] = f"{ax} = " + " / ".join(
                    f"{x:.4g}" for x in m[f"at_{pt}_{tag}"])
            rows.append(row)
    return markdown_table(rows)


def mesh_table(m: pd.DataFrame) -> str:
    rows = []
    for _, r in m.iterrows():
        row = {"refine": int(r.refine), "contact nodes": int(r.nodes)}
        row |= {f"nodes {n}": int(r[f"nodes_{t}"]) for n, t in TAG.items()}
        row |= {f"quads {b}": int(r[f"quads_{b}"]) for b in ("valve", "cotter", "retainer")}
        rows.append(row)
    return markdown_table(rows)


def simple_table(m: pd.DataFrame, cols: dict, digits: int = 5, unit: str | None = None) -> str:
    """Rows: quantities; columns: each refine and the change between the last two (relative,
    or in ``unit`` where a relative change means nothing, as for a lift near 0)."""
    refs = [int(r) for r in m.refine]
    rows = []
    for label, col in cols.items():
        v = _series(m, col)
        row = {"quantity": label} | {f"refine {r}": _cell(x) if digits == 5 else
                                      (f"{x:.{digits}g}" if _num(x) else "none")
                                      for r, x in zip(refs, v, strict=True)}
        key = f"Δ {refs[-2]} → {refs[-1]}" + (f" ({unit})" if unit else "")
        row[key] = (_pct(_rel(v[-2], v[-1])) if unit is None else
                    f"{v[-1] - v[-2]:+.3g}" if _num(v[-2]) and _num(v[-1]) else "—")
        rows.append(row)
    return markdown_table(rows)


def mesh_notes(m: pd.DataFrame) -> list[str]:
    """What converges and what does not, every number from the table."""
    refs = [int(r) for r in m.refine]
    last = m.iloc[-1]
    lab = f"refine {refs[-2]} → {refs[-1]}"
    out = ["## What converges and what does not", ""]
    # resultants
    ch = [(abs(_rel(m[f"P_{pt}_{t}"].iloc[-2], m[f"P_{pt}_{t}"].iloc[-1])), n, pt)
          for n, t in TAG.items() for pt in ("B", "C")]
    worst = max(ch)
    area = {t: (m[f"P_B_{t}"] / m[f"pmean_B_{t}"]).to_numpy() for t in TAG.values()}
    same_area = all(np.ptp(a) <= 1e-9 * a.mean() for a in area.values())
    a_r, mu = math.radians(last.cone_angle), last.mu
    statics = last.F_B / (math.sin(a_r) + mu * math.cos(a_r))
    all_slip = all(int(r.slipping_B_cr) + int(r.open_B_cr) == int(r.nodes_cr)
                   for _, r in m.iterrows())
    dev = float(np.abs(m.P_B_cr / statics - 1).max())
    out.append(
        ("- **Resultants converge** (to a fraction of a percent). " if worst[0] < 0.01 else
         "- **Resultants do not settle to a fraction of a percent yet.** ")
        + f"From {lab} the normal resultant ΣP of every region at B "
        f"and C changes by at most {100 * worst[0]:.2g} % ({worst[1]} at {worst[2]}); the "
        + ("mean pressure changes by the same fractions (the faces' ring areas sum to the "
           "same area on every mesh). " if same_area else
           "mean pressure follows it (the face areas differ between meshes). ")
        + (f"On the cone at B every closed node slips on every mesh "
           f"({int(last.slipping_B_cr)} slipping, {int(last.open_B_cr)} open at refine "
           f"{refs[-1]}), so the retainer's axial balance fixes ΣP = F/(sin α + μ cos α) = "
           f"{last.F_B:.5g}/(sin {last.cone_angle:g}° + {mu:g} cos {last.cone_angle:g}°) = "
           f"{statics:.6g} N independently of the mesh; the table's values are within "
           f"a relative {dev:.1g} of it." if all_slip else
           "At B the cone does not slip everywhere, so its ΣP is not fixed by statics."))
    # peaks
    grow, settle = [], []
    for n, t in TAG.items():
        for pt in ("B", "C"):
            v = m[f"pmax_{pt}_{t}"].to_numpy()
            at = m[f"at_{pt}_{t}"].to_numpy()
            ratios = v[1:] / v[:-1]
            end = ("hi" if np.allclose(at, last[f"hi_{t}"]) else
                   "lo" if np.allclose(at, last[f"lo_{t}"]) else None)
            if end and np.all(ratios > 1.05):
                expo = np.log(ratios) / np.log(np.array(refs[1:]) / np.array(refs[:-1]))
                grow.append(f"{n} at {pt}, at {ENDS[t][end == 'hi']} ({last[f'axis_{t}']} = "
                            f"{at[-1]:.4g} mm): {' → '.join(f'{x:.4g}' for x in v)} MPa, "
                            f"×{' then ×'.join(f'{x:.3g}' for x in ratios)} per refinement, "
                            f"{v[-1] / v[0] - 1:+.0%} from refine {refs[0]} to {refs[-1]} "
                            f"(as h^−e with e = {'/'.join(f'{x:.2f}' for x in expo)}, h the "
                            "spacing)")
            else:
                where = ("at " + ENDS[t][end == "hi"] if end else
                         f"inside the face ({last[f'axis_{t}']} = "
                         + "/".join(f"{x:.3g}" for x in at) + " mm)")
                settle.append(f"{n} at {pt} {where}: {_pct(_rel(v[-2], v[-1]), 2)}")
    out.append(
        ("- **Peak pressures at sharp corners do not converge**: where a face ends at a "
         "sharp corner the pressure is singular, and the nodal value (force over ring area, "
         "an average over the end node's tributary length) grows as the spacing h shrinks, "
         "with no limit. " + "; ".join(grow) + "." if grow else
         "- **No peak pressure grows steadily at a face's end** (no sign of a corner "
         "singularity on these meshes).")
        + " The other peaks: " + ("; ".join(settle) if settle else "none") + f" ({lab}).")
    grows, flat, zero = [], [], {}  # every face end, the peaks' included
    for n, t in TAG.items():
        for end in ("lo", "hi"):
            for pt in ("B", "C"):
                v = m[f"p{end}_{pt}_{t}"].to_numpy()
                where = f"{ENDS[t][end == 'hi']} ({n}) at {pt}"
                if v.max() <= 0:
                    zero.setdefault(f"{ENDS[t][end == 'hi']} ({n})", []).append(pt)
                    continue
                peak = float(last[f"pmax_{pt}_{t}"])
                txt = (f"{where}: {' → '.join(f'{x:.3g}' for x in v)} MPa"
                       + (f" (a low pressure: {v[-1] / peak:.0%} of the face's peak)"
                          if v[-1] < 0.5 * peak else ""))
                (grows if np.all(v[1:] > 1.05 * v[:-1]) else flat).append(txt)
    out.append("- **Face ends** (pressure at the end nodes, refine " + "/".join(map(str, refs))
               + "): it grows by more than 5 % with every refinement at "
               + ("; ".join(grows) if grows else "none") + ". It does not at "
               + ("; ".join(flat) if flat else "none")
               + (". No pressure (open) at " + "; ".join(f"{k} at {' and '.join(v)}"
                                                        for k, v in zero.items())
                  if zero else "") + ".")
    # onsets
    parts, spreads = [], []
    for what, seg in (("unload", "unloading"), ("reload", "reloading")):
        for n, t in TAG.items():
            v = m[f"{what}_{t}"]
            if v.isna().all():
                parts.append(f"{n} never slips on {seg}")
            elif v.isna().any():
                parts.append(f"{n} on {seg}: "
                             + " / ".join(_cell(x) for x in _series(m, f"{what}_{t}"))
                             + " mm (slips on some meshes only)")
            else:
                spreads.append((float(np.ptp(v)), n, seg))
                start = last.lift if what == "unload" else 0.0
                d = np.diff(v.to_numpy())
                parts.append(f"{n} on {seg}: " + " / ".join(f"{x:.4g}" for x in v) + " mm"
                             + (" (at once, on every mesh)" if np.allclose(v, start) else
                                f" (spread {np.ptp(v):.3g} mm"
                                + (", not monotone in refine" if np.any(d > 0)
                                   and np.any(d < 0) else "") + ")"))
    big = max(spreads) if spreads else None
    out.append("- **Slip onsets** (lift in mm, refine " + "/".join(map(str, refs)) + "): "
               + "; ".join(parts) + "."
               + (f" The largest spread is {big[0]:.3g} mm ({big[1]}, {big[2]}), "
                  f"{big[0] / last.lift:.2%} of the {last.lift:g} mm lift." if big else ""))
    # increments and cycles
    inc = [c for c in m.columns if c.startswith("inc_")]
    per = [m[c].to_numpy() / m.nodes.to_numpy() for c in inc[1:]]
    out.append("- **Increments do not converge, by construction**: the stepper ends a step "
               "at every status change, so their count grows with the nodes; "
               + "; ".join(f"{SEGMENTS[int(c[4:])]}: {' / '.join(str(int(x)) for x in m[c])} "
                           f"({' / '.join(f'{x:.2f}' for x in p)} per contact node)"
                           for c, p in zip(inc[1:], per, strict=True))
               + f"; loading A → B takes {' / '.join(str(int(x)) for x in m[inc[0]])}.")
    parts = []
    for c in (1, 2):
        ch = [(abs(_rel(m[f"{k}{c}_{t}"].iloc[-2], m[f"{k}{c}_{t}"].iloc[-1]) or 0), k, n, t)
              for k in ("diss", "wear") for n, t in TAG.items()
              if _num(m[f"{k}{c}_{t}"].iloc[-2]) and m[f"{k}{c}_{t}"].iloc[-2] > 0]
        if ch:
            x, k, n, t = max(ch)
            parts.append(f"cycle {c} by at most {100 * x:.2g} % ({n}, whose dissipation is "
                         f"{m[f'diss{c}_{t}'].iloc[-1]:.2g} N·mm of the cycle's "
                         f"{sum(m[f'diss{c}_{u}'].iloc[-1] for u in TAG.values()):.2g})")
    out.append(f"- **Dissipation and wear indicator per cycle** change from {lab} in "
               + "; in ".join(parts) + ".")
    out.append("")
    return out


def _span(values, fmt: str = ".3g") -> str:
    """``a`` or ``a–b`` (the smallest and largest, as formatted)."""
    v = sorted(float(x) for x in values)
    lo, hi = format(v[0], fmt), format(v[-1], fmt)
    return lo if lo == hi else f"{lo}–{hi}"


def backend_notes(bk: pd.DataFrame, rx: pd.DataFrame, m: pd.DataFrame) -> list[str]:
    """The fixed point on the self-locking cone, checked against the table."""
    alpha = float(bk.cone_angle.dropna().iloc[0])
    tan = math.tan(math.radians(alpha))
    out = [f"## Why the QP backends fail at μ = {bk.mu.max():g}", "",
           "The QP backends run the `tresca` fixed point (docs/formulation.md §4): each QP "
           "is a friction problem with a given friction bound μP, P the normal forces of the "
           "previous iterate, and the bound is then updated. On the cone, the retainer is "
           "held only by contact; where the cone slips, the retainer's axial balance is "
           "N sin α + (friction bound) cos α = F with the bound μ N_prev, so the next "
           "normal force is N = (F − μ N_prev cos α)/sin α. It depends on the previous one "
           "with slope −μ cos α / sin α = −μ/tan α, whose magnitude exceeds 1 exactly when "
           f"μ > tan α = tan {alpha:g}° = {tan:.3g}, the cone's self-locking condition (a "
           "wedge that friction alone can hold). Then every iterate lands on the other side "
           "of the solution, farther from it than the one before: the iteration cannot "
           "converge, and the driver gives up when its QPs stop making progress. Below tan α "
           "the map contracts. Lemke's method pivots on the LCP itself, with no such "
           "iteration, and is not affected."]
    d = m[m.refine == 1]
    if len(d) and np.isclose(float(d.mu.iloc[0]), MUS[0]):
        r = d.iloc[0]
        a_r = math.radians(float(r.cone_angle))
        out += ["", f"The argument's premise holds at the first solve (the installation, lift "
                f"0), on the default mesh at μ = {r.mu:g} (the mesh table, refine 1): of the "
                f"{int(r.nodes_cr)} cone nodes {int(r.slipping_A_cr)} slip, "
                f"{int(r.open_A_cr)} are open and "
                f"{int(r.nodes_cr - r.slipping_A_cr - r.open_A_cr)} stick, and ΣP = "
                f"{r.P_A_cr:.6g} N against F/(sin α + μ cos α) = {r.F_A:g}/"
                f"{math.sin(a_r) + r.mu * math.cos(a_r):.5f} = "
                f"{r.F_A / (math.sin(a_r) + r.mu * math.cos(a_r)):.6g} N."]
    lines = []
    for mu in sorted(bk.mu.unique(), reverse=True):
        sub = bk[(bk.mu == mu) & (bk.backend != "lemke")]
        ok = sub[sub.same_sequence == "yes"]
        fail = sub[sub.same_sequence.astype(str).str.startswith("failed")]
        first, later = fail[fail.fail_step == 0], fail[fail.fail_step != 0]
        s = (f"at μ = {mu:g} (slope {-mu / tan:.3g}) {len(ok)} of the {len(sub)} QP "
             "backends reproduce Lemke's event sequence"
             + (f" (largest Δlift {ok.max_dlambda.astype(float).max():.2g} mm)"
                if len(ok) else ""))
        if len(sub) - len(ok) - len(fail):
            s += f", {len(sub) - len(ok) - len(fail)} finish with other events"
        if len(first):
            ms = first.fail_measure.dropna()
            s += (f"; {len(first)} fail at the first solve (lift 0)"
                  + (f", the fixed point stalled at a certificate measure {_span(ms)}"
                     if len(ms) else ""))
        if len(later):
            ms = later.fail_measure.dropna()
            tol = float(later.tol.iloc[0])
            back = (later.lift - later.fail_lift) / later.lift
            s += (f"; {len(later)} ({', '.join(later.backend)}) fail later, at step "
                  + _span(later.fail_step.dropna(), "g") + " (lift "
                  + _span(later.fail_lift.dropna(), "g") + " mm"
                  + (f": the first unloading step, {_span(back, '.0%')} of the way back "
                     "from full lift" if (back > 0).all()
                     and (later.fail_step == later.ref_loading + 1).all() else "") + ")")
            if len(ms):
                s += (f", stalled at a certificate measure {_span(ms, '.2g')}, "
                      f"{ms.max() / tol:.2g}× the tolerance {tol:g} at most: an accuracy "
                      "floor of the inner solver, not the divergence above")
            if all("clarabel" in b or b == "cvxpy" for b in later.backend):
                s += " (all three run Clarabel's interior point: cvxpy's default solver is " \
                     "Clarabel)" if len(later) == 3 else " (all run Clarabel)"
        lines.append(s)
    qp = bk[bk.backend != "lemke"]
    high, low = qp[qp.mu > tan], qp[qp.mu < tan]
    agrees = (len(high) and (high.fail_step == 0).all()
              and len(low) and not (low.fail_step == 0).any())
    out += ["", "Observed: " + "; ".join(lines) + ". "
            + ("This is what the argument predicts: above tan α every QP backend fails at the "
               "first solve; below it none fails there (and those that fail later fail for "
               "another reason)." if agrees else
               "This is not all that the argument predicts (above tan α every QP backend "
               "should fail at the first solve, below it none should): see the table.")]
    if len(rx):
        mu = float(rx.mu.iloc[0])
        crit = 2 / (1 + mu / tan)
        res = []
        for _, r in rx.sort_values("relax", ascending=False).iterrows():
            res.append(f"ω = {r.relax:g} (slope {1 - r.relax * (1 + mu / tan):+.2f}: "
                       f"{'contracts' if r.relax < crit else 'diverges'}) "
                       + ("reproduces Lemke's events" if r.same_sequence == "yes" else
                          "fails" + (f" at step {int(r.fail_step)}" if _num(r.fail_step)
                                     else "")))
        predicted = all((r.same_sequence == "yes") == (r.relax < crit)
                        for _, r in rx.iterrows())
        out += ["", "A check: under-relaxation ω replaces the next iterate N by (1 − ω) "
                "N_prev + ω N, so the slope becomes 1 − ω (1 + μ/tan α) and the iteration "
                f"contracts for ω < 2/(1 + μ/tan α) = {crit:.3g} at μ = {mu:g}. With "
                f"`{rx.backend.iloc[0]}` at μ = {mu:g}: " + "; ".join(res) + ". "
                + ("As predicted." if predicted else "Not as predicted.")]
    return out + [""]


def _outcomes(bk: pd.DataFrame) -> pd.DataFrame:
    """The backend rows for display: a short outcome, "—" for what does not apply."""
    def outcome(r):
        if r.same_sequence in ("reference", "yes", "no"):
            return {"reference": "reference", "yes": "same events",
                    "no": "other events"}[r.same_sequence]
        where = (f"at step {int(r.fail_step)} (lift {r.fail_lift:g} mm)"
                 if _num(r.get("fail_step")) else "")
        if _num(r.get("fail_qps")):
            return (f"failed {where}: fixed point stalled after {int(r.fail_qps)} QPs at "
                    f"certificate measure {r.fail_measure:.3g}")
        return f"failed {where}: {str(r.same_sequence).removeprefix('failed: ')}"
    out = bk.assign(outcome=bk.apply(outcome, axis=1)).rename(
        columns={"max_dlambda": "largest Δlift (mm)"})
    return out.astype(object).where(out.notna(), "—")


def report(df: pd.DataFrame) -> str:
    ok = df[df.status == "ok"]
    m = ok[ok.part == "mesh"].sort_values("refine")
    md = ["# Example 2: mesh convergence, and every backend", "",
          f"`lcpfric study valve_convergence` on "
          f"{platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"numpy {np.__version__}, lcpfric {lcpfric.__version__}. Units mm, N, MPa; the load "
          "is the valve's lift (A closed, B full lift, C closed, D full lift, E closed). "
          "Pressures are nodal forces over ring areas (lumped recovery); ΣP is the "
          "region's total normal ring force, the mean pressure ΣP/Σ(ring area). Backend "
          f"Lemke (certificate 1e-10), {CYCLES} lift cycles. Δ: the relative change between "
          "the two finest meshes. Region 1 is the bead's upper face on the groove's flank "
          "(coordinate r), region 2 the cotter's bore below the bead (z), region 3 the cone "
          "(z).", ""]
    if len(m) >= 2:
        nodes = m[[f"nodes_{t}" for t in TAG.values()]].to_numpy() - 1
        ratio = (m.refine.to_numpy() / m.refine.iloc[0])[:, None]
        split = bool(np.all(nodes == nodes[0] * ratio))
        md += ["## Meshes", "", mesh_table(m),
               ("Each face's intervals are those of refine 1 split in refine: its node count "
                "is (n₁ − 1)·refine + 1." if split else ""), "",
               *mesh_notes(m),
               "## Normal resultant ΣP (N)", "", quantity_table(m, "P"),
               "## Mean pressure ΣP/Σ(ring area) (MPa)", "", quantity_table(m, "pmean"),
               "## Peak pressure (MPa) and where it is", "",
               "Where: the node of the largest pressure on each mesh (refine "
               + " / ".join(str(int(r)) for r in m.refine) + ").", "",
               quantity_table(m, "pmax", where=True),
               "## Pressure at the ends of each face (MPa)", "",
               "lo: the face's lower end (smallest r or z), hi: its upper end; "
               + "; ".join(f"{n}: lo {ENDS[t][0]} ({m[f'axis_{t}'].iloc[0]} = "
                           f"{m[f'lo_{t}'].iloc[-1]:.4g}), hi {ENDS[t][1]} "
                           f"({m[f'hi_{t}'].iloc[-1]:.4g})" for n, t in TAG.items()) + ".", "",
               quantity_table(m, "plo").replace("| region |",
                                                               "| region (lo end) |", 1),
               quantity_table(m, "phi").replace("| region |",
                                                               "| region (hi end) |", 1),

               "## Slip onsets (lift, mm)", "",
               "The lift at which a node of the region first slips on the segment (\"none\": "
               "never; unloading starts at full lift, reloading at 0). On loading every region "
               "slips from the installation on (lift 0) on every mesh. The change is in mm: "
               "a relative change of a lift near 0 means nothing.", "",
               simple_table(m, {f"{n}, unloading B → C": f"unload_{t}" for n, t in TAG.items()}
                            | {f"{n}, reloading C → D": f"reload_{t}" for n, t in TAG.items()},
                            unit="mm"),
               "## Increments per segment", "",
               simple_table(m, {SEGMENTS[int(c[4:])]: c for c in m.columns
                                if c.startswith("inc_")}),
               "## Dissipation and wear indicator ∫P|ds| per cycle (N·mm)", "",
               "Cycle 1: A → B → C (with the installation), cycle 2: C → D → E.", "",
               simple_table(m, {f"{w} {n}, cycle {c}": f"{k}{c}_{t}" for c in (1, 2)
                                for w, k in (("dissipation", "diss"), ("wear", "wear"))
                                for n, t in TAG.items()}),
               "## Times (s)", "",
               simple_table(m, {"build (FE assembly, condensation)": "build_s",
                                "history (Lemke, every step)": "history_s",
                                "of which the solves": "solve_s"}, digits=3)]
    bk = ok[ok.part == "backend"]
    rx = ok[ok.part == "relax"]
    if len(bk):
        order = list(dict.fromkeys(["lemke", *sorted(bk.backend)]))
        bk = bk.assign(_o=bk.backend.map(order.index)).sort_values(
            ["mu", "_o"], ascending=[False, True])
        show = _outcomes(bk)[["mu", "backend", "events", "outcome", "largest Δlift (mm)",
                              "steps", "solve_s"]]
        md += ["## Backends on the default mesh (one cycle; tresca fixed point, accuracy "
               f"high, certificate {BACKEND_TOL:g})", "",
               "Outcome: \"same events\" when every status change (segment, node, new "
               "status) comes in Lemke's order, else \"other events\" or why it failed; "
               "largest Δlift: the largest absolute difference of an event's lift from "
               "Lemke's.",
               "", markdown_table(show.astype(object).where(show.notna(), "—")
                                  .to_dict("records")),
               *backend_notes(bk, rx, m)]
    if len(rx):
        show = _outcomes(rx)[["backend", "mu", "relax", "events", "outcome",
                              "largest Δlift (mm)", "steps", "solve_s"]]
        md += [f"## The check: the under-relaxed fixed point at μ = {rx.mu.iloc[0]:g}", "",
               markdown_table(show.to_dict("records"))]
    failed = df[df.status == "failed"]
    if len(failed):
        cols = [c for c in ("part", "refine", "backend", "mu", "relax", "error")
                if c in failed]
        md += ["## Cases that raised", "",
               markdown_table(failed[cols].astype(object).where(failed[cols].notna(), "")
                              .to_dict("records"))]
    return "\n".join(md)

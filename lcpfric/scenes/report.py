"""Tables and the markdown report of Example 1 (the layer on a half-plane).

* :func:`event_rows`: one row per status change along the history (λ, segment, node x/a).
* :func:`comparison_rows`: this run against the paper and Comninou & Barber (1983), each
  slip zone separately and each reference only where it applies.
* :func:`backend_rows`: the event loads of other backends against Lemke's.
* :func:`write_report`: the figures (:mod:`lcpfric.scenes.layer_figures`) and a markdown
  report that defines its symbols and links them.

Signs: ``S_T`` is the friction force on the layer along +x (:mod:`lcpfric.fem.contact`);
the shear traction reported is the one the layer exerts on the half-plane, ``q = −S_T/ℓ``
(ℓ the node's tributary length, or the consistent recovery), positive along the load ``Q``;
``p = P/ℓ``.
"""

from __future__ import annotations

import os

import numpy as np

from ..stepping import EventKind
from .layer import (
    COMNINOU_BARBER,
    DEPENDS,
    LAMBDA1,
    PAPER,
    SEGMENTS,
    LayerResult,
    reference,
)
from .layer_tractions import Tractions

__all__ = ["event_rows", "comparison_rows", "backend_rows", "markdown_table",
           "write_report"]


def _fmt(v, digits: int = 5) -> str:
    if v is None or v == ():
        return "none"
    if isinstance(v, tuple) and isinstance(v[0], tuple):  # several intervals
        return "; ".join(_fmt(z, digits) for z in v)
    if isinstance(v, tuple):
        return f"{v[0]:.{digits}g} … {v[1]:.{digits}g}"
    if isinstance(v, float | np.floating):
        return f"{v:.{digits}g}"
    return str(v)


def markdown_table(rows: list[dict]) -> str:
    """A pipe table of ``rows`` (the keys of the first row are the columns)."""
    if not rows:
        return "(none)\n"
    cols = list(rows[0])
    out = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    out += ["| " + " | ".join(_fmt(r[c]) for c in cols) + " |" for r in rows]
    return "\n".join(out) + "\n"


def _segment_name(j: int) -> str:
    """The name of segment ``j`` of ``0 → λ₁ → −λ₁ → λ₁`` and of the cycles after it."""
    if j < len(SEGMENTS):
        return SEGMENTS[j]
    return f"{'unloading' if j % 2 else 'reloading'}, cycle {(j + 1) // 2}"


def event_rows(result: LayerResult) -> list[dict]:
    """One row per status change: the λ at which it happens, the segment, the node."""
    rows, x = [], result.scene.x
    for s in result.path.steps:
        if s.event.kind in (EventKind.PRELOAD, EventKind.START):
            continue
        for c in s.event.changes:
            rows.append({"λ": float(s.load), "segment": _segment_name(s.segment),
                         "event": c.how, "x/a": float(x[c.node])})
    return rows


_QUANTITIES = (("first slip λ (loading)", "first_slip"), ("slip zones x/a at A", "zone_A"),
               ("back slip starts at λ (unloading)", "back_slip"),
               ("back-slip zones x/a at B", "zone_B"),
               ("slip on reloading to λ₁ starts at λ", "reload_slip"))
_NOT_HERE = {"lambda1": f"— (for λ₁ = {LAMBDA1:g})", "reached": "— (not reached)"}


def _reference_cell(source: dict, key: str, lambda1: float):
    v = reference(source, key, lambda1)
    if v is None:
        return _NOT_HERE.get(DEPENDS.get(key), "—") if key in source else "—"
    return v


def comparison_rows(result: LayerResult, threshold: float | None = None) -> list[dict]:
    """This run, the paper and Comninou & Barber (as quoted by the paper) side by side: each
    slip zone separately, and a reference only where it applies to this run's λ₁
    (:func:`~lcpfric.scenes.layer.reference`; "—" where it does not)."""
    lam = result.lambda1
    ours = dict(first_slip=result.first_slip, zone_A=result.zones_A,
                back_slip=result.back_slip, zone_B=result.zones_B,
                reload_slip=result.reload_slip)
    rows = [{"quantity": q, "this run": ours[k], "paper": _reference_cell(PAPER, k, lam),
             "Comninou & Barber": _reference_cell(COMNINOU_BARBER, k, lam)}
            for q, k in _QUANTITIES]
    if result.zones_C:
        rows.append({"quantity": "slip zones x/a at C", "this run": result.zones_C,
                     "paper": "—", "Comninou & Barber": "—"})
    if threshold is not None:
        rows.append({"quantity": "reload threshold λ₁", "this run": threshold,
                     "paper": PAPER["reload_threshold"],
                     "Comninou & Barber": COMNINOU_BARBER["reload_threshold"]})
    return rows


def _event_loads(result: LayerResult) -> list[tuple]:
    """``(segment, node, new status, λ)`` of every status change, in order."""
    return [(s.segment, c.node, c.after, s.load) for s in result.path.steps
            if s.event.kind not in (EventKind.PRELOAD, EventKind.START)
            for c in s.event.changes]


def backend_rows(reference: LayerResult, others: dict) -> list[dict]:
    """Each backend's run against ``reference`` (Lemke's): same event sequence (segment,
    node and new status of every change, in order), the largest ``|Δλ|`` of its events, steps
    and solve time. ``others`` maps a name to a :class:`LayerResult` or to an error message."""
    ref = _event_loads(reference)
    rows = [dict(backend=reference.path.backend, events=len(ref), same_sequence="reference",
                 max_dlambda=0.0, steps=len(reference.path.steps), solve_s=reference.time)]
    for name, res in others.items():
        if isinstance(res, str):
            rows.append(dict(backend=name, events="—", same_sequence=f"failed: {res}",
                             max_dlambda="—", steps="—", solve_s="—"))
            continue
        ev = _event_loads(res)
        same = [e[:3] for e in ev] == [e[:3] for e in ref]
        dl = max((abs(a[3] - b[3]) for a, b in zip(ev, ref, strict=True)),
                 default=0.0) if same else "—"
        rows.append(dict(backend=name, events=len(ev), same_sequence="yes" if same else "no",
                         max_dlambda=dl, steps=len(res.path.steps), solve_s=res.time))
    return rows


def write_report(result: LayerResult, out_dir: str, *, threshold: float | None = None,
                 backends: list[dict] | None = None, timings: dict | None = None,
                 fine: Tractions | None = None, recovery: str = "lumped") -> str:
    """Write the figures and ``report.md`` into ``out_dir``; returns the report's path.
    ``fine``: the mesh-converged tractions of the same history drawn over the run's (None:
    none drawn); ``recovery``: how the run's tractions are recovered from its nodal forces
    (:func:`lcpfric.fem.tractions`)."""
    from .layer_figures import cycle_figure, slip_zone_figure, traction_figures
    from .layer_tractions import tractions

    os.makedirs(out_dir, exist_ok=True)
    traction_figures(result, out_dir, tractions(result, recovery), fine)
    slip_zone_figure(result, out_dir)
    if len(result.path.history.segments) > 3:
        cycle_figure(result, out_dir)
    sc, p = result.scene, result.scene.params
    lam1 = result.lambda1
    overlay = (f"the black line is the same history on the mesh of refine {fine.refine} "
               f"({fine.nodes} contact nodes, every interval of the paper's mesh split in "
               f"{fine.refine}), close to mesh-converged: where the two differ, the "
               f"difference is this mesh's discretisation error"
               if fine is not None else "no mesh-converged solution is drawn")
    applies = ("the published slip zones, onsets and reload behaviour are those for "
               f"λ₁ = {LAMBDA1:g}, drawn and compared because this run has that amplitude"
               if reference(PAPER, "zone_A", lam1) is not None else
               f"this run's λ₁ = {lam1:g} is not the paper's {LAMBDA1:g}: only the "
               "references that do not depend on λ₁ (first slip, reload threshold) are "
               "drawn and compared")
    lines = [
        "# Example 1: a layer on a half-plane under a periodic tangential force", "",
        f"A layer of thickness **a** is pressed on a half-plane by a uniform pressure "
        f"**P₀** on its top and loaded there, at x = 0, by a tangential force "
        f"**Q = λ P₀ a** along +x; the load factor **λ** goes 0 → λ₁ (A) → −λ₁ (B) → λ₁ (C) "
        f"with λ₁ = {lam1:g}. x is along the interface from the load's line, in units of a; "
        f"p and q are the contact pressure and the shear traction the layer exerts on the "
        f"half-plane (positive along Q), in units of P₀; tractions are recovered from the "
        f"nodal contact forces by the {recovery} recovery.", "",
        f"Im & Kwak §4, Example 1: μ = {p['mu']:g}, E = {p['E']:g}, ν = {p['nu']:g} (both "
        f"bodies), plane strain; refine = {p['refine']} ({sc.problem.k} contact nodes, "
        f"{sc.quads[0]} + {sc.quads[1]} quadrilaterals), layer |x| ≤ {p['half_length']:g}a, "
        f"half-plane block {p['block']:g}a; backend `{result.path.backend}`; steps per "
        f"segment {result.steps}. References: the paper's own results and Comninou & Barber "
        f"(1983, C&B), the closed form for an infinite layer, as the paper quotes it; "
        f"{applies}.", "",
        "## Comparison", "",
        "Each slip zone is listed separately (ends midway between the outermost slipping "
        "node and its neighbour). \"—\" means the reference gives no value for this run.",
        "", markdown_table(comparison_rows(result, threshold)),
        "## Events", "", markdown_table(event_rows(result)),
    ]
    if backends:
        lines += ["## Backends against Lemke", "", markdown_table(backends)]
    if timings:
        lines += ["## Timings (s)", "", markdown_table([timings])]
    if len(result.path.history.segments) > 3:
        lines += periodic_lines(result)
    lines += ["## Figures", "",
              f"Contact pressure p/P₀ along the interface at A, B and C (the paper's Fig. 8); "
              f"{overlay}: ![pressure](pressure.png)", "",
              "Shear traction q/P₀ at A, B and C with ±μp on this mesh (the paper's Fig. 9); "
              "where q meets ±μp the node slips; grey band and green lines: the published "
              f"slip zones where they apply; {overlay}: ![shear](shear.png)", "",
              "Slip zones through the history, as bands in x/a over the λ of each step "
              "(red: the layer slips along +x over the half-plane, blue: along −x); each "
              "panel spans its segment from a margin before the first slip (the λ range "
              "without slip is stated); lines and bars: the published onsets and slip "
              "zones where they apply: ![slip zones](slip_zones.png)", ""]
    fn = os.path.join(out_dir, "report.md")
    with open(fn, "w", encoding="utf-8") as f:
        f.write("\n".join(lines))
    return fn


def cycle_rows(result: LayerResult) -> list[dict]:
    """One row per cycle: its steps, dissipation (in P₀²a²/E), the largest net and total
    slip of a node (in P₀a/E)."""
    sc = result.scene
    unit_s = sc.P0 * sc.a / sc.params["E"]
    return [{"cycle": c.index + 1, "steps": len(c.steps),
             "dissipation / (P₀²a²/E)": c.total / (sc.P0 * sc.a * unit_s),
             "largest net slip / (P₀a/E)": float(np.abs(c.net_slip).max() / unit_s),
             "largest slip path / (P₀a/E)": float(c.slipped.max() / unit_s)}
            for c in result.path.cycles()]


def periodic_lines(result: LayerResult) -> list[str]:
    """The report's section on a history of several cycles."""
    st = result.path.steady_state()
    when = (f", from cycle {st.from_cycle + 1} on (its end state repeats that of cycle "
            f"{st.from_cycle})" if st.from_cycle is not None else "")
    return ["## Periodic response", "",
            f"{st.cycles} cycles of λ = ±{result.lambda1:g} (cycle 1 starts from the unloaded "
            f"body). Steady response: **{st.response}**{when}. Shakedown: no slip in the "
            "repeating cycles; cyclic slip: nodes slip and return, the same dissipation "
            "every cycle; ratcheting: a net slip per cycle. Dissipation ∫|S_T||ds| and "
            "slip are exact per step (the step's forces and slip are linear in λ).", "",
            markdown_table(cycle_rows(result)),
            "Dissipation per cycle, accumulated slip and the wear indicator ∫ p |ds| along "
            "the interface at the end of each cycle: ![cycles](cycles.png)", ""]


def fine_tractions(result: LayerResult, recovery: str = "lumped",
                   refine: int | None = None) -> Tractions | None:
    """The mesh-converged tractions of ``result``'s history: with ``refine`` None, the
    committed ones (mesh :data:`~lcpfric.scenes.layer_tractions.CONVERGED_REFINE`) where they are of
    the same scene and history, else that mesh is run now (if finer than the run's);
    ``refine = 0``: none. Always with Lemke, the reference backend."""
    from .layer import layer, run
    from .layer_tractions import CONVERGED_REFINE, converged, tractions

    p = result.scene.params
    if refine == 0:
        return None
    if refine is None:
        done = converged(dict(p, lambda1=result.lambda1), recovery)
        if done is not None or p["refine"] >= CONVERGED_REFINE:
            return done
        refine = CONVERGED_REFINE
    fine = layer(**dict(p, refine=refine, lambda1=result.lambda1))
    return tractions(run(fine), recovery)


# ------------------------------------------------------------------------- command line
def cli(args) -> int:
    """``lcpfric run layer``: run, print the tables, write the report to ``--out``."""
    import time

    from .layer import LAMBDA1, layer, reload_threshold, run

    t0 = time.perf_counter()
    scene = layer(refine=args.refine, lambda1=args.lambda1 or LAMBDA1)
    t1 = time.perf_counter()
    cycles = getattr(args, "cycles", None) or "1"
    result = run(scene, args.backend, cycles=cycles if cycles == "steady" else int(cycles))
    t2 = time.perf_counter()
    others = None
    if args.backend != "lemke":
        others = backend_rows(run(scene, "lemke"), {args.backend: result})
    threshold = None
    if args.find_reload_threshold:
        lo = min(LAMBDA1, args.lambda1 or LAMBDA1)  # below the threshold (paper: 3.051)
        threshold, trials = reload_threshold(scene, args.backend, lo=lo)
        print(f"reload threshold λ₁ = {threshold:.4f} ({len(trials)} histories)")
    t3 = time.perf_counter()
    timings = {"FE assembly + condensation": t1 - t0, "history": t2 - t1,
               "solve (backend)": result.time, "extra runs": t3 - t2}
    print(f"Example 1: {scene.problem.k} contact nodes, {scene.quads[0]} + {scene.quads[1]} "
          f"quads, backend {args.backend}, steps per segment {result.steps}")
    print("\nEvents\n" + markdown_table(event_rows(result)))
    print("Comparison (a reference only where it applies to this λ₁)\n"
          + markdown_table(comparison_rows(result, threshold)))
    if others:
        print("Backends against Lemke\n" + markdown_table(others))
    if len(result.path.history.segments) > 3:
        print("\n".join(periodic_lines(result)[:-2]))
    print("Timings (s)\n" + markdown_table([timings]))
    if args.out:
        recovery = getattr(args, "recovery", "lumped")
        t4 = time.perf_counter()
        fine = fine_tractions(result, recovery, getattr(args, "converged", None))
        timings["converged reference"] = time.perf_counter() - t4
        fn = write_report(result, args.out, threshold=threshold, backends=others,
                          timings=timings, fine=fine, recovery=recovery)
        print(f"report: {fn}")
    return 0

"""Tables, figures and the markdown report of Example 1 (the layer on a half-plane).

* :func:`event_rows`: one row per status change along the history (λ, segment, node x/a).
* :func:`comparison_rows`: this run against the paper and Comninou & Barber (1983).
* :func:`backend_rows`: the event loads of other backends against Lemke's.
* :func:`traction_figures`: normal pressure and shear traction along the interface at A, B
  and C (the paper's Figs 8–9), with ``±μp`` drawn for reference.
* :func:`slip_zone_figure`: the slip zones against λ through the history.
* :func:`write_report`: the figures and a markdown report linking them.

Signs: ``S_T`` is the friction force on the layer along +x (:mod:`lcpfric.fem.contact`);
the shear traction drawn is the one the layer exerts on the half-plane, ``q = −S_T/ℓ``
(ℓ the node's tributary length), positive along the load ``Q``; ``p = P/ℓ``.
"""

from __future__ import annotations

import os

import numpy as np

from ..optional import require
from ..stepping import EventKind
from .layer import COMNINOU_BARBER, PAPER, LayerResult

__all__ = ["event_rows", "comparison_rows", "backend_rows", "markdown_table",
           "traction_figures", "slip_zone_figure", "write_report"]

SEGMENTS = ("loading 0 → A", "unloading A → B", "reloading B → C")
POINTS = ("A", "B", "C")


def _fmt(v, digits: int = 5) -> str:
    if v is None:
        return "none"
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


def event_rows(result: LayerResult) -> list[dict]:
    """One row per status change: the λ at which it happens, the segment, the node."""
    rows, x = [], result.scene.x
    for s in result.path.steps:
        if s.event.kind is EventKind.PRELOAD:
            continue
        for c in s.event.changes:
            rows.append({"λ": float(s.load), "segment": SEGMENTS[s.segment],
                         "event": c.how, "x/a": float(x[c.node])})
    return rows


def comparison_rows(result: LayerResult, threshold: float | None = None) -> list[dict]:
    """This run, the paper and Comninou & Barber (as quoted by the paper) side by side."""
    qty = [("first slip λ (loading)", "first_slip"), ("slip zone x/a at A", "zone_A"),
           ("back slip starts at λ (unloading)", "back_slip"),
           ("back-slip zone x/a at B", "zone_B"), ("slip on reloading to λ₁ (λ)", "reload_slip")]
    rows = [{"quantity": q, "this run": getattr(result, k), "paper": PAPER[k],
             "Comninou & Barber": COMNINOU_BARBER[k] if COMNINOU_BARBER[k] is not None
             else "—"} for q, k in qty]
    if threshold is not None:
        rows.append({"quantity": "reload threshold λ₁", "this run": threshold,
                     "paper": PAPER["reload_threshold"],
                     "Comninou & Barber": COMNINOU_BARBER["reload_threshold"]})
    return rows


def _event_loads(result: LayerResult) -> list[tuple]:
    """``(segment, node, new status, λ)`` of every status change, in order."""
    return [(s.segment, c.node, c.after, s.load) for s in result.path.steps
            if s.event.kind is not EventKind.PRELOAD for c in s.event.changes]


def backend_rows(reference: LayerResult, others: dict) -> list[dict]:
    """Each backend's run against ``reference`` (Lemke's): same event sequence (segment,
    node and new status of every change, in order), the largest |Δλ| of its events, steps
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


# ------------------------------------------------------------------------------ figures
def _ends(result: LayerResult):
    return [[s for s in result.path.steps if s.segment == j][-1] for j in range(3)]


def traction_figures(result: LayerResult, out_dir: str, xlim: float = 4.0) -> list[str]:
    """``pressure.png`` and ``shear.png``: p/P₀ and q/P₀ against x/a at A, B and C."""
    matplotlib = require("matplotlib", "studies", "the scene's figures")

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sc = result.scene
    order = np.argsort(sc.x)
    x = sc.x[order]
    files = []
    for kind in ("pressure", "shear"):
        fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharey=True)
        for ax, st, pt in zip(axes, _ends(result), POINTS, strict=True):
            p = (st.P / sc.measure)[order] / sc.P0
            q = (-st.S_T / sc.measure)[order] / sc.P0
            if kind == "pressure":
                ax.plot(x, p, "o-", ms=3, label="p / P₀")
            else:
                ax.plot(x, q, "o-", ms=3, label="q / P₀")
                ax.plot(x, sc.mu * p, "k--", lw=0.8, label="±μp / P₀")
                ax.plot(x, -sc.mu * p, "k--", lw=0.8)
            ax.set_title(f"{pt}: λ = {st.load:+.4g}")
            ax.set_xlim(-xlim, xlim)
            ax.set_xlabel("x / a")
            ax.grid(alpha=0.3)
        axes[0].set_ylabel("normal pressure p / P₀" if kind == "pressure"
                           else "shear traction on the half-plane q / P₀")
        axes[0].legend(fontsize=8)
        fig.tight_layout()
        fn = os.path.join(out_dir, f"{kind}.png")
        fig.savefig(fn, dpi=120)
        plt.close(fig)
        files.append(fn)
    return files


def slip_zone_figure(result: LayerResult, out_dir: str, ylim: float = 3.0) -> str:
    """``slip_zones.png``: per segment, the slipping nodes (their tributary span in x/a)
    against λ, with the C&B zones at A and B marked."""
    matplotlib = require("matplotlib", "studies", "the scene's figures")

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    sc = result.scene
    order = np.argsort(sc.x)
    xs = sc.x[order]
    mids = np.concatenate([[xs[0]], 0.5 * (xs[1:] + xs[:-1]), [xs[-1]]])
    lo, hi = np.empty_like(xs), np.empty_like(xs)
    lo[order], hi[order] = mids[:-1], mids[1:]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharey=True)
    colours = {"SLIP_PLUS": "tab:red", "SLIP_MINUS": "tab:blue"}
    for j, ax in enumerate(axes):
        a, b = result.path.history.segments[j]
        for s in (s for s in result.path.steps if s.segment == j):
            l0 = s.load - s.increment
            for i, st in enumerate(s.status):
                if st.name in colours:
                    ax.add_patch(Rectangle((min(l0, s.load), lo[i]), abs(s.increment),
                                           hi[i] - lo[i], color=colours[st.name], lw=0))
        ref = {0: COMNINOU_BARBER["zone_A"], 1: COMNINOU_BARBER["zone_B"]}.get(j)
        if ref is not None:
            ax.plot([b, b], ref, "k-", lw=3, label="C&B zone")
            ax.legend(fontsize=8, loc="upper left")
        ax.set_xlim(a, b)  # in the direction of travel
        ax.set_ylim(-ylim, ylim)
        ax.set_title(SEGMENTS[j])
        ax.set_xlabel("λ = Q / (P₀ a)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("x / a (red: slip +x, blue: slip −x)")
    fig.tight_layout()
    fn = os.path.join(out_dir, "slip_zones.png")
    fig.savefig(fn, dpi=120)
    plt.close(fig)
    return fn


def write_report(result: LayerResult, out_dir: str, *, threshold: float | None = None,
                 backends: list[dict] | None = None, timings: dict | None = None) -> str:
    """Write the figures and ``report.md`` into ``out_dir``; returns the report's path."""
    os.makedirs(out_dir, exist_ok=True)
    traction_figures(result, out_dir)
    slip_zone_figure(result, out_dir)
    sc, p = result.scene, result.scene.params
    lines = [
        "# Example 1: a layer on a half-plane under a periodic tangential force", "",
        f"Im & Kwak §4, Example 1. λ₁ = {result.path.history.knots[1]:g}, μ = {p['mu']:g}, "
        f"E = {p['E']:g}, ν = {p['nu']:g}, plane strain; refine = {p['refine']} "
        f"({sc.problem.k} contact nodes, {sc.quads[0]} + {sc.quads[1]} quads), layer "
        f"|x| ≤ {p['half_length']:g}a, half-plane block {p['block']:g}a; backend "
        f"`{result.path.backend}`; steps per segment {result.steps}.", "",
        "## Comparison", "", "The paper's and Comninou & Barber's values are for λ₁ = 2.353.",
        "", markdown_table(comparison_rows(result, threshold)),
        "## Events", "", markdown_table(event_rows(result)),
    ]
    if backends:
        lines += ["## Backends against Lemke", "", markdown_table(backends)]
    if timings:
        lines += ["## Timings (s)", "", markdown_table([timings])]
    lines += ["## Figures", "",
              "Normal pressure at A, B, C (paper Fig. 8): ![pressure](pressure.png)", "",
              "Shear traction at A, B, C with ±μp (paper Fig. 9): ![shear](shear.png)", "",
              "Slip zones through the history: ![slip zones](slip_zones.png)", ""]
    fn = os.path.join(out_dir, "report.md")
    with open(fn, "w", encoding="utf-8") as f:
        f.write("\n".join(lines))
    return fn


# ------------------------------------------------------------------------- command line
def cli(args) -> int:
    """``lcpfric run layer``: run, print the tables, write the report to ``--out``."""
    import time

    from .layer import LAMBDA1, layer, reload_threshold, run

    t0 = time.perf_counter()
    scene = layer(refine=args.refine, lambda1=args.lambda1 or LAMBDA1)
    t1 = time.perf_counter()
    result = run(scene, args.backend)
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
    print("Comparison (the paper's and C&B's values are for λ₁ = 2.353)\n"
          + markdown_table(comparison_rows(result, threshold)))
    if others:
        print("Backends against Lemke\n" + markdown_table(others))
    print("Timings (s)\n" + markdown_table([timings]))
    if args.out:
        fn = write_report(result, args.out, threshold=threshold, backends=others,
                          timings=timings)
        print(f"report: {fn}")
    return 0

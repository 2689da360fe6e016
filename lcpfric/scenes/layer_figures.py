"""The figures of Example 1's report, each with the references that apply to it.

* :func:`traction_figures`: ``pressure.png`` and ``shear.png``, the interface tractions at
  A, B and C (the paper's Figs 8–9) on the run's mesh, with the mesh-converged ones drawn
  over them (so the discretisation error shows) and, on the shear, ``±μp`` and the
  published slip zones where they apply.
* :func:`slip_zone_figure`: ``slip_zones.png``, the slip zones as bands in x over λ, one
  panel per segment, with the published first slip, back-slip onset and slip-zone ends
  where they apply and an explicit "no slip" where there is none.
* :func:`cycle_figure`: ``cycles.png`` (a history of several cycles), the dissipation per
  cycle and the accumulated slip and wear indicator along the interface after each cycle.

Symbols: ``a`` the layer's thickness, ``P₀`` the pressure on its top, ``λ = Q/(P₀a)`` the
tangential load; ``p`` the contact pressure and ``q`` the shear traction the layer exerts on
the half-plane, positive along ``Q`` (+x). Each figure is drawn once, on fixed margins (no
layout engine, whose passes would draw it several times), on an Agg canvas without pyplot.
"""

from __future__ import annotations

import os

import numpy as np

from ..layout import NodeStatus
from ..optional import require
from .layer import (
    COMNINOU_BARBER,
    PAPER,
    POINTS,
    SEGMENTS,
    LayerResult,
    reference,
    slip_zones,
)
from .layer_tractions import Tractions

__all__ = ["traction_figures", "slip_zone_figure", "cycle_figure"]
_ZONE_KEY = {0: "zone_A", 1: "zone_B"}
_SLIP_COLOUR = {NodeStatus.SLIP_PLUS: "tab:red", NodeStatus.SLIP_MINUS: "tab:blue"}


def _figure(ncols: int, size=(12.5, 4.0), sharey: bool = True):
    require("matplotlib", "studies", "the scene's figures")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, ncols, sharey=sharey)
    # fixed margins (in inches, so any width works): no layout engine, one drawing pass
    w, h = size
    fig.subplots_adjust(left=0.75 / w, right=1 - 0.15 / w, top=1 - 0.62 / h,
                        wspace=0.1 if sharey else 0.16)  # the bottom: by _legend
    return fig, axes


def _legend(fig, axes, extra=()) -> None:
    """One legend below the panels with every label drawn (each once)."""
    seen = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(lab, h)
    for h in extra:
        seen.setdefault(h.get_label(), h)
    ncols = min(len(seen), 4)
    fig.legend(list(seen.values()), list(seen), loc="lower center", ncols=ncols, fontsize=8,
               frameon=False)
    rows = -(-len(seen) // ncols)
    fig.subplots_adjust(bottom=(0.62 + 0.2 * rows) / fig.get_figheight())


def _save(fig, out_dir: str, name: str) -> str:
    fn = os.path.join(out_dir, name)
    fig.savefig(fn, dpi=110, pil_kwargs={"compress_level": 1})  # zlib's fastest level
    return fn


def traction_figures(result: LayerResult, out_dir: str, run: Tractions,
                     fine: Tractions | None = None, xlim: float = 4.0) -> list[str]:
    """``pressure.png`` and ``shear.png`` of ``run`` (the tractions of ``result``) with
    ``fine`` (the mesh-converged tractions of the same history, or None) drawn over them."""
    mu, lam1 = result.scene.mu, result.lambda1
    where = np.abs(run.x) <= xlim * 1.05
    files = []
    for kind in ("pressure", "shear"):
        fig, axes = _figure(3, size=(12.5, 4.4))
        for j, ax in enumerate(axes):
            x, p, q = run.x[where], run.p[j][where], run.q[j][where]
            y = p if kind == "pressure" else q
            ax.plot(x, y, "o-", ms=3.5, lw=1, color="tab:blue",
                    label=f"this mesh ({run.nodes} nodes)")
            if fine is not None:
                fw = np.abs(fine.x) <= xlim * 1.05
                ax.plot(fine.x[fw], (fine.p if kind == "pressure" else fine.q)[j][fw], "-",
                        lw=1.1, color="k", label=f"converged ({fine.nodes} nodes)")
            if kind == "pressure":
                ax.axhline(1.0, color="0.5", lw=0.8, ls=":", label="P₀ (at λ = 0)")
            else:
                ax.plot(x, mu * p, "--", lw=0.8, color="tab:blue", label="±μp, this mesh")
                ax.plot(x, -mu * p, "--", lw=0.8, color="tab:blue")
                ax.axhline(0.0, color="0.5", lw=0.6)
                _published_zones(ax, j, lam1)
            ax.set_title(f"{POINTS[j]}: λ = {run.loads[j]:+.4g} (end of {SEGMENTS[j]})",
                         fontsize=10, y=1.0, pad=4)
            ax.set_xlim(-xlim, xlim)
            ax.set_xlabel("x / a")
            ax.grid(alpha=0.3)
        axes[0].set_ylabel("contact pressure p / P₀" if kind == "pressure"
                           else "shear on the half-plane q / P₀ (+ along Q)")
        _legend(fig, axes)
        fig.suptitle(f"Example 1, {'contact pressure' if kind == 'pressure' else 'shear'} "
                     f"along the interface (λ₁ = {lam1:g}, μ = {mu:g}; recovery: "
                     f"{run.recovery})", fontsize=11)
        files.append(_save(fig, out_dir, f"{kind}.png"))
    return files


def _published_zones(ax, j: int, lam1: float) -> None:
    """The published slip zone of point ``j`` (A or B), where it applies to ``lam1``."""
    key = _ZONE_KEY.get(j)
    cb = reference(COMNINOU_BARBER, key, lam1) if key else None
    pa = reference(PAPER, key, lam1) if key else None
    if cb is not None:
        ax.axvspan(*cb, color="0.6", alpha=0.25, lw=0, label="slip zone, C&B (1983)")
    if pa is not None:
        for i, xv in enumerate(pa):
            ax.axvline(xv, color="tab:green", ls="-.", lw=1,
                       label="slip zone, paper" if i == 0 else None)


def _window(result: LayerResult, j: int) -> tuple[float, float, float | None]:
    """The λ range drawn for segment ``j``: from its start, or a margin before its first
    slip when slip starts late in the segment, to its end; and that first slip's λ."""
    a, b = result.path.history.segments[j]
    onset = (result.first_slip, result.back_slip, result.reload_slip)[j]
    lo, hi = min(a, b), max(a, b)
    if onset is None:
        return lo, hi, None
    pad = max(0.6 * abs(b - onset), 0.04 * (hi - lo))
    if b > a:
        return max(lo, onset - pad), hi, onset
    return lo, min(hi, onset + pad), onset


def slip_zone_figure(result: LayerResult, out_dir: str, xlim: float = 3.0) -> str:
    """``slip_zones.png``: per segment, the slip zones of each step (:func:`slip_zones`)
    as bands in x/a over the step's λ interval, with the published values that apply."""
    from matplotlib.patches import Patch

    sc, lam1 = result.scene, result.lambda1
    fig, axes = _figure(3, size=(12.5, 4.4), sharey=False)
    handles = [Patch(color=c, label=f"slip along {'+x' if st is NodeStatus.SLIP_PLUS else '−x'}"
                     " (layer over the half-plane)") for st, c in _SLIP_COLOUR.items()]
    for j, ax in enumerate(axes):
        lo, hi, onset = _window(result, j)
        for s in (s for s in result.path.steps if s.segment == j):
            l0, l1 = sorted((s.load - s.increment, s.load))
            by_x = np.argsort(sc.x)
            for x1, x2 in slip_zones(sc.x, s.status):
                inside = by_x[(sc.x[by_x] >= x1) & (sc.x[by_x] <= x2)]
                colour = _SLIP_COLOUR[s.status[inside[0]]]
                ax.fill_between([x1, x2], l0, l1, color=colour, lw=0, alpha=0.85)
        if onset is None:
            ax.text(0.5, 0.5, f"no slip on {SEGMENTS[j].split()[0]}", transform=ax.transAxes,
                    ha="center", va="center", fontsize=12, color="0.3")
        else:
            below = (lo, onset) if result.path.history.segments[j][1] > onset else (onset, hi)
            ax.text(0.5, 0.04 if below[0] == lo else 0.96,
                    f"no slip for λ from {result.path.history.segments[j][0]:g} to "
                    f"{onset:.4g}", transform=ax.transAxes, ha="center",
                    va="bottom" if below[0] == lo else "top", fontsize=8.5, color="0.3")
        handles += _published_onsets(ax, j, lam1)
        handles += _published_zone_bars(ax, j, lam1, (lo, hi))
        if j == 2:
            cb = reference(COMNINOU_BARBER, "reload_slip", lam1)
            pa = reference(PAPER, "reload_slip", lam1)
            ax.text(0.5, 0.4 if onset is None else 0.15,
                    f"published: {pa} (paper), {cb} (C&B)\n(threshold λ₁ = "
                    f"{PAPER['reload_threshold']:g}, {COMNINOU_BARBER['reload_threshold']:g})",
                    transform=ax.transAxes, ha="center", va="center", fontsize=8,
                    color="0.3")
        ax.set_xlim(-xlim, xlim)
        ax.set_ylim(lo, hi)
        ax.set_title(SEGMENTS[j], fontsize=10, y=1.0, pad=4)
        ax.set_xlabel("x / a")
        ax.grid(alpha=0.3)
    _legend(fig, axes, handles)
    axes[0].set_ylabel("λ = Q / (P₀ a)")
    first = " (its first cycle)" if len(result.path.history.segments) > 3 else ""
    fig.suptitle(f"Example 1: slip zones through the history 0 → {lam1:g} → {-lam1:g} → "
                 f"{lam1:g}{first} ({sc.problem.k} contact nodes)", fontsize=11)
    return _save(fig, out_dir, "slip_zones.png")


def _published_onsets(ax, j: int, lam1: float) -> list:
    """Horizontal lines at the published onset of slip in segment ``j`` where it applies."""
    from matplotlib.lines import Line2D

    key = {0: "first_slip", 1: "back_slip"}.get(j)
    out = []
    for src, name, style in ((COMNINOU_BARBER, "C&B", "--"), (PAPER, "paper", "-.")):
        v = reference(src, key, lam1) if key else None
        if v is not None:
            ax.axhline(v, color="k" if name == "C&B" else "tab:green", ls=style, lw=0.9)
            out.append(Line2D([], [], color="k" if name == "C&B" else "tab:green", ls=style,
                              lw=0.9, label=f"slip starts, {name}: λ = {v:g}"))
    return out


def _published_zone_bars(ax, j: int, lam1: float, window: tuple[float, float]) -> list:
    """The published slip zone at the end of segment ``j`` (A or B) as a bar just inside
    the panel's end (λ = ±λ₁) of the λ ``window`` drawn."""
    from matplotlib.lines import Line2D

    key = _ZONE_KEY.get(j)
    end, inward = (window[1], -1.0) if j == 0 else (window[0], 1.0)
    out = []
    for src, name, colour, at in ((COMNINOU_BARBER, "C&B", "k", 0.03),
                                  (PAPER, "paper", "tab:green", 0.08)):
        z = reference(src, key, lam1) if key else None
        if z is not None:
            y = end + inward * at * (window[1] - window[0])
            ax.plot(z, [y, y], "-", color=colour, lw=3.5, solid_capstyle="butt")
            out.append(Line2D([], [], color=colour, lw=3.5,
                              label=f"slip zone at A and B, {name}"))
    return out


def cycle_figure(result: LayerResult, out_dir: str, xlim: float = 4.0) -> str:
    """``cycles.png``: the dissipation of each cycle against its number, and the
    accumulated slip ``Σ|Δs|`` and the wear indicator ``∫ p |ds|`` along the interface at
    the end of each cycle (slip in units of ``P₀a/E``, dissipation of ``P₀²a²/E``)."""
    sc, path = result.scene, result.path
    E = sc.params["E"]
    unit_s, unit_d = sc.P0 * sc.a / E, (sc.P0 * sc.a) ** 2 / E
    cs = path.cycles()
    en = path.energy
    acc = en.accumulated_slip
    wear = np.cumsum(en.wear_per_area(sc.measure), axis=0)
    order = np.argsort(sc.x)
    where = np.abs(sc.x[order]) <= xlim * 1.05
    x = sc.x[order][where]
    fig, axes = _figure(3, size=(12.5, 4.4), sharey=False)
    fig.subplots_adjust(wspace=0.32)  # each panel has its own y label
    n = np.arange(1, len(cs) + 1)
    d = [c.total / unit_d for c in cs]
    axes[0].plot(n, d, "o-", color="tab:red")
    for i, v in zip(n, d, strict=True):
        axes[0].annotate(f"{v:.3g}", (i, v), textcoords="offset points", xytext=(4, 5),
                         fontsize=7.5)
    axes[0].set_xticks(n)
    axes[0].set_xlabel("cycle")
    axes[0].set_ylabel("dissipation per cycle / (P₀² a² / E)")
    axes[0].set_ylim(0, 1.15 * max(d) if max(d) > 0 else 1.0)  # room for the labels
    axes[0].set_title("dissipation per cycle (cycle 1: from the unloaded state)",
                      fontsize=10, y=1.0, pad=4)
    for c in cs:
        end = c.steps[-1]
        lab = f"end of cycle {c.index + 1}"
        axes[1].plot(x, acc[end][order][where] / unit_s, "-", lw=1.2, label=lab)
        axes[2].plot(x, wear[end][order][where] / (sc.P0 * unit_s), "-", lw=1.2)
    axes[1].set_ylabel("accumulated slip Σ|Δs| / (P₀ a / E)")
    axes[1].set_title("accumulated slip along the interface", fontsize=10, y=1.0, pad=4)
    axes[2].set_ylabel("wear indicator ∫ p |ds| / (P₀² a / E)")
    axes[2].set_title("wear indicator along the interface", fontsize=10, y=1.0, pad=4)
    for ax in axes[1:]:
        ax.set_xlim(-xlim, xlim)
        ax.set_xlabel("x / a")
        ax.set_ylim(bottom=0)
    for ax in axes:
        ax.grid(alpha=0.3)
    st = path.steady_state()
    when = f" from cycle {st.from_cycle + 1}" if st.from_cycle is not None else ""
    fig.suptitle(f"Example 1 under {len(cs)} cycles of λ = ±{result.lambda1:g}: "
                 f"{st.response}{when}", fontsize=11)
    _legend(fig, axes)
    return _save(fig, out_dir, "cycles.png")

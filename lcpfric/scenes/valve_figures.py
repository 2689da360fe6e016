"""The figures of Example 2's report (valve, cotter and retainer).

* :func:`traction_figure`: ``tractions.png``, pressure and shear per region at A, B, C, D
  (like the paper's Figs 13–18), slipping nodes filled, sticking ones open;
* :func:`status_figure`: ``status.png``, every node's contact status through the history;
* :func:`cycle_figure`: ``cycles.png``, dissipation and wear indicator per region and cycle.

Each figure is drawn once, on fixed margins, on an Agg canvas without pyplot.
"""

from __future__ import annotations

import os

import numpy as np

from ..layout import NodeStatus
from ..optional import require
from .valve import REGIONS, ValveResult, coordinate

__all__ = ["traction_figure", "status_figure", "cycle_figure"]

_AXIS = {0: "r", 1: "z"}
_COLOURS = dict(A="tab:gray", B="tab:red", C="tab:blue", D="tab:orange")


def _figure(nrows: int, ncols: int, size):
    require("matplotlib", "studies", "the scene's figures")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    axes = np.atleast_2d(fig.subplots(nrows, ncols, squeeze=False))
    w, h = size
    fig.subplots_adjust(left=0.8 / w, right=1 - 0.2 / w, top=1 - 0.55 / h,
                        bottom=1.05 / h, wspace=0.28, hspace=0.32)
    return fig, axes


def _save(fig, out_dir: str, name: str) -> str:
    fn = os.path.join(out_dir, name)
    fig.savefig(fn, dpi=110, pil_kwargs={"compress_level": 1})
    return fn


def traction_figure(result: ValveResult, out_dir: str, recovery: str = "lumped") -> str:
    """``tractions.png``: per region (columns), the pressure p and the shear q at A, B, C, D
    (filled markers: the node slips in the step ending there; open: it sticks)."""
    pts = [p for p in ("A", "B", "C", "D") if p in result.points]
    fig, ax = _figure(2, 3, (12.5, 6.6))
    tr = {p: result.tractions(p, recovery) for p in pts}
    for j, (geo, name) in enumerate(zip(result.scene.built.model.regions, REGIONS,
                                        strict=True)):
        axis = _AXIS[0 if abs(geo.t[0][0]) > abs(geo.t[0][1]) else 1]
        idx = result.scene.regions[name]
        for p in pts:
            s, pr, q = tr[p][name]
            o = np.argsort(s)
            slip = np.array([result.at(p).status[i] in (NodeStatus.SLIP_PLUS,
                                                         NodeStatus.SLIP_MINUS) for i in idx])
            for row, v in enumerate((pr, q)):
                a = ax[row, j]
                a.plot(s[o], v[o], "-", color=_COLOURS[p], lw=1.2,
                       label=f"{p} (lift {result.at(p).load:g} mm)")
                a.plot(s[slip], v[slip], "o", color=_COLOURS[p], ms=4)
                a.plot(s[~slip], v[~slip], "o", mfc="white", color=_COLOURS[p], ms=4)
        ax[0, j].set_title(f"region {j + 1}: {name}", fontsize=10)
        ax[1, j].axhline(0.0, color="k", lw=0.5)
        ax[1, j].set_xlabel(f"{axis} (mm)")
    ax[0, 0].set_ylabel("contact pressure p (MPa)")
    ax[1, 0].set_ylabel("shear q on the contactor (MPa)\nalong increasing r or z")
    h, lab = ax[0, 0].get_legend_handles_labels()
    from matplotlib.lines import Line2D

    h += [Line2D([], [], marker="o", ls="", color="k", ms=4, label="node slips"),
          Line2D([], [], marker="o", ls="", mfc="white", color="k", ms=4, label="node sticks")]
    fig.legend(h, [x.get_label() for x in h], loc="lower center", ncols=6, fontsize=8,
               frameon=False)
    return _save(fig, out_dir, "tractions.png")


_STATUS = (NodeStatus.OPEN, NodeStatus.STICK, NodeStatus.SLIP_MINUS, NodeStatus.SLIP_PLUS)


def status_figure(result: ValveResult, out_dir: str) -> str:
    """``status.png``: per region, each node's status (colour) through the history
    (vertical: pseudo-time, one unit per segment, the load points marked)."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    fig, ax = _figure(1, 3, (12.5, 5.6))
    steps = result.path.steps[1:]
    t = np.array([result.path.steps[0].time] + [s.time for s in steps])
    code = np.array([[_STATUS.index(st) for st in s.status] for s in steps])
    cmap = ListedColormap(["white", "0.8", "tab:blue", "tab:red"])
    for j, (geo, name) in enumerate(zip(result.scene.built.model.regions, REGIONS,
                                        strict=True)):
        s, sign = coordinate(geo)
        o = np.argsort(s)
        edges = np.r_[s[o][0], 0.5 * (s[o][1:] + s[o][:-1]), s[o][-1]]
        c = code[:, result.scene.regions[name][o]]
        if sign < 0:  # colour by direction along the face: red toward increasing s
            c = np.where(c >= 2, 5 - c, c)
        ax[0, j].pcolormesh(edges, t, c, cmap=cmap, vmin=-0.5, vmax=3.5)
        for p, i in result.points.items():
            ax[0, j].axhline(result.path.steps[i].time, color="k", lw=0.6)
            ax[0, j].text(edges[-1], result.path.steps[i].time, f" {p}", va="center",
                          fontsize=8)
        ax[0, j].set_title(f"region {j + 1}: {name}", fontsize=10)
        axis = _AXIS[0 if abs(geo.t[0][0]) > abs(geo.t[0][1]) else 1]
        ax[0, j].set_xlabel(f"{axis} (mm)")
        ax[0, j].set_ylim(t[-1], t[0])
    ax[0, 0].set_ylabel("pseudo-time (one unit per segment)")
    fig.legend(handles=[Patch(fc="white", ec="k", label="open"),
                        Patch(fc="0.8", label="stick"),
                        Patch(fc="tab:red", label="contactor slides toward increasing r or z"),
                        Patch(fc="tab:blue", label="toward decreasing r or z")],
               loc="lower center", ncols=4, fontsize=8, frameon=False)
    return _save(fig, out_dir, "status.png")


def cycle_figure(result: ValveResult, out_dir: str) -> str:
    """``cycles.png``: dissipation and wear indicator per region and cycle."""
    from .valve_report import cycle_rows

    rows = cycle_rows(result)
    fig, ax = _figure(1, 2, (12.5, 4.2))
    n = [r["cycle"] for r in rows]
    for name, mk in zip(REGIONS, "osD", strict=True):
        for a, what in zip(ax[0], ("dissipation", "wear"), strict=True):
            a.semilogy(n, [max(r[f"{what} {name}"], 1e-300) for r in rows], mk + "-",
                       label=name)
    ax[0, 0].set_ylabel("dissipation per cycle (N·mm)")
    ax[0, 1].set_ylabel("wear indicator ∫ P |ds| per cycle (N·mm)")
    for a in ax[0]:
        a.set_xlabel("cycle (1: installation and A → B → C; 2: C → D → E; …)")
        a.set_xticks(n)
    h, lab = ax[0, 0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncols=3, fontsize=8, frameon=False)
    return _save(fig, out_dir, "cycles.png")

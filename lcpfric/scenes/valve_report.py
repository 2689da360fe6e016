"""Tables and the markdown report of Example 2 (valve, cotter and retainer).

* :func:`event_rows`: every status change (lift, segment, region, node, change);
* :func:`increment_rows`: increments per segment beside the paper's;
* :func:`cycle_rows`: dissipation and wear indicator per region and cycle, the largest net
  slip and how much the end state still changes from one cycle to the next;
* :func:`write_report`: ``report.md`` with ``tractions.png`` (pressure and shear per region
  at A, B, C, D, like the paper's Figs 13–18), ``status.png`` (each region's contact status
  through the history) and ``cycles.png`` (:mod:`lcpfric.scenes.valve_figures`);
* :func:`cli`: ``lcpfric run valve``.

Units: mm, N, MPa; dissipation and wear indicator in N·mm (mJ). ``slip+`` and ``slip−``
are along each pair's tangent (:mod:`lcpfric.fem.contact`); :func:`directions` says, per
region, which way along the face that is.
"""

from __future__ import annotations

import os

import numpy as np

from .report import backend_rows, markdown_table
from .valve import GEOMETRY, PAPER, POINTS, REGIONS, ValveResult, coordinate
from .valve_paper import SELF_LOCKING, check_lines, observations, self_locking

__all__ = ["event_rows", "increment_rows", "cycle_rows", "directions", "write_report", "cli"]

_AXIS = {0: "r", 1: "z"}
_WHO = {REGIONS[0]: ("the cotter", "the valve"), REGIONS[1]: ("the cotter", "the valve"),
        REGIONS[2]: ("the retainer", "the cotter")}  # contactor, target


def segment_name(j: int) -> str:
    """``"loading A → B"``, ``"unloading B → C"``, ``"reloading C → D"``, …"""
    names = POINTS + tuple(f"P{i}" for i in range(len(POINTS), j + 2))
    what = "loading" if j == 0 else "unloading" if j % 2 else "reloading"
    return f"{what} {names[j]} → {names[j + 1]}"


def _region_of(result: ValveResult) -> tuple[list[str], np.ndarray]:
    names, coord = [""] * result.scene.problem.k, np.zeros(result.scene.problem.k)
    for geo, (name, idx) in zip(result.scene.built.model.regions,
                                result.scene.regions.items(), strict=True):
        s, _ = coordinate(geo)
        coord[idx] = s
        for i in idx:
            names[i] = name
    return names, coord


def directions(result: ValveResult) -> dict[str, str]:
    """Per region, what ``slip+`` means: which body slides which way along the face."""
    out = {}
    for geo, name in zip(result.scene.built.model.regions, REGIONS, strict=True):
        s, sign = coordinate(geo)
        ax = 0 if abs(geo.t[0][0]) > abs(geo.t[0][1]) else 1
        who, on = _WHO[name]
        out[name] = (f"{who} slides toward {'increasing' if sign > 0 else 'decreasing'} "
                     f"{_AXIS[ax]} relative to {on}")
    return out


def event_rows(result: ValveResult) -> list[dict]:
    """One row per status change along the history."""
    names, coord = _region_of(result)
    rows = []
    for s in result.path.steps[1:]:
        for c in s.event.changes:
            rows.append({"lift (mm)": float(s.load), "segment": segment_name(s.segment),
                         "region": names[c.node], "at (mm)": float(coord[c.node]),
                         "change": c.how})
    return rows


def increment_rows(result: ValveResult) -> list[dict]:
    """The increments per segment, beside the paper's (loading, unloading, reloading)."""
    return [{"segment": segment_name(j), "increments": n,
             "paper": PAPER["increments"][j] if j < 3 else "—"}
            for j, n in enumerate(result.increments)]


def cycle_rows(result: ValveResult) -> list[dict]:
    """Per cycle (B → C → D is the second): steps, dissipation and wear indicator per
    region, the largest net slip and the change of the end state from the cycle before
    (forces over the path's largest force)."""
    path, regions = result.path, result.scene.regions
    cyc = path.cycles()
    big = max(float(np.abs(s.P).max()) for s in path.steps)
    rows, prev = [], None
    for c in cyc:
        end = path.steps[c.steps[-1]]
        row = {"cycle": c.index + 1, "steps": len(c.steps)}
        row |= {f"dissipation {n}": v for n, v in c.by_region(regions).items()}
        row |= {f"wear {n}": v for n, v in c.by_region(regions, "wear").items()}
        row["largest net slip (µm)"] = 1e3 * float(np.abs(c.net_slip).max())
        row["end-state change"] = ("—" if prev is None else
                                   float(np.abs(end.P - prev.P).max() / big))
        rows.append(row)
        prev = end
    return rows


# ------------------------------------------------------------------------------- report
def model_rows(result: ValveResult) -> list[dict]:
    """The model's dimensions, loads and mesh (representative, not the paper's drawing)."""
    g, sc = GEOMETRY, result.scene
    sp = sc.params["springs"]
    nodes = [len(sc.regions[n]) for n in REGIONS]
    return [
        {"item": "valve stem", "value": f"Ø {2 * g['stem_radius']:g} mm, groove z = "
         f"{g['groove'][0]:g} … {g['groove'][1]:g} mm, bottom Ø {2 * g['groove_radius']:g} mm; "
         f"modelled z = {g['stem'][0]:g} … {g['stem'][1]:g} mm, point a (r = 0, z = "
         f"{g['stem'][0]:g}) fixed axially"},
        {"item": "cotter", "value": f"z = {g['cotter'][0]:g} … {g['cotter'][1]:g} mm, bore "
         f"Ø {2 * g['stem_radius']:g} mm below the bead (relieved by {g['relief']:g} mm above "
         f"it), bead z = {g['bead'][0]:g} … {g['bead'][1]:g} mm to Ø {2 * g['bead_radius']:g} "
         f"mm, cone half-angle {g['cone_angle']:g}° from Ø {2 * g['cone_radius']:g} mm; rigid "
         "axial motion"},
        {"item": "retainer", "value": f"cone z = {g['retainer'][0]:g} … {g['retainer'][1]:g} "
         f"mm, hub Ø {2 * g['hub_radius']:g} mm, flange z = {g['flange'][0]:g} … "
         f"{g['flange'][1]:g} mm to Ø {2 * g['flange_radius']:g} mm; springs at r = "
         f"{g['d']:g} (d) and {g['e']:g} mm (e); rigid axial motion"},
        {"item": "springs", "value": ", ".join(
            f"{k} {v['preload']:g} N + {v['rate']:g} N/mm × lift" for k, v in sp.items())
         + f"; full lift {sc.params['lift']:g} mm"},
        {"item": "material, friction", "value": f"E = {sc.params['E'] / 1e3:g} GPa, ν = "
         f"{sc.params['nu']:g}, μ = {sc.params['mu']:g} on every region (the paper's)"},
        {"item": "mesh (refine " + str(sc.params["refine"]) + ")", "value":
         f"quadrilaterals valve {sc.quads['valve']}, cotter {sc.quads['cotter']}, retainer "
         f"{sc.quads['retainer']} (paper {', '.join(map(str, PAPER['quads']))}); contact "
         f"nodes {', '.join(map(str, nodes))} (paper {', '.join(map(str, PAPER['nodes']))})"},
    ]


def _paper_rows(result: ValveResult) -> list[dict]:
    return [{"paper": o.statement, "this run": o.ours, "verdict": o.verdict,
             "why it differs": o.why or "—"} for o in observations(result)]


def periodic_lines(result: ValveResult) -> list[str]:
    """The report's section on the cycles and the steady response."""
    st = result.path.steady_state()
    when = (f" from cycle {st.from_cycle + 1} on" if st.from_cycle is not None else "")
    return ["## Periodic response", "",
            f"{st.cycles} cycles (cycle 1: A → B → C, then C → D → E, …). Steady response "
            f"(the library's test: the end state repeats to 1e-8 of the largest force and "
            f"displacement): **{st.response}**{when}. The end-state change is the largest "
            "change of a contact force from one cycle's end to the next, over the path's "
            "largest force: where it shrinks steadily the response is settling (each cycle "
            "leaves a smaller net slip), not yet repeating. Dissipation ∫|S_T| |ds| and the "
            "wear indicator ∫P |ds| per region and cycle are in N·mm, exact per step; "
            f"`--cycles N` or `--cycles steady` (at most {STEADY_CYCLES} cycles) follows the "
            "trend further.", "",
            markdown_table(cycle_rows(result))]


def write_report(result: ValveResult, out_dir: str, *, backends: list[dict] | None = None,
                 timings: dict | None = None, recovery: str = "lumped") -> str:
    """Write the figures and ``report.md`` into ``out_dir``; returns the report's path."""
    from .valve_figures import cycle_figure, status_figure, traction_figure

    os.makedirs(out_dir, exist_ok=True)
    traction_figure(result, out_dir, recovery)
    status_figure(result, out_dir)
    several = len(result.path.cycles()) > 1
    if several:
        cycle_figure(result, out_dir)
    dirs = directions(result)
    lines = [
        "# Example 2: valve, cotter and retainer under periodic spring forces", "",
        "Three axisymmetric bodies: the valve stem, the split conical cotter in its groove "
        "(modelled as a full ring, as in the paper) and the spring retainer on the cotter's "
        "cone; the two valve springs push the retainer toward the stem's tip at radii d and "
        "e. Coordinates (r, z), z along the stem toward its tip; mm, N, MPa. The load "
        "parameter is the valve's **lift s** (mm): closed (A), full lift (B), closed (C), "
        "full lift (D), …; the spring forces are affine in s and not proportional to each "
        "other. **p**: contact pressure, **q**: shear traction on the contactor (the cotter "
        "in regions 1 and 2, the retainer in region 3) along increasing r (region 1) or z "
        "(regions 2, 3); tractions are nodal forces over ring areas "
        f"({recovery} recovery). Backend `{result.path.backend}`.", "",
        "**The geometry is representative, not the paper's**: the paper's drawing (Fig. 11) "
        "and spring forces (Fig. 12) are not in its text, so the dimensions are typical of "
        "a small motorcycle engine's valve train, chosen by us (`lcpfric.scenes.valve`). "
        "The comparison with the paper is therefore qualitative, statement by statement.",
        "", "## Model", "", markdown_table(model_rows(result)),
        "Meshes match node to node on every contact face: all three bodies are cut from one "
        "grid of column lines (the cone is a slanted line) and rows, so shared faces have "
        "the same nodes. The grid carries each face's spacing through its body, hence more "
        "quadrilaterals in the valve than the paper's.", "",
        "## The paper's statements, checked", "",
        "Back slip: slip opposite to the region's slip at full lift B. "
        + "; ".join(f"slip+ in {n}: {d}" for n, d in dirs.items()) + ".", "",
        markdown_table(_paper_rows(result)),
        "## Increments", "",
        "The stepper ends every increment at the next status change of any node (or at a "
        "segment's end), so the count per segment is the number of status changes on it.",
        "", markdown_table(increment_rows(result))] + check_lines(result)
    if several:
        lines += periodic_lines(result)
    lines += ["## Events", "", markdown_table(event_rows(result))]
    if backends:
        lines += ["## Backends against Lemke", "", markdown_table(backends)]
    if self_locking(result.scene):
        lines += ["## Backends", "", SELF_LOCKING + " `studies/valve_convergence.py` runs "
                  "every installed backend at μ = 0.3 and 0.1.", ""]
    if timings:
        lines += ["## Timings (s)", "", markdown_table([timings])]
    lines += ["## Figures", "",
              "Pressure and shear per region at A, B, C and D (the paper's Figs 13–18); "
              "filled markers: the node slips in the step ending there, open: it sticks (or "
              "is open, p = 0): ![tractions](tractions.png)", "",
              "Contact status of every node through the history (rows: steps, in "
              "pseudo-time; the horizontal lines are the load points): "
              "![status](status.png)", ""]
    if several:
        lines += ["Dissipation and wear indicator per region and cycle: "
                  "![cycles](cycles.png)", ""]
    fn = os.path.join(out_dir, "report.md")
    with open(fn, "w", encoding="utf-8") as f:
        f.write("\n".join(lines))
    return fn


# ------------------------------------------------------------------------- command line
#: ``--cycles steady``: at most this many lift cycles (``follow(..., until="steady")``).
STEADY_CYCLES = 20
_LAYER_ONLY = (("lambda1", None), ("converged", None), ("find_reload_threshold", False))


def cli(args) -> int:
    """``lcpfric run valve``: run, print the comparison and increments, write the report."""
    import time

    from ..errors import InputError, SolveFailed
    from .valve import run, valve_cotter

    for opt, default in _LAYER_ONLY:
        if getattr(args, opt, default) not in (default,):
            raise InputError(f"--{opt.replace('_', '-')}: not an option of scene valve "
                             "(its history is the lift, closed → full lift, repeated)")
    cycles = getattr(args, "cycles", None) or "2"
    steady = dict(until="steady", max_cycles=STEADY_CYCLES) if cycles == "steady" else {}
    t0 = time.perf_counter()
    scene = valve_cotter(refine=args.refine, cycles=1 if steady else int(cycles))
    t1 = time.perf_counter()
    try:
        result = run(scene, args.backend, **steady)
    except SolveFailed as exc:
        if args.backend != "lemke" and self_locking(scene):
            raise SolveFailed(f"{exc}\n{SELF_LOCKING}", exc.solution, exc.path) from exc
        raise
    t2 = time.perf_counter()
    others = None
    if args.backend != "lemke":
        ref = run(scene, "lemke", **steady)
        others = backend_rows(ref, {args.backend: result})
    timings = {"FE assembly + condensation": t1 - t0, "history": t2 - t1,
               "solve (backend)": result.time}
    print(f"Example 2: {scene.problem.k} contact nodes "
          f"({', '.join(f'{n} {len(i)}' for n, i in scene.regions.items())}), quadrilaterals "
          f"{scene.quads}, backend {args.backend}, {len(result.path.cycles())} lift cycles")
    print("\nThe paper's statements\n" + markdown_table(
        [{k: r[k] for k in ("paper", "this run", "verdict")} for r in _paper_rows(result)]))
    print("Increments\n" + markdown_table(increment_rows(result)))
    if len(result.path.cycles()) > 1:
        print("Cycles\n" + markdown_table(cycle_rows(result)))
    if others:
        print("Backends against Lemke\n" + markdown_table(others))
    if args.out:
        t3 = time.perf_counter()
        fn = write_report(result, args.out, backends=others, timings=timings,
                          recovery=getattr(args, "recovery", "lumped"))
        timings["report + figures"] = time.perf_counter() - t3
        print(f"report: {fn}")
    print("Timings (s)\n" + markdown_table([timings]))
    return 0

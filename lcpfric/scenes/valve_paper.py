"""The paper's statements on Example 2, each checked on a followed history, and the checks
of a run from first principles (:func:`check_lines`: the axial balance of the cotter and
the retainer, the wedge at full lift; :func:`self_locking`).

:func:`observations` returns one :class:`Observation` per statement of the paper (§4,
Example 2): what the paper says, what this run shows (computed from its steps), and a
verdict, ``"holds"``, ``"in part"`` or ``"differs"``. Where a statement does not hold,
``why`` says what in this run differs and, where we know it, the reason; the paper's
geometry is not in its text, so ours (:mod:`lcpfric.scenes.valve`) is representative.

Definitions used below. A node *slips* in a step when its status is ``slip+`` or
``slip−``; a region's *loading direction* is the sign in which most of its slipping nodes
slip at B (the end of the first loading); a node *back-slips* when it slips the other way.
"The state at a point" is the step that ends there; pressures ``p`` and shears ``q`` are
the lumped tractions (:meth:`ValveResult.tractions`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..layout import NodeStatus
from .valve import GEOMETRY, PAPER, REGIONS, ValveResult

__all__ = ["Observation", "observations", "slip_signs", "VERDICTS", "check_lines",
           "self_locking", "SELF_LOCKING"]

VERDICTS = ("holds", "in part", "differs")
_SIGN = {NodeStatus.SLIP_PLUS: 1, NodeStatus.SLIP_MINUS: -1}


@dataclass(frozen=True)
class Observation:
    """One statement of the paper, checked: ``key``, the paper's ``statement``, what this run
    shows (``ours``), the ``verdict`` (:data:`VERDICTS`) and, unless it holds, ``why``."""

    key: str
    statement: str
    ours: str
    verdict: str
    why: str = ""


def slip_signs(result: ValveResult, segment: int) -> np.ndarray:
    """``(steps, nodes)``: per step of ``segment``, each node's slip sign (+1, −1, 0: no slip;
    open and stick are 0)."""
    return np.array([[_SIGN.get(st, 0) for st in s.status] for s in result.path.steps
                     if s.segment == segment], dtype=int).reshape(-1, result.scene.problem.k)


def _loading_direction(result: ValveResult, idx) -> int:
    b = np.array([_SIGN.get(result.at("B").status[i], 0) for i in idx])
    return int(np.sign(b.sum())) or 1


def _closed(step, idx) -> np.ndarray:
    return np.array([step.status[i] is not NodeStatus.OPEN for i in idx])


def _at(s, mask) -> str:
    return ", ".join(f"{v:.3g}" for v in np.sort(s[mask])) + " mm" if mask.any() else "none"


def observations(result: ValveResult) -> list[Observation]:
    """Every statement of the paper on Example 2, checked on ``result`` (module docstring)."""
    sc = result.scene
    r1, r2, r3 = (sc.regions[n] for n in REGIONS)
    tr = {p: result.tractions(p) for p in ("A", "B", "C", "D") if p in result.points}
    out = []

    # 1. region 1 slips at every node on first loading
    load = slip_signs(result, 0)
    every = np.all(load[:, r1] != 0, axis=0)
    out.append(Observation(
        "region 1 slips on loading", "On the first loading (A → B) every node of region 1 "
        "slips.", f"{int(every.sum())} of {r1.size} nodes slip throughout A → B",
        "holds" if every.all() else ("in part" if every.any() else "differs"),
        "" if every.all() else "some nodes of region 1 stick on loading"))

    # 2. region 1 carries the highest pressure
    peak = {n: float(tr["B"][n][1].max()) for n in REGIONS}
    mean = {n: float(result.at("B").P[sc.regions[n]].sum() / sc.measure[sc.regions[n]].sum())
            for n in REGIONS}
    top, top_mean = max(peak, key=peak.get), max(mean, key=mean.get)
    out.append(Observation(
        "region 1 pressure highest", "The contact pressure is highest in region 1.",
        "peak p at B: " + ", ".join(f"{n} {v:.4g} MPa" for n, v in peak.items())
        + "; mean over the region: " + ", ".join(f"{v:.3g}" for v in mean.values()) + " MPa",
        "holds" if top == top_mean == REGIONS[0] else "differs",
        "" if top == top_mean == REGIONS[0] else f"the highest is in {top}"))

    # 3. region 2 back-slips at every node on unloading
    unl = slip_signs(result, 1)
    unl_steps = [s for s in result.path.steps if s.segment == 1]
    d2 = _loading_direction(result, r2)
    back2 = np.any(unl[:, r2] == -d2, axis=0)
    ever_closed2 = np.any([_closed(s, r2) for s in unl_steps], axis=0)
    s2 = tr["B"][REGIONS[1]][0]
    v = "holds" if back2.all() else ("in part" if back2[ever_closed2].all() else "differs")
    out.append(Observation(
        "region 2 back-slips on unloading", "On unloading (B → C) every node of region 2 "
        "back-slips.", f"{int(back2.sum())} of {r2.size} nodes back-slip; "
        f"{int((~ever_closed2).sum())} never close (at z = {_at(s2, ~ever_closed2)})",
        v, "" if v == "holds" else
        "every node of region 2 that is closed at some time of the unloading back-slips, "
        "but the bore is not closed all along its length: at full lift it touches the stem "
        "only over part of it and closes further as the springs relax, but not next to "
        "the groove nor at its lower end; our bore (one groove, relieved above the bead) "
        "is not the paper's"))

    # 4. region 3 back-slips in its middle, ends stick
    d3 = _loading_direction(result, r3)
    last = unl[-1, r3]
    s3 = tr["C"][REGIONS[2]][0]
    order = np.argsort(s3)
    st = last[order]
    stick = np.array([result.at("C").status[i] is NodeStatus.STICK for i in r3])[order]
    lo = int(np.argmax(~stick)) if not stick.all() else st.size  # stick run at each end
    hi = int(np.argmax(~stick[::-1])) if not stick.all() else st.size
    middle = st[lo:st.size - hi]
    back_mid = bool(np.any(middle == -d3))
    v = ("holds" if lo > 0 and hi > 0 and back_mid and np.all(middle[middle != 0] == -d3)
         else "in part" if back_mid and (lo > 0 or hi > 0) else "differs")
    fwd = s3[order][np.r_[np.zeros(lo, bool), middle == d3, np.zeros(hi, bool)]]
    ours = (f"at C: stick at the lower end (z ≤ {s3[order][lo - 1]:.3g} mm, {lo} nodes)"
            if lo else "at C: no stick at the lower end")
    ours += (f"; back slip in the middle, {int(np.sum(middle == -d3))} nodes; forward slip "
             f"{fwd.size} nodes; stick at the upper end {hi} nodes")
    out.append(Observation(
        "region 3 back-slips in its middle", "On unloading, region 3 back-slips in its "
        "middle and sticks near both ends.", ours, v, "" if v == "holds" else
        f"the lower end sticks and the middle back-slips, but near the upper end the cone "
        f"slips the loading way (z {fwd.min():.3g} … {fwd.max():.3g} mm at C): that part is "
        "open at full lift and closes during the unloading, slipping as it closes"
        if fwd.size else "see the status figure"))

    # 5. region 1 does not slip on unloading
    def force(point, idx):  # a region's normal resultant (N)
        return float(result.at(point).P[idx].sum())

    d1 = _loading_direction(result, r1)
    n1 = np.sum(unl[:, r1] != 0, axis=1)  # slipping nodes of region 1 per step
    first = next((s.load - s.increment for s, x in zip(unl_steps, n1, strict=True) if x), None)
    most = next((s.load - s.increment for s, x in zip(unl_steps, n1, strict=True)
                 if x == n1.max()), None)
    out.append(Observation(
        "region 1 sticks on unloading", "On unloading no node of region 1 slips.",
        "none slips" if first is None else
        f"{int(np.any(unl[:, r1] != 0, axis=0).sum())} of {r1.size} nodes slip "
        f"({'back' if np.any(unl[:, r1] == -d1) else 'the loading way'}): the first from a "
        f"lift of {first:.3g} mm, {n1.max()} at once below {most:.3g} mm",
        "holds" if first is None else "differs", "" if first is None else
        f"on unloading the cone's normal force hardly falls ({force('B', r3):.4g} N at B, "
        f"{force('C', r3):.4g} N at C), so its radial squeeze on the cotter stays, while the "
        f"axial force on the bead, and with it the friction the flank can carry, falls "
        f"({force('B', r1):.4g} → {force('C', r1):.4g} N): the bead slides inward "
        f"(region 1) and the bore closes onto the stem (region 2: {force('B', r2):.3g} → "
        f"{force('C', r2):.3g} N); the paper, with a geometry not in its text, reports no "
        "slip in region 1"))

    # 6. pressure and shear at C exceed B and D in region 2 and at region 3's ends
    def exceeds(name, sel):
        s, pC, qC = tr["C"][name]
        pB, qB = tr["B"][name][1:]
        pD, qD = tr["D"][name][1:] if "D" in tr else (pB, qB)
        ok = (pC > np.maximum(pB, pD)) & (np.abs(qC) > np.maximum(np.abs(qB), np.abs(qD)))
        return ok[sel], (pC > 0)[sel]

    ok2, c2 = exceeds(REGIONS[1], slice(None))
    ends = np.zeros(r3.size, bool)
    ends[order[:lo]] = ends[order[st.size - hi:]] = True
    ok3, _ = exceeds(REGIONS[2], ends)
    v = ("holds" if ok2[c2].all() and ok3.all() and c2.all() else
         "in part" if ok2[c2].all() or ok3.any() else "differs")
    out.append(Observation(
        "C above B and D", "At C, the least load, pressure and shear exceed those at B and D "
        "at every node of region 2 and at the end zones of region 3.",
        f"region 2: {int(ok2.sum())} of {int(c2.sum())} nodes closed at C exceed both; "
        f"region 3's end zones: {int(ok3.sum())} of {int(ends.sum())}", v,
        "" if v == "holds" else
        "in region 2 it holds at every node that is closed at C (the paper attributes the "
        "rise to friction); region 3's sticking end carries less at C than at full lift, "
        "and the rise at C is instead in the cone's middle, open at B and closed at C"))

    # 7. A and C differ at the same load
    fa = {n: result.at("A").P[sc.regions[n]].sum() for n in REGIONS}
    fc = {n: result.at("C").P[sc.regions[n]].sum() for n in REGIONS}
    ratio = {n: fc[n] / fa[n] for n in REGIONS}
    differ = max(abs(v - 1) for v in ratio.values()) > 0.1
    out.append(Observation(
        "A and C differ", "At A and C the load is the same, but the tractions differ much.",
        "normal force at C over that at A: " + ", ".join(f"{n} {v:.3g}"
                                                         for n, v in ratio.items()),
        "holds" if differ else "differs", "" if differ else "A and C are within 10 %"))

    # 8. B and D nearly equal, the status repeats after B
    if "D" in tr:
        dps = {n: float(np.abs(tr["D"][n][1] - tr["B"][n][1]).max() / tr["B"][n][1].max())
               for n in REGIONS}
        dp = max(dps.values())
        same = sum(a is b for a, b in zip(result.at("B").status, result.at("D").status,
                                          strict=True))
        near = dp < 0.05
        out.append(Observation(
            "B and D nearly equal", "The tractions at B and at D (full lift again) are nearly "
            "equal: the contact status repeats after B.",
            "largest pressure change from B to D, in % of the region's peak at B: "
            + ", ".join(f"{n} {100 * v:.2g}" for n, v in dps.items()) + "; "
            f"{same} of {sc.problem.k} nodes have the same status", "holds" if near and
            same == sc.problem.k else "in part" if near or same > sc.problem.k // 2
            else "differs",
            "" if near and same == sc.problem.k else
            "where the pressure is high (regions 1 and 3) B and D are nearly equal; region 2 "
            "carries little and changes more; the statuses are not all the same, and the "
            "cycles do not repeat exactly: each leaves a small net slip that shrinks from "
            "cycle to cycle (the periodic response)"))

    # 9. increments
    inc = result.increments[:3]
    out.append(Observation(
        "increments", "6 increments on loading, 15 on unloading and 24 on reloading.",
        f"{', '.join(map(str, inc))}", "holds" if inc == PAPER["increments"] else "differs",
        "" if inc == PAPER["increments"] else
        "every increment ends at the next status change of any node, so the count is the "
        "number of changes on each segment, which depends on the geometry; on loading "
        "there is none: the installed forces already set every status that loading keeps "
        "(the forces grow almost in proportion), while the paper's history and geometry "
        "are not in its text"))
    return out


#: Why the QP backends cannot follow the paper's case (tests/test_scene_valve.py measures it).
SELF_LOCKING = (
    "The cone is self-locking here (μ > tan α). The QP backends solve each increment by a "
    "fixed point on the normal forces, each QP with the friction bound μP of the last "
    "iterate; on a wedge the retainer's axial balance N sin α + (bound) cos α = F makes the "
    "next normal force depend on the last one with slope −μ cos α / sin α, larger than 1 in "
    "magnitude exactly when μ > tan α, so that iteration cannot settle and the backend says "
    "it failed. Lemke solves the LCP itself and is not affected; below self-locking "
    "(μ = 0.1) the QP backends converge.")


def self_locking(scene) -> bool:
    """Whether the scene's cone is self-locking, μ > tan α."""
    return scene.params["mu"] > math.tan(math.radians(GEOMETRY["cone_angle"]))


def check_lines(result: ValveResult) -> list[str]:
    """The report's checks from first principles: the axial balance of the cotter and the
    retainer at every step, summed from the pair forces (ring totals), and the wedge at B."""
    sc = result.scene
    geo = dict(zip(REGIONS, sc.built.model.regions, strict=True))

    def fz(step, name):  # axial force on the region's contactor
        idx, g = sc.regions[name], geo[name]
        return float(np.sum(-step.P[idx] * g.n[:, 1] + step.S_T[idx] * g.t[:, 1]))

    worst = {"retainer": 0.0, "cotter": 0.0}
    for st in result.path.steps:
        F = sum(sc.springs(st.load).values())
        worst["retainer"] = max(worst["retainer"], abs(fz(st, REGIONS[2]) + F) / F)
        worst["cotter"] = max(worst["cotter"], abs(fz(st, REGIONS[0]) + fz(st, REGIONS[1])
                                                    - fz(st, REGIONS[2])) / F)
    B = result.at("B")
    al, mu = math.radians(GEOMETRY["cone_angle"]), sc.params["mu"]
    cone = [B.status[i] for i in sc.regions[REGIONS[2]] if B.status[i] is not NodeStatus.OPEN]
    N = float(B.P[sc.regions[REGIONS[2]]].sum())
    F = sum(sc.springs(B.load).values())
    wedge = N * (math.sin(al) + mu * math.cos(al))
    lines = [f"Axial balance at every step, summed from the pair forces (−P n + S_T t on the "
             f"contactor, the opposite on the target) and the spring forces: the largest "
             f"imbalance is {worst['retainer']:.1e} of the spring force on the retainer and "
             f"{worst['cotter']:.1e} on the cotter."]
    if len(set(cone)) == 1 and cone[0] is not NodeStatus.STICK:
        lines.append(f"At B every closed node of the cone slips the same way, so the "
                     f"retainer is a wedge: N (sin α + μ cos α) = {wedge:.6g} N against the "
                     f"spring force {F:.6g} N (N = {N:.6g} N, the cone's normal force).")
    lines.append("Mesh convergence and every backend: "
                 "`studies/results/valve_convergence.md`; every backend's events against "
                 "Lemke's on this and the other histories: "
                 "`studies/results/history_agreement.md`.")
    return ["## Checks", "", " ".join(lines), ""]

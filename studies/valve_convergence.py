"""Mesh convergence of Example 2 (valve, cotter and retainer), and every backend on it.

For refinements 1, 2, 4 (47, 91, 179 contact nodes: 10, 14, 23 in the three regions at
refine 1; every row and column interval of the grid split in ``refine``, so the meshes are
nested on the faces), with Lemke over two lift cycles (A closed → B full lift → C closed →
D full lift → E closed), it records per region: the contact nodes (and the quadrilaterals
per body), the normal resultant ΣP, the mean pressure ΣP/Σ(ring area), the peak pressure and
where it is, and the pressure at both ends of the face, at B and at C (and ΣP at A); the lift
at which the region first slips on unloading (B → C) and on reloading (C → D); the
dissipation and the wear indicator of cycles 1 and 2; the increments per segment; build and
history times. Slip already starts at the installation (the first solve, lift 0) on every
mesh, so the first-slip load on loading is 0 and is not tabulated; an onset is the start
``load − increment`` of the segment's first step in which a node of the region slips.

Second part: every installed backend on the default mesh, one cycle, at μ = 0.3 (the
paper's) and μ = 0.1, against Lemke's event sequence (:func:`lcpfric.scenes.report.
backend_rows`), and one QP backend at μ = 0.3 with the fixed point under-relaxed (ω = 0.7
and 0.5), a check of the report's explanation of why the QP backends fail at μ = 0.3 (the
self-locking cone: μ > tan 7°).

Run: ``lcpfric study valve_convergence [--executor processes]`` (25 cases with the ten
backends installed here; 46 and 58 s wall serially in two runs, measured with ``time`` on a
2-core machine), or ``python studies/valve_convergence.py [--quick]`` (refine ≤ 2). The
study engine (:mod:`lcpfric.study`) journals each case as it finishes, so an interrupted run
resumes and a case that raises is recorded; it writes
``studies/results/valve_convergence.{jsonl,csv,md}``.
The backend cases stop a backend after ``BACKEND_SECONDS`` (an alarm signal: serial and
processes executors) and record any failure as the row's reason.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import time
import warnings

import numpy as np

import lcpfric
from lcpfric.layout import NodeStatus
from lcpfric.scenes.report import backend_rows
from lcpfric.scenes.valve import GEOMETRY, REGIONS, coordinate, run, valve_cotter
from lcpfric.study import Study, run_study
from lcpfric.testing import time_limit

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from valve_convergence_report import (  # noqa: E402  (the report, from the table alone)
    BACKEND_TOL,
    CYCLES,
    MUS,
    RELAX,
    TAG,
    report,
)

OUT = os.path.join(os.path.dirname(__file__), "results")
SLIP = (NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS)


def cases(quick: bool = False) -> list[dict]:
    out = [dict(part="mesh", refine=r) for r in ((1, 2) if quick else (1, 2, 4))]
    names = lcpfric.available_backends()
    out += [dict(part="backend", backend=b, mu=mu) for mu in MUS for b in names]
    qp = [b for b in names if b != "lemke"]
    if qp:
        check = "proxqp" if "proxqp" in qp else qp[0]
        out += [dict(part="relax", backend=check, mu=MUS[0], relax=w) for w in RELAX]
    return out


def run_case(case: dict) -> dict:
    if case["part"] == "mesh":
        row = mesh(case["refine"])
    else:
        row = backend(case["backend"], case["mu"], case.get("relax", 1.0))
    return {k: v for k, v in row.items() if k not in case}


def mesh(refine: int) -> dict:
    t0 = time.perf_counter()
    sc = valve_cotter(refine=refine, cycles=CYCLES)
    t1 = time.perf_counter()
    res = run(sc)
    t2 = time.perf_counter()
    if not res.path.complete:
        raise RuntimeError(f"Lemke's path ended early: {res.path.failure or res.path.stopped}")
    steps, lift = res.path.steps, sc.params["lift"]
    row = dict(nodes=sc.problem.k, mu=sc.params["mu"], lift=lift,
               cone_angle=GEOMETRY["cone_angle"],
               F_A=sum(sc.springs(0.0).values()), F_B=sum(sc.springs(lift).values()))
    row |= {f"quads_{b}": n for b, n in sc.quads.items()}
    for geo, name in zip(sc.built.model.regions, REGIONS, strict=True):
        s, _ = coordinate(geo)
        tag = TAG[name]
        row |= {f"nodes_{tag}": len(sc.regions[name]), f"lo_{tag}": float(s.min()),
                f"hi_{tag}": float(s.max()),
                f"axis_{tag}": "r" if abs(geo.t[0][0]) > abs(geo.t[0][1]) else "z"}
    for point in ("A", "B", "C"):
        st, tr = res.at(point), res.tractions(point)
        for name, idx in sc.regions.items():
            tag, (s, p, _) = TAG[name], tr[name]
            o, j = np.argsort(s), int(np.argmax(tr[name][1]))
            row |= {f"P_{point}_{tag}": float(st.P[idx].sum()),
                    f"pmean_{point}_{tag}": float(st.P[idx].sum() / sc.measure[idx].sum()),
                    f"pmax_{point}_{tag}": float(p[j]), f"at_{point}_{tag}": float(s[j]),
                    f"plo_{point}_{tag}": float(p[o[0]]), f"phi_{point}_{tag}": float(p[o[-1]]),
                    f"slipping_{point}_{tag}": sum(st.status[i] in SLIP for i in idx),
                    f"open_{point}_{tag}": sum(st.status[i] is NodeStatus.OPEN for i in idx)}
    for seg, what in ((1, "unload"), (2, "reload")):
        for name, idx in sc.regions.items():
            first = next((s for s in steps if s.segment == seg
                          and any(s.status[i] in SLIP for i in idx)), None)
            row[f"{what}_{TAG[name]}"] = (None if first is None
                                          else float(first.load - first.increment))
    row |= {f"inc_{j}": n for j, n in enumerate(res.increments)}
    for c in res.path.cycles()[:2]:
        for of, key in (("dissipation", "diss"), ("wear", "wear")):
            row |= {f"{key}{c.index + 1}_{TAG[n]}": v
                    for n, v in c.by_region(sc.regions, of).items()}
    return row | dict(build_s=t1 - t0, history_s=t2 - t1, solve_s=res.time)


BACKEND_SECONDS = 120  # per backend run; the slowest measured took 7 s (qpsolvers:scs)
_WHERE = re.compile(r"step (\d+): the solve at λ = (\S+) failed")
_STALL = re.compile(r"after (\d+) QPs at certificate measure (\S+?) \(")


def backend(name: str, mu: float, relax: float = 1.0) -> dict:
    """One backend on the default mesh, one cycle, against Lemke (the ``lemke`` case: the
    reference); a failure is the row's reason, with the step, lift, QPs and certificate
    measure where the message gives them."""
    sc = valve_cotter(cycles=1, mu=mu)
    ref = run(sc, "lemke")
    extra = dict(cone_angle=GEOMETRY["cone_angle"], lift=sc.params["lift"], tol=BACKEND_TOL,
                 ref_loading=ref.increments[0])  # Lemke's steps A → B (step 0: installation)
    if name == "lemke":
        return backend_rows(ref, {})[0] | extra
    native = {} if relax == 1.0 else dict(relax=relax)
    try:
        with warnings.catch_warnings(), time_limit(BACKEND_SECONDS):
            warnings.simplefilter("ignore")
            res = run(sc, name, tol=BACKEND_TOL, accuracy="high", **native)
        if not res.path.complete:
            res = f"path ended early: {res.path.failure or res.path.stopped}"
    except lcpfric.LcpfricError as exc:  # "step j: the solve at λ = … failed (why)"
        res = str(exc)
    except TimeoutError as exc:
        res = str(exc)
    except Exception as exc:  # anything else is recorded too, never raised
        res = f"{type(exc).__name__}: {exc}"
    if isinstance(res, str):
        where, stall = _WHERE.search(res), _STALL.search(res)
        extra |= dict(fail_step=int(where[1]) if where else None,
                      fail_lift=float(where[2]) if where else None,
                      fail_qps=int(stall[1]) if stall else None,
                      fail_measure=float(stall[2]) if stall else None)
        res = res.split("; best point returned")[0][:300]
    return backend_rows(ref, {name: res})[1] | extra


# ------------------------------------------------------------------------------- report
STUDY = Study("valve_convergence", cases, run_case, report,
              description="Example 2 under mesh refinement; every backend at μ 0.3 and 0.1.")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--executor", default="serial")
    args = ap.parse_args(argv)
    study = Study("valve_convergence", cases(args.quick), run_case, report,
                  description=STUDY.description)
    res = run_study(study, OUT, executor=args.executor)
    print(res.report.read_text())


if __name__ == "__main__":
    main()

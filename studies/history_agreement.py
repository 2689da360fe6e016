"""Every installed backend on the same load histories, event by event against Lemke.

Histories: the spring scenes of :mod:`lcpfric.springs` (two nodes, three nodes, a block on
nine feet, a random chain of 20 nodes, seed 1) followed over ``0 → 1 → −1 → 1``; Example 1
(the layer on a half-plane, paper mesh, its ``0 → λ₁ → −λ₁ → λ₁``); Example 2 (valve, cotter
and retainer, default mesh, one lift cycle) at the paper's μ = 0.3, a self-locking wedge on
which the QP backends' fixed point cannot converge, and at μ = 0.1, where it can.

Each case is one (history, backend): Lemke runs the history first, in the same process, then
the backend (Lemke's own case runs it a second time, so its time ratio shows the timing
noise). The QP backends run with the tests' tolerance table (``tests/tolerances.py``:
``tol_of(name).solve`` and its options, accuracy "high"), Lemke with 1e-10. Per row: the
outcome ("reference", "same events": every status change (segment, node, new status) in
Lemke's order, "other events", "failed: why", "time limit"), the events, the missed and
spurious ones against Lemke (``difflib.SequenceMatcher`` on the event tuples), the largest
|Δλ| over matched events relative to the history's load amplitude (max |λ| of Lemke's
steps), the steps whose status tuple differs from Lemke's step at the same position (when
the events match; a difference in step count counts as that many), the whole history's
solve time and its ratio to Lemke's.

Run: ``lcpfric study history_agreement`` (70 cases with the ten backends installed here; 77 s
wall serially, measured with ``time`` on a 2-core machine),
or ``python studies/history_agreement.py [--quick]`` (the spring scenes only). The engine
(:mod:`lcpfric.study`) journals each case, so an interrupted run resumes; it writes
``studies/results/history_agreement.{jsonl,csv,md}`` and the figure
``history_agreement.png``. A backend run is stopped after ``BACKEND_SECONDS`` and recorded
as "time limit"; any failure is recorded as the row's outcome, never raised.
"""

from __future__ import annotations

import argparse
import difflib
import os
import re
import sys
import warnings

import lcpfric
from lcpfric import springs
from lcpfric.study import Study, run_study
from lcpfric.testing import time_limit

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests"))
from history_agreement_report import HISTORIES, SPRINGS, report  # noqa: E402
from tolerances import tol_of  # noqa: E402  (the tests' one tolerance table)

OUT = os.path.join(HERE, "results")
BACKEND_SECONDS = 120
SPRING_HISTORY = [0.0, 1.0, -1.0, 1.0]
_SPRING_SCENES = {"two nodes": springs.two_nodes, "three nodes": springs.three_nodes,
                  "block, 9 feet": lambda: springs.block(9),
                  "chain of 20, seed 1": lambda: springs.chain(20, seed=1)}
_WHERE = re.compile(r"step (\d+): the solve at λ = (\S+) failed \((.*)")


def cases(quick: bool = False) -> list[dict]:
    hist = SPRINGS if quick else HISTORIES
    return [dict(history=h, backend=b) for h in hist for b in lcpfric.available_backends()]


def follow_history(history: str, backend: str, tol: float, **native):
    """The :class:`~lcpfric.Path` of ``backend`` on ``history``."""
    if history in _SPRING_SCENES:
        return lcpfric.follow(_SPRING_SCENES[history](), SPRING_HISTORY, backend, tol=tol,
                              **native)
    if history == "Example 1":
        from lcpfric.scenes.layer import layer, run
        return run(layer(), backend, tol=tol, **native).path
    from lcpfric.scenes.valve import run, valve_cotter
    mu = {"Example 2, μ 0.3": 0.3, "Example 2, μ 0.1": 0.1}[history]
    return run(valve_cotter(cycles=1, mu=mu), backend, tol=tol, **native).path


def events(path) -> list[tuple]:
    """Every status change as ((segment, node, new status), λ), in order."""
    return [((s.segment, c.node, c.after.value), s.load)
            for s in path.steps for c in s.event.changes]


def solve_time(path) -> float:
    return float(sum(s.solve_time for s in path.steps))


def compare(ref, path) -> dict:
    """``path`` against Lemke's ``ref``: the outcome class and the agreement measures."""
    re_, pe = events(ref), events(path)
    rk, pk = [e[0] for e in re_], [e[0] for e in pe]
    sm = difflib.SequenceMatcher(None, rk, pk, autojunk=False)
    matched = [(re_[b.a + i][1], pe[b.b + i][1]) for b in sm.get_matching_blocks()
               for i in range(b.size)]
    amp = max(abs(s.load) for s in ref.steps) or 1.0
    same = rk == pk
    diff_steps = None
    if same:
        pairs = zip(ref.steps, path.steps, strict=False)  # a longer path: extra steps count
        diff_steps = sum(a.status != b.status for a, b in pairs) \
            + abs(len(ref.steps) - len(path.steps))
    return dict(outcome="same events" if same else "other events", events=len(pk),
                ref_events=len(rk), missed=len(rk) - len(matched),
                spurious=len(pk) - len(matched), matched=len(matched),
                max_dlambda=max((abs(a - b) for a, b in matched), default=0.0),
                max_dlambda_rel=max((abs(a - b) for a, b in matched), default=0.0) / amp,
                amplitude=amp, steps=len(path.steps), ref_steps=len(ref.steps),
                steps_differing=diff_steps)


def _reason(exc: BaseException) -> str:
    msg = str(exc).split("; best point returned")[0]
    m = _WHERE.search(msg)
    if m:
        why = m[3].split(" (")[0].rstrip(")")
        return f"step {m[1]}, λ = {float(m[2]):.4g}: {why}"[:110]
    return f"{type(exc).__name__}: {msg}"[:110]


def run_case(case: dict) -> dict:
    """One backend on one history against Lemke, run first in the same process. With
    ``check=True`` a Lemke case is compared as any backend (not marked "reference")."""
    history, name = case["history"], case["backend"]
    lemke = tol_of("lemke")
    ref = follow_history(history, "lemke", lemke.solve, **lemke.options())
    ref_s = solve_time(ref)
    t = tol_of(name)
    row = dict(tol=t.solve, accuracy=t.accuracy or "", ref_solve_s=ref_s)
    try:
        with warnings.catch_warnings(), time_limit(BACKEND_SECONDS):
            warnings.simplefilter("ignore")
            path = follow_history(history, name, t.solve, **t.options())
        if not path.complete:
            raise RuntimeError(f"path ended early: {path.failure or path.stopped}")
    except TimeoutError:
        return row | dict(outcome="time limit", amplitude=max(abs(s.load) for s in ref.steps),
                          ref_events=len(events(ref)), ref_steps=len(ref.steps))
    except Exception as exc:  # lcpfric.SolveFailed and anything else: the row's outcome
        return row | dict(outcome=f"failed: {_reason(exc)}",
                          amplitude=max(abs(s.load) for s in ref.steps),
                          ref_events=len(events(ref)), ref_steps=len(ref.steps))
    row |= compare(ref, path)
    if name == "lemke" and not case.get("check") and row["outcome"] == "same events":
        row["outcome"] = "reference"
    s = solve_time(path)
    return row | dict(solve_s=s, time_ratio=s / ref_s if ref_s > 0 else None)


STUDY = Study("history_agreement", cases, run_case, report,
              description="Every backend on the same load histories, event by event "
                          "against Lemke.")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--executor", default="serial")
    args = ap.parse_args(argv)
    study = Study("history_agreement", cases(args.quick), run_case, report,
                  description=STUDY.description)
    res = run_study(study, OUT, executor=args.executor)
    print(res.report.read_text())


if __name__ == "__main__":
    main()

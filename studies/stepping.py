"""Fixed load increments against the sensitivity stepper (the paper's central claim).

``lcpfric.follow(..., "lemke", strategy="fixed", increments=N)`` takes N equal increments per
segment, one exact LCP solve each; the default ``strategy="sensitivity"`` steps from one
status change to the next, at the exact event loads. Histories: ``springs.two_nodes()`` and
``springs.chain(20, seed=1)`` over ``0 → 1 → −1 → 1``; two nodes under non-proportional
loading (:func:`out_of_phase`), and a two-node system whose end state depends on the path
(:func:`path_dependent`), both in pseudo-time; Example 1 (the layer, paper mesh,
``0 → λ₁ → −λ₁ → λ₁``, the sensitivity path with the scene's first increment 0.01 λ₁);
Example 2 (the valve, default mesh, one lift cycle). N in ``NS``; the sensitivity path is
the reference, run first in the same process of every case (its own case runs it twice, so
its time ratio shows the timing noise).

Per row: the event-load error (each status change (segment, node, new status) of the
reference, at ``step.load`` of the step whose ``event.changes`` has it, against the first
step of the fixed path in the same segment at whose end the node has that status (the
step's ``status`` with its own ``event.changes`` applied; the k-th such arrival for the k-th
reference event of the same key), error = that load − the reference load, max |error| over
the amplitude max |λ|), the reference events the fixed path never shows (missed), the
final-state error (max |P − P_ref| and |S_T − S_T_ref| at the last step, over the largest
reference force max |P_ref|), the same at the load peaks (each segment's last step), wall
time (``time.perf_counter``) and steps.

Run: ``lcpfric study stepping`` (36 cases; the first 24 took 32 s wall on a 2-core machine,
the two-node non-proportional histories' 12 about 20 s), or
``python studies/stepping.py [--quick]`` (the spring scenes, N ≤ 100).
Results: ``studies/results/stepping.{jsonl,csv,md,png}``.
Each path runs under ``time_limit(CASE_SECONDS)``; a failure is the row's ``error_text``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import defaultdict

import numpy as np

import lcpfric
from lcpfric import springs
from lcpfric.study import Study, run_study
from lcpfric.testing import time_limit

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from stepping_report import HISTORIES, NS, OUT_OF_PHASE, PATH_DEPENDENT, SPRINGS, report  # noqa: E402

OUT = os.path.join(HERE, "results")
CASE_SECONDS = 300
SPRING_HISTORY = [0.0, 1.0, -1.0, 1.0]


def scene(history: str):
    """(problem, history, options of the sensitivity path)."""
    if history == "two nodes":
        return springs.two_nodes(), SPRING_HISTORY, {}
    if history == "chain of 20, seed 1":
        return springs.chain(20, seed=1), SPRING_HISTORY, {}
    if history == OUT_OF_PHASE:
        return out_of_phase()
    if history == PATH_DEPENDENT:
        return path_dependent()
    if history == "Example 1":
        from lcpfric.scenes.layer import layer
        sc = layer()
        return sc.problem, sc.history, dict(first_increment=sc.first_increment)
    from lcpfric.scenes.valve import valve_cotter
    sc = valve_cotter(cycles=1)
    return sc.problem, sc.history, {}


def out_of_phase():
    """Non-proportional loading: two nodes under a preload, a normal pattern N (both nodes
    pressed harder, then released below the preload) and the tangential pattern Q out of
    phase with it (N peaks at t = 1, Q at t = 1.5 and reverses at t = 3), two cycles of the
    period t = 0 … 4; stepped in pseudo-time t."""
    from lcpfric.stepping import Pattern, PatternHistory

    p = springs.two_nodes()
    N = Pattern(*np.split(p.B @ np.r_[-np.ones(p.k), np.zeros(p.k)], 2))
    hist = PatternHistory({
        "N": (N, [0, 1, 2, 3, 4], [0, 0.5, 0, -0.3, 0]),
        "Q": (Pattern.of(p), [0, 1.5, 3, 4], [0, 1, -1, 0]),
    }, cycles=2)
    return p.preload_only(), hist, {}


def path_dependent():
    """Two nodes coupled tangentially, normally (k_c = 1.75) and through an inclined spring at
    node 0 (k_s = 1.2), μ = 0.7, under a normal pattern (0, 0.9, −0.9, 0.9, 0 at t = 0 … 4)
    and a tangential one out of phase with it (0, 1, −1, 0 at t = 0, 1.5, 3, 4), two
    periods: inside one increment a node's slip is not monotone, so the state a fixed path
    ends in depends on its increments (found by a search over random two-node systems)."""
    from lcpfric.stepping import Pattern, PatternHistory

    push, pull = np.array([0.5, -0.15]), np.array([0.8, -0.9])
    p = springs.two_nodes(mu=0.7, k_c=1.75, press=(0.5, 0.8), pull=tuple(pull),
                          push=tuple(push), k_s=1.2)
    N = Pattern(*np.split(p.B @ np.r_[-push, np.zeros(p.k)], 2))
    T = Pattern(*np.split(p.B @ np.r_[np.zeros(p.k), pull], 2))
    hist = PatternHistory({
        "N": (N, [0, 1, 2, 3, 4], [0, 0.9, -0.9, 0.9, 0]),
        "T": (T, [0, 1.5, 3, 4], [0, 1, -1, 0]),
    }, cycles=2)
    return p.preload_only(), hist, {}


def cases(quick: bool = False) -> list[dict]:
    hist, ns = (SPRINGS, NS[:3]) if quick else (HISTORIES, NS)
    return [dict(history=h, strategy=s, increments=n) for h in hist
            for s, n in [("sensitivity", 0), *(("fixed", n) for n in ns)]]


def timed_follow(problem, history, strategy: str, increments: int, sens: dict):
    opts = dict(strategy="fixed", increments=increments) if strategy == "fixed" else sens
    t = time.perf_counter()
    path = lcpfric.follow(problem, history, "lemke", **opts)
    return path, time.perf_counter() - t


def ref_events(path) -> list[tuple]:
    """Every status change as ((segment, node, new status), λ), in order."""
    return [((s.segment, c.node, c.after.value), s.load)
            for s in path.steps for c in s.event.changes]


def arrivals(path) -> dict[tuple, list[float]]:
    """(segment, node, status) → the loads of the steps at whose end the node arrives at
    that status (its status with the step's own changes applied), in order."""
    out: dict[tuple, list[float]] = defaultdict(list)
    before = None
    for s in path.steps:
        end = list(s.status)
        for c in s.event.changes:
            end[c.node] = c.after
        if before is not None:
            for i, (a, b) in enumerate(zip(before, end, strict=True)):
                if a != b:
                    out[s.segment, i, b.value].append(s.load)
        before = end
    return out


def compare(ref, path) -> dict:
    amp = max(abs(s.load) for s in ref.steps) or 1.0
    arr, seen = arrivals(path), defaultdict(int)
    errs, missed = [], 0
    for key, lam in ref_events(ref):
        k = seen[key]
        seen[key] += 1
        if k < len(arr.get(key, ())):
            errs.append(arr[key][k] - lam)
        else:
            missed += 1
    force = max(float(np.max(np.abs(s.P), initial=0.0)) for s in ref.steps) or 1.0

    def state_err(a, b):
        return max(float(np.max(np.abs(a.P - b.P), initial=0.0)),
                   float(np.max(np.abs(a.S_T - b.S_T), initial=0.0))) / force

    def last_of_segments(p):
        return {s.segment: s for s in p.steps if s.segment >= 0}

    rl, pl = last_of_segments(ref), last_of_segments(path)
    seg = max(abs(b - a) for a, b in ref.history.segments)
    return dict(ref_events=len(ref_events(ref)), matched=len(errs), missed=missed,
                max_event_err=max((abs(e) for e in errs), default=0.0),
                max_event_err_rel=max((abs(e) for e in errs), default=0.0) / amp,
                mean_event_err_rel=float(np.mean(np.abs(errs))) / amp if errs else 0.0,
                amplitude=amp, max_segment=float(seg), force=force,
                final_err=state_err(ref.steps[-1], path.steps[-1]),
                peak_err=max((state_err(rl[k], pl[k]) for k in rl if k in pl), default=None),
                peaks_missing=len(set(rl) - set(pl)))


def run_case(case: dict) -> dict:
    """The fixed (or sensitivity) path on one history against the sensitivity path, run
    first in the same process; every failure is the row's ``error_text``."""
    lcpfric.solve(springs.one_node().lcp())  # the solver loaded (and compiled) before timing
    problem, history, sens = scene(case["history"])
    row: dict = {}
    try:
        with time_limit(CASE_SECONDS):
            ref, ref_s = timed_follow(problem, history, "sensitivity", 0, sens)
            row |= dict(ref_seconds=ref_s, ref_steps=len(ref.steps))
            path, sec = timed_follow(problem, history, case["strategy"], case["increments"],
                                     sens)
        if not path.complete:
            raise RuntimeError(f"path ended early: {path.failure or path.stopped}")
        row |= compare(ref, path)
        return row | dict(error_text="", wall_s=sec, steps=len(path.steps),
                          time_ratio=sec / ref_s if ref_s > 0 else None)
    except Exception as exc:  # TimeoutError, SolveFailed, anything: recorded, not raised
        return row | dict(error_text=f"{type(exc).__name__}: {exc}"[:160])


STUDY = Study("stepping", cases, run_case, report,
              description="Fixed load increments against the sensitivity stepper: event "
                          "loads, final state, time.")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    study = Study("stepping", cases(args.quick), run_case, report,
                  description=STUDY.description)
    print(run_study(study, OUT).report.read_text())


if __name__ == "__main__":
    main()

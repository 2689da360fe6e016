"""Example 1 end to end: FE assembly, condensation and the whole history 0 → λ₁ → −λ₁ → λ₁.

Run on request: ``pytest tests/bench_layer.py --benchmark-enable -s``. Goals: the paper
mesh (39 contact nodes) under 1 s, the 10× refined mesh (381 nodes) under 15 s, in CPU
seconds; figures are not included. Each benchmark also prints the split between building
the problem (assembly + condensation), the backend's solves and the rest of the stepper (its
dense basis factorizations for the sensitivities, eq. (57), and the rate problems).

Measured with that command on 2 cores (wall: the benchmark's median; CPU counts every BLAS
thread):

============  ======  ==========================  =================================
mesh          nodes   CPU (wall), s               split (wall), s
============  ======  ==========================  =================================
paper         39      0.28 (0.14)                 build 0.11, history 0.03 (solves 0.00)
refine 10     381     4.7 (3.5)                   build 2.5, history 1.0 (Lemke solves 0.4)
============  ======  ==========================  =================================

What dominates at refine 10 (``cProfile`` of ``layer(refine=10)`` and ``run``): building the
problem is mostly the two condensations (1.7 s of 2.4 s: their sparse LUs 0.86 s, the
minimum-degree orderings 0.37 s), then the stiffness assembly (0.3 s) and the flexibility's
eigenvalue check (0.15 s); the history (87 steps) is one cold Lemke solve (0.3 s: every
other step's basis is predicted) and the sensitivity segments (0.45 s).
"""

import time

import pytest

from lcpfric.scenes.layer import layer, run


def _once(refine):
    t0 = time.perf_counter()
    c0 = time.process_time()
    sc = layer(refine=refine)
    t1 = time.perf_counter()
    res = run(sc)
    t2 = time.perf_counter()
    return dict(k=sc.problem.k, build=t1 - t0, history=t2 - t1, backend=res.time,
                cpu=time.process_time() - c0, steps=res.steps, first_slip=res.first_slip)


@pytest.mark.parametrize("refine, goal", [(1, 1.0), (10, 15.0)], ids=["paper-mesh", "10x"])
def test_whole_history(benchmark, refine, goal):
    out = benchmark.pedantic(_once, args=(refine,), rounds=3 if refine == 1 else 1,
                             iterations=1)
    print(f"\nrefine {refine}: {out['k']} nodes, build {out['build']:.2f} s, history "
          f"{out['history']:.2f} s (backend solves {out['backend']:.2f} s), CPU "
          f"{out['cpu']:.2f} s, steps {out['steps']}, first slip {out['first_slip']:.4f}")
    assert out["k"] == 38 * refine + 1
    stats = getattr(benchmark, "stats", None)
    if stats is not None and stats.stats.data:  # only with --benchmark-enable
        # the goal is in compute time: CPU seconds of this process (all threads),
        # which a busy shared machine inflates far less than the wall clock it also reports
        assert out["cpu"] < goal

"""Example 1 end to end: FE assembly, condensation and the whole history 0 → λ₁ → −λ₁ → λ₁.

Run on request: ``pytest tests/bench_layer.py --benchmark-enable``. Goals (issue 6): the
paper mesh (39 contact nodes) under 1 s, the 10× refined mesh (381 nodes) under 15 s;
figures are not included. Each benchmark also prints the split between building the
problem (assembly + condensation), the backend's solves and the rest of the stepper (its
dense basis factorizations for the sensitivities, eq. (57), and the rate problems).

Measured (2 cores shared with other jobs, load average 4–5; so wall ≈ 2 × CPU):

============  ======  ==========================  =================================
mesh          nodes   CPU (wall), s               split (wall)
============  ======  ==========================  =================================
paper         39      0.19 (0.31)                 build 0.21, history 0.10 (solves 0.02)
refine 10     381     12.1 (23)                   build 7.0 (CPU 4.1), history 16.0
                                                  (CPU 8.0; Lemke solves 7.5 wall)
============  ======  ==========================  =================================

What dominates at refine 10: building the problem is mostly the two condensations (one
sparse LU each, the minimum-degree ordering and the dense Schur complement of 762 contact
dofs; about 60 %) and the stiffness assembly (about 20 %); the history (87 steps) is about
half Lemke's solves (172, warm-started), then the stepper's dense LU of the 1911 × 1911
basis matrix for each step's sensitivities (43 × 0.06 s), dense inverses (1.3 s) and the
rate problems at degenerate starts (0.7 s). Figures are not included.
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

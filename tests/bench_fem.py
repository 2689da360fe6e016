"""Condensation speed: a block with 400 contact nodes and about 20 000 Q1 elements.

Run on request: ``pytest tests/bench_fem.py --benchmark-enable``. The goal is under 5 s for
the condensation (eq. (16)–(18)); assembly of the stiffness is timed separately.

Measured on 2 cores (OpenBLAS limited to one thread, ``OPENBLAS_NUM_THREADS=1``): median
1.3 s (1.0–1.5 s) for the condensation, of which the sparse LU of the reordered stiffness
(6.9 M factor entries) takes ≈ 0.75 s, extracting its trailing block 0.1–0.6 s, the
minimum-degree ordering 0.2 s and the dense 800 × 800 inverse 0.07 s; assembly 0.6–1.4 s.
With OpenBLAS's default threads on a busy 2-core machine the dense inverse alone can take
2 s (thread oversubscription), so pin the threads when measuring.

The plane-strain stiffness is skfem's ``linear_elasticity`` on 2 × 2 Gauss points
(``PlaneStrain.intorder``). Against the earlier hand-written form on 3 × 3 points, run
alternately on the same busy machine (load 5 on 2 cores): assembly median 0.45–0.50 s
against 0.76–0.85 s, condensation 1.05–1.21 s against 1.19–1.29 s.
"""

import numpy as np
import pytest

from lcpfric.fem import Body, Support, block, condense, graded


@pytest.fixture(scope="module")
def body():
    # 400 × 50 nodes: 19 551 elements, 40 000 dofs; the 400 top nodes are the contact nodes
    m = block(np.linspace(0.0, 4.0, 400), -graded(2.0, 0.01, 1.05)[::-1])
    assert 19_000 < m.t.shape[1] < 21_000
    return Body("block", m, 1.0, 0.3, supports=[Support("bottom", "xy")])


def test_assembly(benchmark, body):
    K = benchmark.pedantic(lambda: Body("b", body.mesh, 1.0, 0.3).K, rounds=3, iterations=1)
    assert K.shape == (40_000, 40_000)


def test_condensation_400_nodes(benchmark, body):
    _ = body.K  # assembled once, outside the timing
    nodes = body.boundary_nodes("top")
    c = benchmark.pedantic(condense, args=(body, nodes), rounds=3, iterations=1)
    assert c.B.shape == (800, 800)
    assert np.abs(c.B - c.B.T).max() < 1e-12 * np.abs(c.B).max()
    stats = getattr(benchmark, "stats", None)
    if stats is not None and stats.stats.data:  # only with --benchmark-enable
        assert np.median(stats.stats.data) < 5.0  # the goal

"""Condensation speed: a block with 400 contact nodes and about 20 000 Q1 elements.

Run on request: ``pytest tests/bench_fem.py --benchmark-enable``. The goal is under 5 s for
the condensation (eq. (16)–(18)); assembly of the stiffness is timed separately.

Measured on 2 cores with OpenBLAS limited to one thread (``OPENBLAS_NUM_THREADS=1`` before
that command), medians of 3 rounds: 0.25 s for the condensation (CHOLMOD, the ``fast``
extra); 0.046 s for the assembly (0.032–0.049), the rectangles' closed form of ``Body.K``,
against 0.17 s (0.15–0.20) for scikit-fem's generic assembly of the same stiffness
(``test_assembly_generic``). A multi-threaded BLAS on a busy machine can be much slower
(thread oversubscription), so pin the threads when measuring.

The plane-strain stiffness is skfem's ``linear_elasticity`` on 2 × 2 Gauss points
(``PlaneStrain.intorder``), in closed form on rectangles (``PlaneStrain.rectangles``).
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


def test_assembly_generic(benchmark, body):
    """The same stiffness as scikit-fem assembles any element (its basis and quadrature):
    the yardstick of the closed form of rectangles that ``Body.K`` uses."""
    from skfem import Basis, asm

    def generic():
        b = Body("b", body.mesh, 1.0, 0.3)
        return asm(b.law.stiffness(), Basis(b.mesh, b.element, intorder=b.law.intorder))

    K = benchmark.pedantic(generic, rounds=3, iterations=1)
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

"""Ten answers that were reported as found and were wrong away from unit scale, a solve that
never returned, and status rules with absolute thresholds: each reproduced in a few lines and
checked by code written here (never by asking the library's certificate again).

The checks judge a claimed solution of ``z = M w + r`` in the frame where the problem is
of unit size: for a copy of a unit problem scaled by a known factor the answer is mapped
back, for data of another size everything is divided by ``max |r|`` (an overall factor, which
leaves ``w`` a solution with ``z`` divided by it). Tolerances: Lemke's answers are exact up
to round-off (``1e-12`` relative leaves room for ``cond ≈ 1e3``), the QP backends' forces
are compared at ``1e-6`` (their polished answers are exact on the active set; unpolished ones
are not accepted by the library at ``tol = 1e-9``).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from test_lemke import friction  # the random friction LCPs in which cases 3 were found

import lcpfric
from lcpfric import LCP, ContactProblem, InputError, Status, follow, solve, springs
from lcpfric.stepping.path import EventKind


def violation(M, r, w, *, z=None):
    """The largest violation of ``w ≥ 0, z ≥ 0, w∘z = 0, z = Mw + r``, relative to
    ``max |r|`` (for ``z``) and to ``max |w|`` (for ``w``): for problems of unit size."""
    M, r, w = (np.asarray(a, float) for a in (M, r, w))
    zc = M @ w + r
    z = zc if z is None else np.asarray(z, float)
    s = max(np.abs(r).max(), 1e-300)
    W = max(np.abs(w).max(), 1e-300)
    return max(0.0, -z.min() / s, -w.min() / W,
               float(np.max(np.minimum(np.maximum(w, 0) / W, np.maximum(z, 0) / s))),
               float(np.abs(z - zc).max()) / s)


# 1 ------------------------------------------------------------------------------------
def test_no_solution_below_unit_scale_is_not_found():
    """z = −w − 1e-11 < 0 for every w ≥ 0: no solution; the natural residual divided by
    max(1, ‖r‖) used to pass it."""
    s = solve(LCP([[-1.0]], [-1e-11]))
    assert not s.found and s.status is Status.RAY_TERMINATION
    assert s.z[0] < 0  # the point returned is infeasible, and says so


# 2 ------------------------------------------------------------------------------------
def test_row_scaled_infeasible_problem_is_not_found():
    """diag(1, −1), r = (1, −1) has no solution (z₂ = −w₂ − 1 < 0); rows scaled by 1e6 and
    1e-6 it still has none."""
    s = solve(LCP([[1e6, 0.0], [0.0, -1e-6]], [1e6, -1e-6]))
    assert not s.found


# 3 ------------------------------------------------------------------------------------
@pytest.mark.parametrize("seed, k, m, scale", [(186, 26, 0, 1e-8), (264, 24, 0, 1e-8),
                                               (259, 39, 1, 1e8)])
def test_scaled_friction_lcp_is_solved_exactly(seed, k, m, scale):
    """Copies of friction LCPs of eq. (43) times 1e∓8 came back found with a wrong basis
    (z down to −7e-4 of max |r| in the unit frame): the covering vector and the tie windows
    were in the problem's units. The answer (w is unchanged by an overall factor) must solve
    the unit problem."""
    unit = friction(k, m, seed).lcp()
    s = solve(LCP(unit.M * scale, unit.r * scale, layout=unit.layout.sizes_only()))
    assert s.found
    assert violation(unit.M, unit.r, s.w) <= 1e-12


# 4 ------------------------------------------------------------------------------------
@pytest.mark.parametrize("c", [1e8, 1e-8])
def test_qp_backends_found_means_right_in_other_force_units(qp_backend, c):
    """Two nodes with the flexibility in other force units (B × c: forces scale by 1/c).
    The QP backends reported found with S_T 2 % (proxqp: 18 %) off; found must mean the
    forces of the unit problem (Lemke's, exact) within 1e-6."""
    backend = qp_backend
    base = springs.two_nodes(mu=0.3)
    scaled = ContactProblem(B_nn=base.B_nn * c, B_nt=base.B_nt * c, B_tn=base.B_tn * c,
                            B_tt=base.B_tt * c, mu=base.mu, beta=base.beta, F_n=base.F_n,
                            F_t=base.F_t)
    ref = base.forces(solve(base.lcp(), tol=1e-12))
    s = solve(scaled.lcp(), backend, tol=1e-9, accuracy="high", time_limit=30)
    if s.found:
        f = scaled.forces(s)
        F, Fref = np.concatenate([f.P, f.S_T]) * c, np.concatenate([ref.P, ref.S_T])
        assert np.abs(F - Fref).max() <= 1e-6 * np.abs(Fref).max()
    else:
        assert s.status is not Status.SOLVED


# 5 ------------------------------------------------------------------------------------
def test_strictly_copositive_lcp_at_small_scale_is_solved():
    """M = [[1, 1], [1, .05]] > 0 elementwise is strictly copositive, so Lemke's method
    must find a solution (w = (0, 14): z = (14 − 0.3, 0.7 − 0.7) = (13.7, 0)); at scale
    1e-8 it ended on a ray."""
    M, r = np.array([[1.0, 1.0], [1.0, 0.05]]), np.array([-0.3, -0.7])
    s = solve(LCP(1e-8 * M, 1e-8 * r))
    assert s.found
    assert violation(M, r, s.w) <= 1e-12
    np.testing.assert_allclose(s.w, [0.0, 14.0], rtol=1e-12, atol=0)


# 6 ------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.skipif("proxqp" not in lcpfric.available_backends(), reason="proxqp missing")
def test_proxqp_on_siconos_00727_returns():
    """`lcpfric solve FrictionContactProblem00727.dat --backend proxqp` was killed after 19
    minutes. Every solve is bounded now: it must return (found or with a typed status) well
    within the default limit of this size (10 s + 2 µs per entry of M: 12.4 s at n = 1101);
    the bound of 120 s allows for a slow machine."""
    from lcpfric.io import data_dir

    f = data_dir() / "fc2d" / "FrictionContactProblem00727.dat"
    if not f.is_file():
        pytest.skip(f"Siconos data not found in {f.parent}")
    code = textwrap.dedent(f"""
        import lcpfric
        from lcpfric.io import read_siconos
        s = lcpfric.solve(read_siconos({str(f)!r}).lcp(), "proxqp")
        print(s.status.value)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() in {st.value for st in Status}


# 7 ------------------------------------------------------------------------------------
@pytest.mark.slow
def test_fixed_increments_see_the_slip():
    """With 100 or 400 fixed increments Example 1 reported no slip at all: the slip
    threshold was relative to the totals (|r| ≈ 12.8) while a node slips 1e-8 per
    increment. Now the first slip must lie within one increment after the exact one (the
    sensitivity path's, 2.0533; independently, Comninou & Barber give 2.03)."""
    pytest.importorskip("skfem")
    from lcpfric.scenes import layer

    sc = layer.layer()
    exact = layer.run(sc).first_slip
    for n in (100, 400):
        res = layer.run(sc, strategy="fixed", increments=n)
        step = layer.LAMBDA1 / n
        assert res.first_slip is not None
        assert exact - step - 1e-9 <= res.first_slip <= exact + 1e-9
        assert res.zones_A and res.back_slip is not None


# 8 ------------------------------------------------------------------------------------
@pytest.mark.parametrize("length", [1e-3, 1e-6, 1e-9])
def test_one_event_per_jump_after_a_short_segment(length):
    """One node above the critical friction jumps open at λ* (the rate problem has no
    solution there). A history with a segment ending at λ* and a short one after it
    reported a run of 'jumps' (and with 1e-9, more than 10 000 steps): the old state still
    passed as a solution a step of 1e-6 × the segment further on."""
    B = springs.one_node(k_s=3.0).B
    prob = springs.one_node(k_s=3.0, mu=1.5 * B[0, 0] / abs(B[0, 1]), pull=(1.0, -1.0))
    lam = [s for s, _ in follow(prob, [0, 1]).events([EventKind.JUMP])][0]
    lam = lam.load - lam.increment  # where the jump was found
    path = follow(prob, [0.0, lam, lam + length])
    jumps = path.events([EventKind.JUMP])
    assert len(jumps) == 1
    # after it the node is open, independently of the library's status: no force left
    assert path.steps[-1].P[0] == 0.0 and path.steps[-1].S_T[0] == 0.0


# 9 ------------------------------------------------------------------------------------
def test_bad_input_gets_a_typed_error_that_names_it():
    with pytest.raises(InputError, match="M: complex"):
        LCP(np.array([[1.0 + 1.0j]]), [1.0])
    with pytest.raises(InputError, match="r: complex"):
        LCP([[1.0]], np.array([1.0 + 2.0j]))
    sol = solve(springs.one_node().lcp())
    with pytest.raises(InputError, match="w and z of length 6"):
        springs.two_nodes().forces(sol)
    with pytest.raises(InputError, match="positive semidefinite"):
        ContactProblem(B_nn=[[1, 3], [3, 1]], B_nt=np.zeros((2, 2)), B_tn=np.zeros((2, 2)),
                       B_tt=np.eye(2), mu=0.3, beta=[0, 0])
    still = ContactProblem(B_nn=[[1.0]], B_nt=[[0.0]], B_tn=[[0.0]], B_tt=[[1.0]], mu=0.3,
                           beta=[-0.5], F_t=[0.1])
    with pytest.raises(InputError, match="no load pattern"):
        follow(still, [0, 1])
    with pytest.raises(InputError, match="follow needs a ContactProblem"):
        follow(springs.two_nodes().lcp(), [0, 1])
    with pytest.raises(InputError, match="unknown option.*foo"):
        solve(springs.two_nodes().lcp(), foo=1)


def test_a_missing_extra_is_named_in_one_line(monkeypatch):
    """Without pandas, Path.to_frame() names the extra (it raised ModuleNotFoundError)."""
    import importlib.util

    from lcpfric.errors import MissingDependency

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "pandas" else real(name, *a))
    path = follow(springs.one_node(), [0, 1])
    with pytest.raises(MissingDependency, match=r"pip install 'lcpfric\[studies\]'"):
        path.to_frame()


# 10 -----------------------------------------------------------------------------------
@pytest.mark.slow
def test_round_off_sized_siconos_problem_is_solved_in_its_own_scale():
    """fc2d_granularflowonwall_00667: max |r| = 5e-19, the whole right-hand side at
    round-off size. It came back found in 45 pivots with z_min = −2.2e-19, 0.4 of the
    problem's own scale. In its own scale (divided by max |r|: w stays a solution, z is
    divided too) the answer must be exact."""
    from lcpfric.io import data_dir, read_siconos

    f = data_dir() / "fc2d" / "fc2d_granularflowonwall_00667_00000.dat"
    if not f.is_file():
        pytest.skip(f"Siconos data not found in {f.parent}")
    lcp = read_siconos(f).lcp()
    s = solve(lcp)
    assert s.found
    assert violation(lcp.M, lcp.r, s.w) <= 1e-10  # cond of this M ≈ 1e2 … 1e3


# limits ---------------------------------------------------------------------------------
def test_lemke_and_follow_stop_at_their_time_limits():
    """Every solve is bounded: Lemke from w = 0 on Murty's example with the covering vector
    1 needs 2ⁿ pivots (2²⁰ here, about 8 min at the 2 200 pivots per second measured); a
    limit of 0.2 s stops it with TIME_LIMIT and its last point (the bound of 2 s is 10× the
    limit, for a busy machine). A path stops at its own limit, recorded or raised, with the
    steps made before it kept."""
    import time

    from lcpfric import SolveFailed

    n = 20
    M = np.eye(n) + 2 * np.tril(np.ones((n, n)), -1)
    t0 = time.perf_counter()
    s = solve(LCP(M, -np.ones(n)), crash_start=False, covering=np.ones(n), time_limit=0.2,
              max_iter=10**7)  # not the work limit (1000 pivots here): the time
    assert time.perf_counter() - t0 < 2.0
    assert not s.found and s.status is Status.TIME_LIMIT and s.iterations > 0
    assert np.all(np.isfinite(s.w))
    prob = springs.chain(60)
    path = follow(prob, [0.0, 1.0, -1.0, 1.0], time_limit=0.05, on_failure="record")
    assert not path.complete and path.failure.status is Status.TIME_LIMIT
    assert len(path.steps) >= 1
    with pytest.raises(SolveFailed, match="time limit"):
        follow(prob, [0.0, 1.0, -1.0, 1.0], time_limit=0.05)
    with pytest.raises(InputError, match="time_limit"):
        solve(LCP(M, -np.ones(n)), time_limit=0.0)

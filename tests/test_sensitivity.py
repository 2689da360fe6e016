"""Active set, dx/dλ = C⁻¹g, the ratio test and the rate problem (docs/formulation.md §5)."""


import numpy as np
import pytest
from brute import brute, independent_status

import lcpfric
from lcpfric import springs
from lcpfric.layout import NodeStatus
from lcpfric.problem import ContactState
from lcpfric.stepping import follow
from lcpfric.stepping.basis import SingularBasis
from lcpfric.stepping.rate import active_set, rate_solutions
from lcpfric.stepping.sensitivity import basic_values, node_status, ratio_test
from lcpfric.testing import complementary_bases


def all_solutions(lcp):
    """Physical values (P, S_T, D_n, D_T) of every solution of a tiny LCP."""
    out = []
    for b, x in complementary_bases(lcp):
        if x.min() >= -1e-13 * max(1.0, np.abs(x).max()):
            f = lcp.layout.forces(*lcp.point_from_basis(b, x))
            out.append(np.concatenate([f.P, f.S_T, f.D_n, f.D_T]))
    return out


def status_after(prob, sol, h):
    return independent_status(prob, sol, h, 1e-3)


def start_state(step) -> ContactState:
    return ContactState(step.load, step.P, step.S_T, step.D_n, step.slip, step.q)


PROBLEMS = [springs.one_node(), springs.two_nodes(), springs.three_nodes()]
# (problem, solver for the independent solves): enumeration for the tiny ones, Lemke beyond
WITH_SOLVER = [(p, brute) for p in PROBLEMS] + [(springs.block(9), "lemke"),
                                                 (springs.chain(20, seed=1), "lemke")]
HISTORY = lcpfric.stepping.LoadHistory([0, 1, -1, 1])


# ---------------------------------------------------------------- the ratio test
def test_ratio_test_hand_example():
    x0 = np.array([1.0, 2.0, 0.5, 3.0])
    dx = np.array([-1.0, -4.0, 1.0, -100.0])
    mask = np.array([True, True, True, False])  # index 3 decreases fastest but is unsigned
    h, i = ratio_test(x0, dx, mask)
    assert (h, i) == (0.5, 1)  # min(1/1, 2/4) = 0.5 at index 1, exact in binary
    assert ratio_test(x0, np.abs(dx), mask) == (float("inf"), None)


def test_ratio_test_ignores_round_off_rates_and_prefers_first_of_a_tie():
    x0 = np.array([0.0, 1.0, 2.0])
    dx = np.array([-1e-17, -1.0, -2.0])  # 1e-17 is round-off next to rates of order 1
    assert ratio_test(x0, dx, np.ones(3, bool)) == (1.0, 1)  # indices 1 and 2 tie at h = 1


def test_ratio_test_clips_slightly_negative_values_to_zero():
    h, i = ratio_test(np.array([-1e-16, 1.0]), np.array([-1.0, -1.0]), np.ones(2, bool))
    assert h == 0.0 and i == 0


# ---------------------------------------------------------------- dx/dλ
@pytest.mark.parametrize("prob, solver", WITH_SOLVER, ids=lambda p: getattr(p, "name", ""))
def test_dx_dlambda_matches_central_differences(prob, solver):
    path = follow(prob, HISTORY)
    g = prob.load_direction()
    worst = 0.0
    for prev, step in zip(path.steps[:-1], path.steps[1:], strict=True):
        sgn = np.sign(step.increment)
        state = start_state(prev)
        lcp0 = prob.lcp(state, prev.load)
        (dx,) = basic_values(lcp0, step.basis, sgn * g)
        # d(P, S_T, D_n, D_T, q)/dλ
        rate = sgn * lcp0.layout.rates(*lcp0.point_from_basis(step.basis, dx))
        # inside a step the solution is linear in λ, so a wide central difference is
        # exact and only the solves' round-off (≈ 1e-13) divided by 2 eps remains
        mid, eps = prev.load + 0.5 * step.increment, 0.25 * abs(step.increment)
        vals = []
        for lam in (mid + eps, mid - eps):
            f = prob.forces(lcpfric.solve(prob.lcp(state, lam), solver, tol=1e-12))
            vals.append(np.concatenate([f.P, f.S_T, f.D_n, f.D_T, f.q]))
        fd = (vals[0] - vals[1]) / (2 * eps)
        worst = max(worst, np.max(np.abs(fd - rate)) / max(1.0, np.max(np.abs(rate))))
    print(f"\n{prob.name}: {len(path.steps) - 1} steps, worst |FD - C⁻¹g| / max(1, |C⁻¹g|) "
          f"= {worst:.2e}")
    assert worst <= 1e-6  # the bound; measured values are ~1e-12 or below


def test_basic_values_solve_C_x_equals_r():
    prob = springs.three_nodes()
    lcp = prob.lcp(None, 0.5)
    sol = lcpfric.solve(lcp)
    (x,) = basic_values(lcp, sol.basis, lcp.r)
    w, z = lcp.point_from_basis(sol.basis, x)
    assert np.allclose(w, sol.w, atol=1e-12) and np.allclose(z, sol.z, atol=1e-12)  # round-off


def test_singular_basis_is_reported_with_its_pair():
    prob = springs.one_node(gap=1.0)  # open: D_n basic
    lcp = prob.lcp(None, 0.0)
    basis = np.array([False, False, True])  # D_T+ (z) and D_T- (w) both basic: columns ±e
    with pytest.raises(SingularBasis, match=r"D_T"):
        basic_values(lcp, basis, lcp.r)


# ---------------------------------------------------------------- status and active set
def test_node_status_rules():
    prob = springs.two_nodes()
    lcp = prob.lcp(None, 0.0)
    k = prob.k
    mu = prob.mu
    # node 0 closed with D_T > 0 (slip+), node 1 open (P = 0, D_n > 0)
    P = np.array([1.0, 0.0])
    S = np.array([-mu[0], 0.0])
    w = np.concatenate([P, S + mu * P, [0.0, 0.0]])
    z = np.concatenate([[0.0, 0.3], [0.2, 0.0], mu * P - S])
    assert node_status(lcp, w, z) == (NodeStatus.SLIP_PLUS, NodeStatus.OPEN)
    w2 = w.copy()
    w2[2 * k + 0], z[k + 0] = 0.2, 0.0  # D_T- > 0 at node 0: slip-
    assert node_status(lcp, w2, z)[0] is NodeStatus.SLIP_MINUS


@pytest.mark.parametrize("prob, solver", WITH_SOLVER, ids=lambda p: getattr(p, "name", ""))
def test_directional_basis_equals_small_trial_increment(prob, solver):
    """At every event of the path the state is degenerate. The basis the stepper takes
    there, and the rate problem's (where small enough to enumerate), must give the status
    that the LCP solved at a small trial increment has."""
    path = follow(prob, HISTORY)
    g = prob.load_direction()
    checked = enumerated = 0
    for prev, step in zip(path.steps[:-1], path.steps[1:], strict=True):
        sgn = np.sign(step.increment)
        state = start_state(prev)
        lcp0 = prob.lcp(state, prev.load)
        h = 1e-6 * abs(step.increment)  # well inside the step: no event in (0, h]
        trial = lcpfric.solve(prob.lcp(state, prev.load + sgn * h), solver, tol=1e-12)
        small = status_after(prob, trial, h)
        assert step.status == small
        checked += 1
        zm = np.zeros(2 * prob.m)
        w0 = np.concatenate([state.P, state.S_T + prob.mu * state.P, np.zeros(prob.k), zm])
        z0 = np.concatenate([state.gap, np.zeros(prob.k), prob.mu * state.P - state.S_T, zm])
        sols = rate_solutions(lcp0, w0, z0, sgn * g)
        if sols is not None:  # None: too many degenerate nodes to enumerate
            assert len(sols) == 1  # these models are below their critical friction
            assert lcp0.layout.statuses(sols[0].basis) == small
            enumerated += 1
    assert checked >= 5 and enumerated >= 3  # several events per model


def test_active_set_from_values_decides_degenerate_pairs_by_the_rate_problem():
    """A solution at an event load has a degenerate pair; without the backend's basis, the
    values alone identify the basis valid beyond the event."""
    prob = springs.two_nodes()
    path = follow(prob, HISTORY)
    g = prob.load_direction()
    for prev, step, nxt in zip(path.steps[:-2], path.steps[1:-1], path.steps[2:], strict=True):
        if step.event.kind is not lcpfric.stepping.EventKind.STATUS_CHANGE:
            continue
        lcp = prob.lcp(start_state(prev), step.load)  # the increment ending at the event
        sol = lcpfric.solve(lcp)
        sgn = np.sign(step.increment)
        aset = active_set(lcp, sol.w, sol.z, sgn * g)
        assert aset.degenerate.any()
        # continuing the same increment past the event: the status of the next step
        assert lcp.layout.statuses(aset.basis) == nxt.status


# ---------------------------------------------------------------- existence of the rate problem
def _limit_state(mu):
    """One node with B_nt < 0 under pull (1, -1), followed up to its first event."""
    prob = springs.one_node(k_s=3.0, mu=mu, pull=(1.0, -1.0))
    path = follow(prob, [0, 1], on_breakdown="stop")
    return prob, path


def test_rate_problem_has_no_solution_above_critical_friction():
    B = springs.one_node(k_s=3.0).B
    mu_c = B[0, 0] / abs(B[0, 1])  # slip- normal flexibility B_nn + μ B_nt vanishes
    prob, path = _limit_state(1.5 * mu_c)
    assert path.stopped is not None and path.stopped.kind.value == "jump"
    end = path.steps[-1]
    state = start_state(end)
    # independent check: no solution of the increment LCP a little further lies within
    # O(ε) of the state at the limit (every one is a finite distance away: a jump)
    now = np.concatenate([state.P, state.S_T, state.gap, [0.0]])
    for eps in (1e-4, 1e-6):
        sols = all_solutions(prob.lcp(state, end.load + eps))
        assert sols and min(np.max(np.abs(s - now)) for s in sols) > 1e3 * eps


def test_rate_problem_is_unique_below_critical_friction():
    B = springs.one_node(k_s=3.0).B
    prob, path = _limit_state(0.6 * B[0, 0] / abs(B[0, 1]))
    assert path.complete and not path.events([lcpfric.stepping.EventKind.JUMP,
                                               lcpfric.stepping.EventKind.BRANCHING])

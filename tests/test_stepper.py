"""The sensitivity stepper against independent fine-increment paths (docs/formulation.md §5)."""

import dataclasses

import numpy as np
import pytest
from brute import brute, independent_status

import lcpfric
from lcpfric import springs
from lcpfric.errors import InputError, SolveFailed
from lcpfric.layout import NodeStatus
from lcpfric.solution import BackendResult, Status
from lcpfric.stepping import follow
from lcpfric.stepping.loads import LoadHistory
from lcpfric.stepping.path import EventKind
from lcpfric.testing import complementary_bases

CYCLE = LoadHistory([0, 1, -1, 1])  # loading, unloading through zero, reloading


# ------------------------------------------------------------ an independent reference path
def _status(prob, sol, h):
    return independent_status(prob, sol, h, 1e-2)


class Reference:
    """Events by bisection on fine-increment paths, using only ``problem.lcp``,
    ``problem.advance`` and ``lcpfric.solve`` (no stepper, no sensitivity)."""

    def __init__(self, prob, backend="lemke", n_fine=16):
        self.prob, self.backend, self.n_fine = prob, backend, n_fine
        self.warm = None

    def solve(self, lcp):
        # δ-increments move the solution by ≈ 1e-9; the certificate is absolute at this
        # scale (it divides by max(1, ‖r‖)), so ask for 1e-12, below the slip threshold
        sol = lcpfric.solve(lcp, self.backend, warm_start=self.warm, tol=1e-12)
        if not sol.found:
            sol = lcpfric.solve(lcp, self.backend, tol=1e-12)
        assert sol.found
        self.warm = sol if self.backend == "lemke" else None
        return sol

    def to(self, state, lam):
        if lam == state.load:
            return state
        return self.prob.advance(state, self.solve(self.prob.lcp(state, lam)), lam)

    def after(self, state, lam, sgn, delta):
        """The status just after ``lam`` (a δ-increment from the state at ``lam``)."""
        s = self.to(state, lam)
        return _status(self.prob, self.solve(self.prob.lcp(s, lam + sgn * delta)), delta)

    def events(self, history):
        prob = self.prob
        state = prob.advance(None, self.solve(prob.lcp(None, history.start)), history.start)
        out = []
        for a, b in history.segments:
            sgn, amp = np.sign(b - a), max(abs(a), abs(b))
            delta, width = 1e-9 * amp, 1e-12 * amp
            lam = a
            cur = self.after(state, lam, sgn, delta)
            for nxt in a + (b - a) * np.arange(1, self.n_fine + 1) / self.n_fine:
                st = self.after(state, nxt, sgn, delta)
                while st != cur:  # an event in (lam, nxt]: bisect on the status after λ
                    lo, hi = lam, nxt
                    while abs(hi - lo) > width:
                        mid = 0.5 * (lo + hi)
                        if self.after(state, mid, sgn, delta) == cur:
                            lo = mid
                        else:
                            hi = mid
                    # the δ-increment from λ sees the new status once it reaches past the
                    # event (opens, closes, stick → slip): the event is at hi + δ
                    ev = hi + sgn * delta
                    state, lam = self.to(state, ev), ev
                    new = self.after(state, lam, sgn, delta)
                    out.append((ev, tuple(i for i in range(prob.k) if new[i] != cur[i])))
                    cur = new
                    st = self.after(state, nxt, sgn, delta)
                state, lam, cur = self.to(state, nxt), nxt, st
        return out


PROBLEMS = {
    "one_node": (springs.one_node(), brute),
    "two_nodes": (springs.two_nodes(), brute),
    "three_nodes": (springs.three_nodes(), "lemke"),
    "chain20": (springs.chain(20, seed=1), "lemke"),
}


@pytest.fixture(scope="module", params=list(PROBLEMS))
def case(request):
    prob, ref_backend = PROBLEMS[request.param]
    path = follow(prob, CYCLE)
    ref = Reference(prob, ref_backend).events(CYCLE)
    return request.param, prob, path, ref


def test_event_loads_equal_bisection_on_fine_paths(case):
    name, prob, path, ref = case
    got = [(s.load, e.nodes) for s, e in path.events([EventKind.STATUS_CHANGE])]
    assert len(got) == len(ref) >= 3  # every model sees several events over the cycle
    err = max(abs(g[0] - r[0]) for g, r in zip(got, ref, strict=True))
    # relative to the load amplitude 1: the bisection is carried to 1e-12 and the
    # sensitivity load is exact up to round-off; 1e-8 is the bound
    assert err <= 1e-8, f"{name}: worst event-load error {err:.2e}"
    assert [set(g[1]) for g in got] == [set(r[1]) for r in ref]


def test_each_step_is_one_status_change_or_a_segment_end(case):
    _, prob, path, _ = case
    assert path.complete
    assert path.steps[0].event.kind is EventKind.PRELOAD
    for s in path.steps[1:]:
        assert s.event.kind in (EventKind.STATUS_CHANGE, EventKind.SEGMENT_END)
        if s.event.kind is EventKind.STATUS_CHANGE:
            assert len(s.event.changes) == 1 and s.event.predicted, s
    ends = [s.load for s in path.steps if s.event.kind is EventKind.SEGMENT_END]
    assert ends == [1.0, -1.0, 1.0]


def test_tidy_frame_and_status_table(case):
    _, prob, path, _ = case
    df = path.to_frame()
    assert len(df) == len(path.steps) * prob.k
    assert {"step", "load", "node", "status", "P", "S_T", "D_n", "slip", "event"} <= set(df)
    st = path.status()
    assert st.shape == (len(path.steps), prob.k)
    assert set(st.values.ravel()) <= {x.value for x in NodeStatus}
    # the tidy table carries the same totals as the steps
    last = df[df.step == path.steps[-1].index].sort_values("node")
    assert np.array_equal(last.P.to_numpy(), path.steps[-1].P)


def test_rigid_body_problem_one_event_per_step_and_equilibrium():
    prob = springs.block(9)
    path = follow(prob, CYCLE)
    kinds = [s.event.kind for s in path.steps[1:]]
    assert kinds.count(EventKind.STATUS_CHANGE) >= 6 and kinds.count(EventKind.SEGMENT_END) == 3
    assert all(len(s.event.changes) == 1 and s.event.predicted for s in path.steps[1:]
               if s.event.kind is EventKind.STATUS_CHANGE)
    for s in path.steps:
        lam = s.load
        # ΣP = N and ΣS_T = −λQ (springs.block): the rigid-body rows of eq. (43)
        assert s.P.sum() == pytest.approx(3.0, abs=1e-12)  # round-off on sums of order 1
        assert s.S_T.sum() == pytest.approx(-0.9 * lam, abs=1e-12)
        assert np.all(np.abs(s.S_T) <= prob.mu * s.P + 1e-12)  # inside the cone


# ------------------------------------------------------------ fixed increments
def _error(fixed, exact):
    """Largest deviation of P, S_T and slip at the fixed path's steps from the exact path."""
    err = 0.0
    for s in fixed.steps[1:]:
        ref = exact.at_time(s.time)
        for nm in ("P", "S_T", "slip"):
            scale = max(1.0, np.max(np.abs(ref[nm])))
            err = max(err, np.max(np.abs(getattr(s, nm) - ref[nm])) / scale)
    return err


def test_fixed_increments_converge_to_the_sensitivity_path():
    # node 1 starts open and is pushed shut at λ = 0.4 while node 0 is still stuck; node 0
    # starts slipping just after (λ ≈ 0.42). An increment that spans both lets node 1's
    # free tangential motion before closing count as frictional slip: the order matters.
    prob = springs.two_nodes(gaps=(0.0, 0.2), push=(0.0, 1.0), press=(1.0, 0.0),
                             pull=(1.0, -0.3))
    exact = follow(prob, CYCLE)
    table = {n: _error(follow(prob, CYCLE, strategy="fixed", increments=n), exact)
             for n in (1, 4, 16, 64, 256)}
    print("\nfixed increments per segment -> max relative error vs the sensitivity path")
    for n, e in table.items():
        print(f"  {n:4d}  {e:.3e}")
    errs = list(table.values())
    assert all(b < a for a, b in zip(errs[1:-1], errs[2:], strict=True))  # shrinks with n
    assert table[256] < 0.02 * table[4]  # about first order: 64× finer, ≥ 50× smaller
    assert table[1] > 0.05  # one increment per segment loses the path visibly


def test_fixed_strategy_records_observed_changes_only():
    path = follow(springs.two_nodes(), CYCLE, strategy="fixed", increments=8)
    assert len(path.steps) == 1 + 3 * 8
    assert all(not c.predicted for s in path.steps for c in s.event.changes)


# ------------------------------------------------------------ backends
@pytest.mark.parametrize("name", ["three_nodes", "block9"])
def test_every_backend_drives_the_stepper(backend, name):
    prob = {"three_nodes": springs.three_nodes(), "block9": springs.block(9)}[name]
    lemke = follow(prob, CYCLE)
    opts = {} if backend == "lemke" else {"accuracy": "high"}
    # QP fixed points stall above ~1e-7 at their default inner accuracy: certify at 1e-6
    other = follow(prob, CYCLE, backend=backend, tol=1e-6, on_failure="record", **opts)
    assert other.complete, other.failure
    a = np.array([s.load for s, _ in lemke.events([EventKind.STATUS_CHANGE])])
    b = np.array([s.load for s, _ in other.events([EventKind.STATUS_CHANGE])])
    assert a.shape == b.shape
    diff = np.max(np.abs(a - b))
    print(f"\n{name} {backend}: {len(b)} events, max |λ - λ_lemke| = {diff:.2e}")
    # the loads come from the ratio test on the identified basis, in exact linear algebra:
    # a backend that identifies the same basis gives the same loads up to round-off
    assert diff <= 1e-9


def test_a_callable_backend_drives_the_stepper():
    prob = springs.three_nodes()
    a = follow(prob, CYCLE).loads
    b = follow(prob, CYCLE, backend=brute).loads
    assert np.allclose(a, b, rtol=0, atol=1e-12)  # both exact up to round-off


# ------------------------------------------------------------ where the path breaks
def test_jump_above_critical_friction_and_none_below():
    B = springs.one_node(k_s=3.0).B
    mu_c = B[0, 0] / abs(B[0, 1])  # slip-: normal flexibility B_nn + μ B_nt vanishes
    breaks = (EventKind.JUMP, EventKind.BRANCHING, EventKind.SINGULAR_BASIS)
    above = follow(springs.one_node(k_s=3.0, mu=1.5 * mu_c, pull=(1.0, -1.0)), CYCLE)
    found = above.events(breaks)
    assert found and all(e.kind is EventKind.JUMP and e.nodes == (0,) for _, e in found)
    below = follow(springs.one_node(k_s=3.0, mu=0.6 * mu_c, pull=(1.0, -1.0)), CYCLE)
    assert below.complete and not below.events(breaks)
    stopped = follow(springs.one_node(k_s=3.0, mu=1.5 * mu_c, pull=(1.0, -1.0)), CYCLE,
                     on_breakdown="stop")
    assert not stopped.complete and stopped.stopped.kind is EventKind.JUMP
    assert stopped.steps[-1].load == pytest.approx(found[0][0].load - found[0][0].increment,
                                                   abs=1e-12)  # stops where it was found


def _solutions_near(prob, state, lam, eps):
    """Distances / eps from the state to every solution of the increment LCP at lam
    (enumerated: an independent count of the branches)."""
    lcp = prob.lcp(state, lam)
    now = np.concatenate([state.P, state.S_T, state.gap])
    out = []
    for b, x in complementary_bases(lcp):
        if x.min() >= -1e-13:
            f = prob.forces(lcp.point_from_basis(b, x))
            out.append(np.max(np.abs(np.concatenate([f.P, f.S_T, f.D_n]) - now)) / eps)
    return out


def test_branching_above_critical_friction_and_none_below():
    """A node touching the obstacle with no force (grazing), pushed in and pulled: above
    μ_c it can stay open, stick or slip — three branches of the rate problem."""
    B = springs.one_node(k_s=3.0).B
    mu_c = B[0, 0] / abs(B[0, 1])
    kw = dict(k_s=3.0, pull=(-0.5, -1.0), gap=0.0, press=0.0)
    prob = springs.one_node(mu=1.5 * mu_c, **kw)
    path = follow(prob, CYCLE)
    found = path.events([EventKind.BRANCHING])
    assert found and found[0][1].nodes == (0,) and "3 solutions" in found[0][1].message
    step = found[0][0]
    prev = path.steps[step.index - 1]
    state = lcpfric.problem.ContactState(prev.load, prev.P, prev.S_T, prev.D_n, prev.slip, prev.q)
    eps = 1e-6
    near = [d for d in _solutions_near(prob, state, prev.load + eps, eps) if d < 10]
    assert len(near) == 3  # independent: three increment solutions within O(ε) of the state
    below = follow(springs.one_node(mu=0.6 * mu_c, **kw), CYCLE)
    assert below.complete and not below.events([EventKind.BRANCHING, EventKind.JUMP])
    # the same grazing state (no force, zero gap) has one branch below μ_c
    near = [d for d in _solutions_near(below.problem, state, prev.load + eps, eps) if d < 10]
    assert len(near) == 1


# ------------------------------------------------------------ failures
def _failing_after(n):
    calls = {"n": 0}

    def backend(lcp, *, tol, max_iter=None, warm_start=None):
        calls["n"] += 1
        if calls["n"] > n:
            return BackendResult(w=np.zeros(lcp.n), status=Status.ITERATION_LIMIT)
        return brute(lcp, tol=tol)

    return backend


def test_failure_raises_naming_step_and_load():
    with pytest.raises(SolveFailed, match=r"step 3: the solve at λ = [-0-9.e]+ failed") as exc:
        follow(springs.two_nodes(), CYCLE, backend=_failing_after(3))
    assert len(exc.value.path.steps) == 3  # nothing computed before the failure is lost
    assert exc.value.solution is not None and not exc.value.solution.found


def test_failure_recorded_returns_the_partial_path():
    path = follow(springs.two_nodes(), CYCLE, backend=_failing_after(3), on_failure="record")
    assert not path.complete and path.failure.step == 3
    # the same event loads up to round-off (the failing wrapper carries no factorization, so
    # its basic values come from an LU of C instead of Lemke's K⁻¹)
    np.testing.assert_allclose([s.load for s in path.steps],
                               follow(springs.two_nodes(), CYCLE).loads[:3], rtol=0, atol=1e-12)


@pytest.mark.parametrize("kwargs, field", [
    (dict(first_increment=0.0), "first_increment"),
    (dict(first_increment=-0.1), "first_increment"),
    (dict(strategy="adaptive"), "strategy"),
    (dict(on_failure="ignore"), "on_failure"),
    (dict(strategy="fixed", increments=0), "increments"),
    (dict(max_steps=0), "max_steps"),
    (dict(max_steps=2.5), "max_steps"),
])
def test_bad_arguments(kwargs, field):
    with pytest.raises(InputError, match=field):
        follow(springs.one_node(), CYCLE, **kwargs)


@pytest.mark.parametrize("history, field", [([], "values"), ([0.5], "values")])
def test_bad_history(history, field):
    with pytest.raises(InputError, match=field):
        follow(springs.one_node(), history)


def test_non_monotone_pseudo_time_is_rejected():
    with pytest.raises(InputError, match="times"):
        follow(springs.one_node(), LoadHistory([0, 1, -1], times=[0, 2, 1]))


def test_preload_step_is_the_direct_solve():
    prob = springs.three_nodes()
    path = follow(prob, LoadHistory([0.2, 1]))
    f = prob.forces(lcpfric.solve(prob.lcp(None, 0.2)))
    assert np.allclose(path.steps[0].P, f.P, atol=1e-14)  # the same solve: round-off only
    assert path.steps[0].load == 0.2


# ------------------------------------------------------------ predicted bases
@pytest.mark.parametrize("name", ["chain20", "block9", "random_m1"])
def test_predicted_bases_give_the_trial_solves_path(name):
    prob = {"chain20": springs.chain(20, seed=1), "block9": springs.block(9),
            "random_m1": _random_cycle_problem()}[name]
    fast = follow(prob, CYCLE)  # Lemke: predicted by default
    slow = follow(prob, CYCLE, predict=False)
    assert fast.complete and slow.complete
    assert [s.event.kind for s in fast.steps] == [s.event.kind for s in slow.steps]
    assert [s.status for s in fast.steps] == [s.status for s in slow.steps]
    # both are exact breakpoints of the same path; only the factorizations differ
    assert np.max(np.abs(fast.loads - slow.loads)) <= 1e-10
    # the prediction held: the backend was called for the preload and at most once per
    # segment (a reversal no guess covers), not at every step as with trial solves
    assert sum(s.solves for s in fast.steps) <= 1 + len(CYCLE.segments)
    assert sum(s.solves for s in slow.steps) >= len(slow.steps)
    sources = [s.basis_source for s in fast.steps[1:]]
    assert sources.count("trial solve") <= len(CYCLE.segments)
    assert sources.count("pivot") >= len(sources) - 2 * len(CYCLE.segments)
    assert {s.basis_source for s in slow.steps[1:]} <= {"trial solve", "rate problem"}


def _random_cycle_problem():
    from lcpfric.testing import random_friction_problem

    p = random_friction_problem(15, 0.4, m=1, seed=5)
    rng = np.random.default_rng(5)
    return dataclasses.replace(p, dF_t=rng.uniform(0.5, 1.0, p.k) * 0.3,
                               dHF=np.array([0.0]))


@pytest.mark.parametrize("predict", [True, False])
def test_a_path_longer_than_max_steps_is_recorded_as_a_failure(predict):
    prob = springs.chain(20, seed=1)  # 58 steps over the cycle
    path = follow(prob, CYCLE, max_steps=10, on_failure="record", predict=predict)
    assert not path.complete and "more than 10 steps" in path.failure.message
    assert 10 <= len(path.steps) <= 12  # the steps made before it are kept
    full = follow(prob, CYCLE, predict=predict)
    assert np.array_equal(path.loads, full.loads[:len(path.steps)])


def test_prediction_follows_the_declared_capability_not_the_name():
    """The stepper predicts each step's basis for a backend that declares it returns a
    complementary basis, whatever its name: the same Lemke under another name predicts
    only when it carries that declaration, and then takes the same path."""
    import lcpfric.backends.lemke as lemke_module
    from lcpfric.backends import capabilities

    def plain(lcp, **kw):
        return lemke_module.solve(lcp, **kw)

    def declared(lcp, **kw):
        return lemke_module.solve(lcp, **kw)

    declared.capabilities = capabilities("lemke")
    prob = springs.three_nodes()
    by_name = follow(prob, CYCLE)
    undeclared = follow(prob, CYCLE, backend=plain)
    with_caps = follow(prob, CYCLE, backend=declared)
    assert by_name.complete and undeclared.complete and with_caps.complete
    assert "pivot" not in {s.basis_source for s in undeclared.steps}
    assert [s.basis_source for s in with_caps.steps] == [s.basis_source for s in by_name.steps]
    assert "pivot" in {s.basis_source for s in with_caps.steps}
    # the same events either way (a prediction only saves solves)
    assert [s.status for s in undeclared.steps] == [s.status for s in by_name.steps]
    np.testing.assert_allclose(undeclared.loads, by_name.loads, rtol=0, atol=1e-10)


def test_tolerances_record_reaches_the_stepper_and_is_checked():
    """``follow(tolerances=...)`` is what the steps use: with the rate problem capped at one
    status combination it is skipped (``rate_solutions == -1``) where the default enumerates
    it, and the path is the same (the trial solves find the bases instead); bad records are
    refused with a typed error naming the field."""
    from lcpfric.stepping import Tolerances

    prob = springs.three_nodes()
    default = follow(prob, CYCLE)
    capped = follow(prob, CYCLE, tolerances=Tolerances(max_combinations=1))
    assert default.complete and capped.complete
    skipped = [s.rate_solutions for s in capped.steps].count(-1)
    assert skipped > [s.rate_solutions for s in default.steps].count(-1)
    assert [s.status for s in capped.steps] == [s.status for s in default.steps]
    np.testing.assert_allclose(capped.loads, default.loads, rtol=0, atol=1e-10)
    with pytest.raises(InputError, match="tolerances.zero"):
        Tolerances(zero=0.0)
    with pytest.raises(InputError, match="tolerances"):
        follow(prob, CYCLE, tolerances={"zero": 1e-9})


def test_the_caller_chooses_the_branch():
    """The grazing node above μ_c (the test above) has three branches: open, stick, slip.
    ``on_branching`` receives them and the path follows the one it names; None keeps the
    default (the backend's solution at a trial increment); a bad answer is named."""
    B = springs.one_node(k_s=3.0).B
    mu_c = B[0, 0] / abs(B[0, 1])
    prob = springs.one_node(mu=1.5 * mu_c, k_s=3.0, pull=(-0.5, -1.0), gap=0.0, press=0.0)
    seen = []

    def pick(j):
        def choose(options):
            seen.append(options)
            return j
        return choose

    default = follow(prob, CYCLE)
    (step0, _), *_ = default.events([EventKind.BRANCHING])
    for j in range(3):
        path = follow(prob, CYCLE, on_branching=pick(j))
        (step, _), *_ = path.events([EventKind.BRANCHING])
        options = seen[-1]
        assert len(options) == 3 and len({o for o in options}) == 3
        assert path.steps[step.index].status == options[j]  # the branch asked for
        assert path.complete
    kept = follow(prob, CYCLE, on_branching=lambda options: None)
    assert [s.status for s in kept.steps] == [s.status for s in default.steps]
    with pytest.raises(lcpfric.InputError, match="on_branching"):
        follow(prob, CYCLE, on_branching=lambda options: 7)
    with pytest.raises(lcpfric.InputError, match="on_branching"):
        follow(prob, CYCLE, on_branching="first")

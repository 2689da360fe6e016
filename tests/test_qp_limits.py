"""QP backends: time and work limits, the best point, invariance to units, native options.

Every check of an answer is computed here from the problem's data (forces mapped by hand,
finite values, elapsed wall time); ``sol.found`` alone is never trusted.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import pytest

import lcpfric
from lcpfric import LCP, InputError, Status
from lcpfric.backends.qp import InnerResult, Tresca, solve_with
from lcpfric.testing import random_friction_problem

FAILED = {Status.ITERATION_LIMIT, Status.NOT_CONVERGED, Status.TIME_LIMIT, Status.INFEASIBLE,
          Status.NUMERICAL_ERROR, Status.NONCONVEX}


def forces(prob, sol) -> np.ndarray:
    f = prob.forces(sol)
    return np.concatenate([f.P, f.S_T])


def finite_point(sol) -> bool:
    return bool(np.all(np.isfinite(sol.w)) and np.all(np.isfinite(sol.z)))


# --------------------------------------------------------------------------- time limit
@pytest.fixture(scope="module")
def slow_problem():
    """Needs 4 QPs with every QP backend (measured: the first, all-stick Tresca QP leaves
    the slipping nodes wrong), so a limit that allows one QP must stop the fixed point."""
    return random_friction_problem(60, 0.5, m=1, seed=3)


def test_tiny_time_limit_stops_at_once_with_a_finite_best_point(qp_backend, slow_problem,
                                                                 tolerance):
    prob = slow_problem
    opts = tolerance.options()
    t = tolerance.solve
    full = lcpfric.solve(prob, qp_backend, tol=t, time_limit=math.inf, **opts)
    assert full.iterations["outer"] >= 2  # the problem takes more than one QP
    t0 = time.perf_counter()
    sol = lcpfric.solve(prob, qp_backend, tol=t, time_limit=1e-3, **opts)
    elapsed = time.perf_counter() - t0
    print(f"\n{qp_backend}: {sol.status} in {elapsed:.3f} s, outer {sol.iterations['outer']} "
          f"(unlimited: {full.iterations['outer']}); {sol.message[:80]}")
    assert sol.status is Status.TIME_LIMIT
    assert sol.iterations["outer"] == 1  # the deadline stopped it after its first QP
    assert finite_point(sol) and sol.w.shape == (prob.lcp().n,)
    # a cold setup and one QP measured ≤ 0.06 s here (cvxpy, with its canonicalization; the
    # native solvers ≤ 0.011 s); 1 s leaves 18× for a loaded machine
    assert elapsed <= 1e-3 + 1.0


class _Scripted:
    """A fake inner solver: the QP answers of ``script`` in turn, recording the time it is
    given each time (the driver's contract with every inner solver)."""

    def __init__(self, script, pause=0.0):
        self.script, self.pause, self.calls, self.given = list(script), pause, 0, []

    def update(self, **vectors):
        pass

    def solve(self, time_limit=math.inf):
        self.given.append(time_limit)
        time.sleep(self.pause)
        x, y, status = self.script[min(self.calls, len(self.script) - 1)]
        self.calls += 1
        return InnerResult(x=x, y=y, status=status, native=str(status), iterations=1)


def _drive(lcp, inner, **kw):
    return solve_with(lambda qp, eps, mi: inner, lcp, backend="scripted", tol=1e-10,
                      max_iter=None, warm_start=None, formulation="tresca", accuracy=None,
                      polish=False, **kw)


def test_each_inner_solve_gets_the_time_left_and_the_deadline_stops_the_loop():
    prob = random_friction_problem(6, 0.5, m=0, seed=2)
    lcp = prob.lcp()
    x = np.zeros(2 * prob.k)  # F = 0: never a solution here (the loads press the nodes)
    inner = _Scripted([(x, np.zeros(0), Status.SOLVED)], pause=0.05)
    limit = 0.18
    t0 = time.perf_counter()
    res = _drive(lcp, inner, time_limit=limit, outer_max_iter=50)
    elapsed = time.perf_counter() - t0
    assert res.status is Status.TIME_LIMIT
    # 0.05 s per QP: the 4th starts at ≈ 0.15 s and ends past the deadline, the 5th never
    # starts (sleep() only overshoots, by < 10 ms normally: ±1 QP allowed)
    assert 3 <= inner.calls <= 5
    g = inner.given
    assert all(a > b for a, b in zip(g, g[1:], strict=False))  # less and less time left
    assert g[0] <= limit and all(0 < v <= limit for v in g)
    assert elapsed <= limit + 0.05 + 0.1  # one QP past the deadline, 0.1 s of slack
    inner2 = _Scripted([(x, np.zeros(0), Status.SOLVED)])
    _drive(lcp, inner2, time_limit=math.inf, outer_max_iter=3)
    assert inner2.given == [math.inf] * 3  # no limit: the solvers are told none


def test_a_failed_run_returns_its_best_iterate_not_its_last():
    """Scripted iterates: QP 1 near the solution, QP 2 far from it, QP 3 fails. The answer
    must be QP 1's forces (the smallest certificate measure), mapped back exactly."""
    prob = random_friction_problem(6, 0.5, m=0, seed=2)
    lcp = prob.lcp()
    ref = lcpfric.solve(lcp, "lemke")
    assert ref.found
    f = Tresca(lcp).scales.force  # the QP's force unit: x = F / f
    F = forces(prob, ref)
    good = F / f * (1 + 1e-4)  # 1e-4 relative off the solution
    bad = F / f * 1.5
    inner = _Scripted([(good, np.zeros(0), Status.SOLVED), (bad, np.zeros(0), Status.SOLVED),
                       (bad, np.zeros(0), Status.NOT_CONVERGED)])
    res = _drive(lcp, inner, time_limit=math.inf, outer_max_iter=10)
    assert inner.calls == 3 and res.status is Status.NOT_CONVERGED
    got = forces(prob, (res.w, res.z))
    # the first iterate's point, forces f·x (P ≥ 0 and no slip bound yet: nothing clipped)
    assert np.max(np.abs(got - f * good)) <= 1e-14 * np.max(np.abs(F))
    mine = lcp.residuals(res.w, res.z).relative
    other = Tresca(lcp).point(bad, np.zeros(0))
    assert mine < lcp.residuals(*other).relative


# --------------------------------------------------------------------------- work limit
@pytest.fixture(scope="module")
def fc2d_00727():
    from lcpfric.io import data_dir, read_siconos

    path = data_dir() / "fc2d" / "FrictionContactProblem00727.dat"
    if not path.exists():
        pytest.skip(f"Siconos fc2d data not found in {path.parent}")
    return read_siconos(path)


def _check_failed_cleanly(prob, sol, elapsed, bound):
    print(f"\n{sol.backend}: {sol.status} in {elapsed:.2f} s, {sol.iterations}; "
          f"{sol.message[:90]}")
    assert sol.status in FAILED or sol.found
    if not sol.found:
        assert sol.message  # says what stopped it
    assert finite_point(sol)
    assert elapsed <= bound


def test_proxqp_on_00727_stops_in_seconds(fc2d_00727):
    """The first Tresca QP of 00727 (all stick) is unbounded below (B is singular:
    λ_min = −5e-8 against λ_max = 3.5): ProxQP's native limits (10⁴ × 1500 Newton steps)
    let it diverge for hours. With MAX_ITER = MAX_ITER_IN = 100 it stops at its iteration
    limit in 0.3 s (measured), with the default time limit (12.4 s at n = 1101)."""
    from lcpfric.backends.proxqp import MAX_ITER, MAX_ITER_IN

    t0 = time.perf_counter()
    sol = lcpfric.solve(fc2d_00727, "proxqp")
    elapsed = time.perf_counter() - t0
    # the work limits allow MAX_ITER·(MAX_ITER_IN + 1) = 10 100 Newton steps (≈ 22 s at the
    # 2.2 ms per step measured at this size), which the 12.4 s time limit cuts short; it
    # stops at its iteration limit after 126 steps, 0.3 s: 9 s is 30× that, and a run that
    # reached either limit instead fails
    assert MAX_ITER * (MAX_ITER_IN + 1) <= 10_100
    _check_failed_cleanly(fc2d_00727, sol, elapsed, bound=9.0)
    assert not sol.found and sol.status is Status.ITERATION_LIMIT


def test_proxqp_splits_a_qp_to_fit_the_time_left(fc2d_00727):
    """ProxQP has no time limit: the backend runs a QP in chunks of outer iterations that
    fit the time left. The first QP of 00727 runs 0.3 s to its work limit (measured); with
    0.1 s left it must stop at the deadline, reporting TIME_LIMIT, with a finite iterate."""
    pytest.importorskip("proxsuite")
    from lcpfric.backends.proxqp import Inner

    lcp = fc2d_00727.lcp()
    form = Tresca(lcp)
    inner = Inner(form.qp(), 1e-10, None, {})
    t0 = time.perf_counter()
    res = inner.solve(time_limit=0.1)
    elapsed = time.perf_counter() - t0
    print(f"\n{res.status} after {elapsed:.2f} s, {res.iterations} Newton steps")
    assert res.status is Status.TIME_LIMIT
    assert np.all(np.isfinite(res.x))
    # the chunk that straddles the deadline: at most one outer iteration, ≤ 101 Newton steps
    # at 2.2 ms (measured at this size) ≈ 0.2 s, plus the first chunk's factorization
    # (measured: 0.10 s in all)
    assert elapsed <= 0.1 + 1.0


@pytest.mark.slow
def test_every_qp_backend_on_00727_returns_within_its_time_limit(qp_backend, fc2d_00727):
    """Measured with the default limit: every backend fails the first QP (dual infeasible,
    unbounded, iteration limit ...) in ≤ 0.9 s (``pytest --durations=0``)."""
    limit = 3.0
    t0 = time.perf_counter()
    sol = lcpfric.solve(fc2d_00727, qp_backend, time_limit=limit)
    elapsed = time.perf_counter() - t0
    # the limit, plus the cost of mapping and certifying one point (a whole failed Clarabel
    # solve takes 0.05 s at n = 1101) and the chunk ProxQP may run past the deadline (≈ 0.2 s,
    # above), with room
    _check_failed_cleanly(fc2d_00727, sol, elapsed, bound=limit + 5.0)


# --------------------------------------------------------------------------- units
FIELDS = ("B_nn", "B_nt", "B_tn", "B_tt", "mu", "beta", "F_n", "F_t", "A_n", "A_t", "HF",
          "dF_n", "dF_t", "dHF")
FLEX = ("B_nn", "B_nt", "B_tn", "B_tt")


def force_unit(prob, c):
    """The same problem with forces counted in a unit 1/c as large: F' = c F."""
    ch = {f: getattr(prob, f) / c for f in FLEX}
    ch.update(HF=prob.HF * c, dHF=prob.dHF * c)
    return dataclasses.replace(prob, **ch)


def length_unit(prob, l):
    """The same problem with lengths counted in a unit 1/l as large: D' = l D, F' = F
    (A unchanged, so q' = l q: exact for translations; for the rotation column of m = 2 it
    is the same LCP structure with q scaled, an exact solution map all the same)."""
    ch = {f: getattr(prob, f) * l for f in FLEX + ("beta", "F_n", "F_t", "dF_n", "dF_t")}
    return dataclasses.replace(prob, **ch)


CASES = [(4, 0.3, 0, 1), (5, 0.5, 1, 2), (6, 0.4, 2, 3), (5, 0.0, 1, 4)]
# the accepted agreement of the forces of a problem and its rescaled copy: tolerance.units
# (tests/tolerances.py says why, backend by backend)


@pytest.mark.parametrize("polish", [False, True], ids=["iterates", "polished"])
@pytest.mark.parametrize("case", CASES, ids=[f"k{c[0]}-mu{c[1]}-m{c[2]}" for c in CASES])
def test_answers_do_not_depend_on_units(qp_backend, case, polish, tolerance, request):
    k, mu, m, seed = case
    known = tolerance.known_failures.get(f"units k{k}-mu{mu}-m{m}")
    if known:
        request.applymarker(pytest.mark.xfail(strict=True, raises=AssertionError, reason=known))
    prob = random_friction_problem(k, mu, m=m, seed=seed)
    ref = lcpfric.solve(prob, "lemke")
    assert ref.found
    F_ref = forces(prob, ref)
    scale = float(np.max(np.abs(F_ref)))
    assert scale > 0
    form = "direct" if mu == 0 else "tresca"
    opts = tolerance.options(formulation=form, polish=polish)
    t = tolerance
    base = lcpfric.solve(prob, qp_backend, tol=t.solve, **opts)
    F0 = forces(prob, base)
    print(f"\n{qp_backend} base: found {base.found} {base.status}, forces off Lemke by "
          f"{np.max(np.abs(F0 - F_ref)) / scale:.1e}")
    near = np.max(np.abs(F0 - F_ref)) <= t.force * max(1.0, scale)
    if base.found:  # checked against Lemke by this test's own code, not by the flag alone
        assert near
    if tolerance.must_solve:  # a real answer (the invariance of a failure is not enough)
        assert near  # unpolished, OSQP's direct iterate can miss tol 1e-9 (9e-9 measured)
        assert base.found or not polish
    tol = tolerance.units
    for kind, make, unit in (("force", force_unit, lambda c: c), ("length", length_unit,
                                                                   lambda c: 1.0)):
        for c in (1e-8, 1e8):
            other = make(prob, c)
            sol = lcpfric.solve(other, qp_backend, tol=t.solve, **opts)
            F = forces(other, sol) / unit(c)
            err = float(np.max(np.abs(F - F0))) / scale
            print(f"\n{qp_backend} {kind} x{c:g}: found {sol.found} (base {base.found}), "
                  f"forces off by {err:.1e}")
            assert sol.found == base.found
            assert err <= tol


@pytest.mark.parametrize("a", [1e-8, 1e8])
def test_plain_lcp_direct_does_not_depend_on_units(qp_backend, a, tolerance):
    """A plain LCP (no structure): ``M a``, ``r a`` keep ``w``; ``r a`` alone scales it."""
    rng = np.random.default_rng(5)
    G = rng.standard_normal((6, 6))
    M = G @ G.T + 0.5 * np.eye(6)
    r = rng.standard_normal(6)
    opts = tolerance.options(polish=False)
    t = tolerance
    base = lcpfric.solve(LCP(M, r), qp_backend, tol=t.solve, **opts)
    w0 = base.w
    size = float(np.max(np.abs(w0)))
    assert size > 0 and np.all(np.isfinite(w0))
    tol = tolerance.units
    both = lcpfric.solve(LCP(M * a, r * a), qp_backend, tol=t.solve, **opts)
    rhs = lcpfric.solve(LCP(M, r * a), qp_backend, tol=t.solve, **opts)
    assert both.found == base.found == rhs.found
    assert np.max(np.abs(both.w - w0)) <= tol * size
    assert np.max(np.abs(rhs.w / a - w0)) <= tol * size


# --------------------------------------------------------------------------- native options
VALID = {  # one real setting of each solver, which must pass
    "osqp": dict(sigma=1e-6),
    "clarabel": dict(max_step_fraction=0.99),
    "proxqp": dict(mu_update_factor=0.1),
    "cvxpy": dict(verbose=False),
    "qpsolvers:clarabel": dict(max_step_fraction=0.99),
    "qpsolvers:highs": dict(presolve="on"),
    "qpsolvers:osqp": dict(sigma=1e-6),
    "qpsolvers:proxqp": dict(compute_preconditioner=True),
    "qpsolvers:scs": dict(acceleration_lookback=10),
}
LISTED = {"osqp": "eps_abs", "clarabel": "tol_gap_abs", "proxqp": "max_iter_in",
          "cvxpy": "tol_gap_abs", "qpsolvers:clarabel": "tol_gap_abs",
          "qpsolvers:osqp": "eps_abs", "qpsolvers:proxqp": "eps_abs",
          "qpsolvers:scs": "time_limit_secs"}  # a valid name the error message must list


def test_unknown_native_option_is_an_input_error_naming_it(qp_backend, tolerance):
    prob = random_friction_problem(4, 0.3, seed=1)
    with pytest.raises(InputError) as info:
        lcpfric.solve(prob, qp_backend, foo_bar=1)
    msg = str(info.value)
    assert qp_backend in msg and "foo_bar" in msg
    if qp_backend in LISTED:
        assert LISTED[qp_backend] in msg
    if qp_backend in VALID:  # a real setting still goes through, and the solve is right
        sol = lcpfric.solve(prob, qp_backend, tol=tolerance.solve,
                            **tolerance.options(), **VALID[qp_backend])
        ref = lcpfric.solve(prob, "lemke")
        if sol.found:
            assert np.max(np.abs(forces(prob, sol) - forces(prob, ref))) <= \
                tolerance.force * max(1.0, np.max(np.abs(forces(prob, ref))))
        assert sol.found or not tolerance.must_solve


@pytest.mark.parametrize("solver, good, bad", [
    ("OSQP", dict(sigma=1e-6), dict(tol_gap_abs=1e-8)),  # a Clarabel name is not OSQP's
    ("SCS", dict(acceleration_lookback=10), dict(eps_duality_gap_abs=1e-8)),
    ("CLARABEL", dict(max_step_fraction=0.99), dict(eps_abs=1e-8)),
])
def test_cvxpy_checks_the_options_of_the_solver_it_calls(solver, good, bad):
    pytest.importorskip("cvxpy")
    if "cvxpy" not in lcpfric.available_backends():
        pytest.skip("cvxpy backend not installed")
    import cvxpy as cp

    if solver not in cp.installed_solvers():
        pytest.skip(f"cvxpy has no {solver} here")
    prob = random_friction_problem(4, 0.3, seed=1)
    with pytest.raises(InputError, match=f"{next(iter(bad))}.*{solver}"):
        lcpfric.solve(prob, "cvxpy", solver=solver, **bad)
    sol = lcpfric.solve(prob, "cvxpy", solver=solver, **good, time_limit=30.0)
    assert finite_point(sol)


def test_scs_settings_list_matches_the_installed_scs():
    """SCS has no settings object to read: the list the backend checks against must be
    what the installed SCS accepts (each name passed to a tiny SCS instance)."""
    scs = pytest.importorskip("scs")
    import scipy.sparse as sp

    from lcpfric.backends.qpsolvers_ import SCS_SETTINGS

    values = dict(verbose=False, normalize=True, scale=0.1, adaptive_scale=True,
                  adaptive_diag_scale=True, rho_x=1e-6, max_iters=10, eps_abs=1e-4,
                  eps_rel=1e-4, eps_infeas=1e-7, alpha=1.5, time_limit_secs=0.0,
                  acceleration_lookback=10, acceleration_interval=10,
                  acceleration_type_1=False, acceleration_regularization=1e-8,
                  acceleration_relaxation=1.0, write_data_filename=None,
                  log_csv_filename=None, linear_solver="auto")
    assert set(values) == SCS_SETTINGS
    data = dict(P=sp.csc_matrix(np.eye(1)), A=sp.csc_matrix(np.eye(1)), b=np.ones(1),
                c=np.ones(1))
    for name, value in values.items():
        scs.SCS(dict(data), dict(l=1), **{"verbose": False, name: value})  # accepted
    with pytest.raises(TypeError):
        scs.SCS(dict(data), dict(l=1), verbose=False, foo_bar=1)  # what an unknown does


def test_cvxopt_settings_list_matches_the_installed_cvxopt():
    """CVXOPT reads its options from a dict and ignores unknown keys: the list the backend
    checks against must be the keys its QP solver (``coneqp``) reads."""
    pytest.importorskip("cvxopt")
    import inspect
    import re

    import cvxopt.coneprog

    from lcpfric.backends.native import CVXOPT_SETTINGS

    src = inspect.getsource(cvxopt.coneprog.coneqp)
    read = set(re.findall(r"options\[['\"](\w+)['\"]\]", src)) | set(
        re.findall(r"options\.get\(\s*['\"](\w+)['\"]", src))
    assert read - {"show_progress"} == CVXOPT_SETTINGS  # show_progress: qpsolvers' verbose

"""QP backends: the formulations of docs/formulation.md §4 against Lemke, and known traps."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import scipy.sparse

import lcpfric
from lcpfric import LCP, InputError, Status
from lcpfric.testing import enumerate_lcp, random_friction_problem


def forces(prob, sol) -> np.ndarray:
    f = prob.forces(sol)
    return np.concatenate([f.P, f.S_T])


def force_error(prob, sol, ref) -> float:
    a, b = forces(prob, sol), forces(prob, ref)
    return float(np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b))))


def coulomb_violation(prob, lcp, sol) -> float:
    """Coulomb's law checked from the forces alone, with B, A, μ of the problem and the
    LCP's r (not through M): gaps recomputed, then every condition of docs/formulation.md §1."""
    b = lcp.layout
    F = forces(prob, sol)
    q = sol.w[b.q_plus] - sol.w[b.q_minus]
    rF = np.concatenate([lcp.r[b.P], lcp.r[b.T_plus]])
    D = prob.B @ F + rF - np.concatenate([prob.A_n @ q, prob.A_t @ q])
    k = prob.k
    P, S, Dn, DT = F[:k], F[k:], D[:k], D[k:]
    scale = max(1.0, float(np.max(np.abs(F))), float(np.max(np.abs(D))))
    bad = [
        -P.min(), -Dn.min(), np.max(np.minimum(np.abs(P), np.abs(Dn))),  # P ⊥ D_n
        np.max(np.abs(S) - prob.mu * P),  # inside the cone
        np.max(np.minimum(np.abs(DT), np.abs(S + prob.mu * P * np.sign(DT)))),  # slip rule
    ]
    if prob.m:
        bad.append(np.max(np.abs(prob.A_n.T @ P + prob.A_t.T @ S + lcp.r[b.q_plus])))
    return float(max(bad)) / scale


def check(t, backend, prob, lcp, sol, ref, what=""):
    """Found ⇒ certified, Coulomb holds independently, forces match the reference.
    Not found ⇒ a clear failure status and a message or native status. ``t``: the
    backend's entry of the tolerance table (the ``tolerance`` fixture)."""
    print(f"\n{backend} {what}: {sol.status} natural={sol.residuals.natural:.2e} "
          f"it={sol.iterations} {sol.message[:70]}")
    if sol.found:
        assert sol.residuals.passes(t.solve)
        assert coulomb_violation(prob, lcp, sol) <= 10 * t.solve  # 10: the scaling differs
        assert force_error(prob, sol, ref) <= t.force
    else:
        assert sol.status is not Status.SOLVED
        assert sol.message or sol.extras.get("native_status")
    return sol.found


# --------------------------------------------------------------------------- μ = 0, direct
@pytest.mark.parametrize("m", [0, 1])
def test_mu0_direct_matches_enumeration(backend, m, tolerance):
    prob = random_friction_problem(4 if m == 0 else 3, 0.0, m=m, seed=3)
    lcp = prob.lcp()
    (w_ref, z_ref), = enumerate_lcp(lcp)  # μ = 0, B ≻ 0: the solution is unique
    ref = lcpfric.solution.Solution(w=w_ref, z=z_ref, found=True, status=Status.SOLVED,
                                    residuals=lcp.residuals(w_ref, z_ref))
    opts = tolerance.options(formulation="direct")  # none for Lemke
    sol = lcpfric.solve(lcp, backend, tol=tolerance.solve, **opts)
    found = check(tolerance, backend, prob, lcp, sol, ref, f"μ=0 m={m} direct")
    if tolerance.must_solve:
        assert found


def test_mu0_direct_matches_lemke_k20(qp_backend, tolerance):
    prob = random_friction_problem(20, 0.0, m=1, seed=4)
    lcp = prob.lcp()
    ref = lcpfric.solve(lcp, "lemke")
    sol = lcpfric.solve(lcp, qp_backend, tol=tolerance.solve,
                        **tolerance.options(formulation="direct"))
    found = check(tolerance, qp_backend, prob, lcp, sol, ref, "μ=0 k=20 direct")
    if tolerance.must_solve:
        assert found


# --------------------------------------------------------------------------- μ > 0
@pytest.mark.parametrize("m", [0, 1, 2])
@pytest.mark.parametrize("mu", [0.1, 0.3, 0.5, 1.0])
def test_random_friction(backend, mu, m, tolerance):
    prob = random_friction_problem(10, mu, m=m, seed=int(10 * mu) + m)
    lcp = prob.lcp()
    ref = lcpfric.solve(lcp, "lemke")
    assert ref.found
    sol = lcpfric.solve(lcp, backend, tol=tolerance.solve, **tolerance.options())
    found = check(tolerance, backend, prob, lcp, sol, ref, f"μ={mu} m={m}")
    if tolerance.must_solve:
        assert found


@pytest.mark.parametrize("formulation", ["tresca", "saxce"])
def test_both_fixed_points(qp_backend, formulation, tolerance):
    prob = random_friction_problem(12, 0.4, m=1, seed=7)
    lcp = prob.lcp()
    ref = lcpfric.solve(lcp, "lemke")
    sol = lcpfric.solve(lcp, qp_backend, tol=tolerance.solve,
                        **tolerance.options(formulation=formulation))
    found = check(tolerance, qp_backend, prob, lcp, sol, ref, formulation)
    assert sol.extras["formulation"] == formulation
    assert set(sol.iterations) == {"outer", "inner"} and set(sol.solve_time) >= {"setup", "solve"}
    if tolerance.must_solve:
        assert found


def test_increment_from_a_state_uses_the_lcps_r(qp_backend, tolerance):
    """The second increment's r depends on the state (ContactProblem.rhs): the QPs must
    be built from lcp.r, not from the problem's unloaded rhs."""
    prob = random_friction_problem(10, 0.3, m=0, seed=11)
    first = lcpfric.solve(prob.lcp(), "lemke")
    state = prob.advance(None, first, 0.0)
    prob2 = lcpfric.ContactProblem(**{f: getattr(prob, f) for f in (
        "B_nn", "B_nt", "B_tn", "B_tt", "mu", "beta", "F_n", "F_t")},
        dF_t=np.linspace(-0.3, 0.3, prob.k), dF_n=-0.05 * np.ones(prob.k))
    lcp = prob2.lcp(state, 1.0)
    assert not np.allclose(lcp.r, prob2.rhs())  # the state matters here
    ref = lcpfric.solve(lcp, "lemke")
    sol = lcpfric.solve(lcp, qp_backend, tol=tolerance.solve,
                        **tolerance.options())
    found = check(tolerance, qp_backend, prob2, lcp, sol, ref, "increment from a state")
    if tolerance.must_solve:
        assert found


# --------------------------------------------------------------------------- direct at μ > 0
@pytest.mark.parametrize("m", [0, 1])
def test_direct_at_mu_positive_never_passes_a_wrong_answer(qp_backend, m, tolerance):
    """The QP (45)–(47) is indefinite at μ > 0 (H = M + Mᵀ has a negative eigenvalue):
    every QP backend refuses it before its solver runs (Status.NONCONVEX, said so), and
    nothing it returns passes as found."""
    prob = random_friction_problem(10, 0.5, m=m, seed=5)
    lcp = prob.lcp()
    ref = lcpfric.solve(lcp, "lemke")
    sol = lcpfric.solve(lcp, qp_backend, tol=tolerance.solve, max_iter=5000,
                        **tolerance.options(formulation="direct", polish=False))
    print(f"\ndirect μ=0.5 m={m} {qp_backend}: {sol.status} "
          f"(native {sol.extras.get('native_status')}) natural={sol.residuals.natural:.2e} "
          f"wᵀz={float(sol.w @ sol.z):.2e}")
    check(tolerance, qp_backend, prob, lcp, sol, ref, "direct μ=0.5")
    H = lcp.M + lcp.M.T
    assert np.linalg.eigvalsh(H).min() < 0  # indefinite, checked here independently
    assert sol.status is Status.NONCONVEX and not sol.found
    assert sol.extras["native_status"] == "nonconvex Hessian"


# --------------------------------------------------------------------------- Siconos fc2d
def _siconos():
    from lcpfric.io import data_dir

    d = data_dir() / "fc2d"
    small = ["FC2D_SliderCrankLagrangian00000", "FrictionContactProblem00031",
             "FrictionContactProblem00071", "FrictionContactProblem00374",
             "FrictionContactProblem00394"]  # ≤ 89 contacts: fast enough for every backend
    return [n for n in small if (d / f"{n}.dat").exists()], d


SICONOS, SICONOS_DIR = _siconos()


@pytest.mark.skipif(not SICONOS, reason=f"Siconos fc2d data not found in {SICONOS_DIR}")
@pytest.mark.parametrize("name", SICONOS)
def test_siconos_fc2d(backend, name, tolerance):
    from lcpfric.io import read_siconos

    prob = read_siconos(SICONOS_DIR / f"{name}.dat")
    lcp = prob.lcp()
    ref = lcpfric.solve(lcp, "lemke")
    assert ref.found
    sol = lcpfric.solve(lcp, backend, tol=tolerance.solve,
                        **tolerance.options(outer_max_iter=100))
    if sol.found and np.linalg.eigvalsh(prob.B)[0] < 1e-8 * np.linalg.norm(prob.B, 2):
        # singular W (the slider-crank): the forces are not unique; Coulomb must still hold
        assert coulomb_violation(prob, lcp, sol) <= 10 * tolerance.solve
    else:
        check(tolerance, backend, prob, lcp, sol, ref, name)


# --------------------------------------------------------------------------- mapping, warm start
def test_mapping_satisfies_the_lcp_equation(qp_backend, tolerance):
    prob = random_friction_problem(8, 0.3, m=2, seed=2)
    lcp = prob.lcp()
    for form in ("tresca", "saxce"):
        sol = lcpfric.solve(lcp, qp_backend, tol=tolerance.solve,
                            **tolerance.options(formulation=form, polish=False))
        assert sol.extras["polished"] is False
        Mw = lcp.M @ sol.w
        # z is built from the structured quantities (D, T−, V±), not as M w + r: they agree
        # to rounding (a few ulps of the largest term)
        assert np.max(np.abs(sol.z - (Mw + lcp.r))) <= 1e-12 * max(1, np.max(np.abs(Mw)))


def test_warm_start_across_load_steps_reuses_the_solver(qp_backend, tolerance):
    prob = random_friction_problem(15, 0.3, m=1, seed=9)
    prob = lcpfric.ContactProblem(**{f: getattr(prob, f) for f in (
        "B_nn", "B_nt", "B_tn", "B_tt", "mu", "beta", "F_n", "F_t", "A_n", "A_t", "HF")},
        dF_t=0.05 * np.ones(prob.k), dHF=[-0.5])
    t = tolerance
    prev = lcpfric.solve(prob.lcp(None, 0.0), qp_backend, tol=t.solve, **tolerance.options())
    for load in (0.1, 0.2):
        lcp = prob.lcp(None, load)
        sol = lcpfric.solve(lcp, qp_backend, tol=t.solve, warm_start=prev,
                            **tolerance.options())
        ref = lcpfric.solve(lcp, "lemke")
        assert sol.extras["reused_solver"] is True
        if tolerance.must_solve:
            assert sol.found and force_error(prob, sol, ref) <= t.force
        prev = sol
    other = lcpfric.solve(random_friction_problem(15, 0.3, m=1, seed=10).lcp(), qp_backend,
                          tol=t.solve, warm_start=prev, **tolerance.options())
    assert other.extras["reused_solver"] is False  # another problem: a new solver


def test_bad_options():
    lcp = LCP(np.eye(2), [-1.0, 1.0])
    prob = random_friction_problem(3, 0.3)
    with pytest.raises(InputError, match="formulation"):
        lcpfric.solve(lcp, "osqp", formulation="tresca")  # a plain LCP has no structure
    with pytest.raises(InputError, match="formulation"):
        lcpfric.solve(prob.lcp(), "osqp", formulation="nope")
    with pytest.raises(InputError, match="accuracy"):
        lcpfric.solve(prob.lcp(), "osqp", accuracy="extreme")
    with pytest.raises(InputError, match="relax"):
        lcpfric.solve(prob.lcp(), "osqp", relax=1.5)


def test_plain_lcp_goes_direct():
    lcp = LCP(np.array([[2.0, 1.0], [1.0, 2.0]]), [-1.0, -1.0])  # w = (1/3, 1/3)
    sol = lcpfric.solve(lcp, "osqp", tol=1e-9)
    assert sol.found and sol.extras["formulation"] == "direct"
    assert np.allclose(sol.w, [1 / 3, 1 / 3], atol=1e-9)  # the certificate's tol


def test_relaxation_is_applied():
    prob = random_friction_problem(12, 1.0, m=0, seed=1)
    lcp = prob.lcp()
    full = lcpfric.solve(lcp, "proxqp", tol=1e-9, polish=False)
    half = lcpfric.solve(lcp, "proxqp", tol=1e-9, polish=False, relax=0.5)
    assert full.found and half.found
    # ω = 1/2 halves each correction: more outer iterations, the same fixed point
    assert half.iterations["outer"] > full.iterations["outer"]
    assert force_error(prob, half, full) <= 1e-7


# --------------------------------------------------------------------------- known traps
def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=60)


PROXQP_CRASH = """
    import numpy as np
    from proxsuite import proxqp
    m = proxqp.dense.QP(2, 0, 0, True)
    m.init(np.eye(2), -np.ones(2), None, None, None, None, None, np.zeros(2), np.ones(2))
    m.update(g=np.array([1.0, -2.0]))
    m.settings.initial_guess = proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
    m.solve()
    print(m.results.x)
"""


def test_proxqp_update_before_first_solve_is_guarded():
    pytest.importorskip("proxsuite")
    # the same sequence through the backend's inner solver, in a child process so that a
    # crash cannot take the test run down: update before any solve, then warm solves
    out = _run("""
        import json
        import numpy as np
        from lcpfric.backends.proxqp import Inner
        from lcpfric.backends.qp import QP
        z = np.zeros((0, 2))
        qp = QP(H=np.eye(2), g=-np.ones(2), A=z, b=np.zeros(0), C=z, l=np.zeros(0),
                u=np.zeros(0), lb=np.zeros(2), ub=np.ones(2))
        inner = Inner(qp, 1e-10, None, {})
        inner.update(g=np.array([1.0, -2.0]))
        r = inner.solve()
        inner.update(g=np.array([-3.0, 0.5]))
        r2 = inner.solve()
        print(json.dumps([r.x.tolist(), r2.x.tolist()]))
    """)
    assert out.returncode == 0, out.stderr
    x1, x2 = json.loads(out.stdout.strip().splitlines()[-1])
    # min ½|x|² + gᵀx on the box [0, 1]²: x = clip(−g, 0, 1)
    assert np.allclose(x1, [0.0, 1.0], atol=1e-8) and np.allclose(x2, [1.0, 0.0], atol=1e-8)


def test_proxqp_raw_trap_still_crashes_0_8():
    proxsuite = pytest.importorskip("proxsuite")
    if not proxsuite.__version__.startswith("0.8"):
        pytest.skip(f"the crash was measured on proxsuite 0.8; here {proxsuite.__version__}")
    out = _run(PROXQP_CRASH)
    assert out.returncode != 0  # SIGSEGV (−11) measured: the reason for the guard


def test_proxqp_warm_start_after_bound_updates_is_not_stale():
    """Tresca moves the bounds every iteration: each warm-started solve must equal a fresh
    solve of the same QP (check_duality_gap guards against a stale 'SOLVED' answer)."""
    pytest.importorskip("proxsuite")
    from lcpfric.backends.proxqp import Inner
    from lcpfric.backends.qp import Tresca

    lcp = random_friction_problem(10, 0.5, seed=3).lcp()
    form = Tresca(lcp)
    inner = Inner(form.qp(), 1e-11, None, {})
    assert inner.model.settings.check_duality_gap
    for _ in range(4):
        r = inner.solve()
        fresh = Inner(form.qp(), 1e-11, None, {}).solve()
        assert r.iterations > 0 or np.allclose(r.x, fresh.x, atol=1e-12)
        assert np.max(np.abs(r.x - fresh.x)) <= 1e-8  # both to eps 1e-11, B's cond ≤ 100
        form.advance(r.x, -r.y, 1.0)
        inner.update(**form.qp().vectors())


def test_clarabel_gets_the_upper_triangle():
    clarabel = pytest.importorskip("clarabel")
    import scipy.sparse as sp

    from lcpfric.backends.clarabel_ import Inner
    from lcpfric.backends.qp import Direct

    lcp = random_friction_problem(4, 0.0, m=0, seed=1).lcp()
    qp = Direct(lcp).qp()
    inner = Inner(qp, 1e-10, None, {})
    assert sp.tril(inner.P, -1).nnz == 0
    assert np.allclose((inner.P + sp.triu(inner.P, 1).T).toarray(), qp.H)  # triu(H) exactly
    # the trap itself: min ½xᵀPx − 1ᵀx, x ≥ 0 with P = [[2, 1], [1, 2]] has x = (1/3, 1/3);
    # given the full P Clarabel keeps only its upper triangle and still finds it, given the
    # lower triangle [[2, 0], [1, 2]] it reads diag(2, 2) and answers (1/2, 1/2)
    s = clarabel.DefaultSettings()
    s.verbose = False
    H = np.array([[2.0, 1.0], [1.0, 2.0]])
    A, b, cones = sp.csc_matrix(-np.eye(2)), np.zeros(2), [clarabel.NonnegativeConeT(2)]
    q = -np.ones(2)
    full = clarabel.DefaultSolver(sp.csc_matrix(H), q, A, b, cones, s).solve()
    lower = clarabel.DefaultSolver(sp.csc_matrix(np.tril(H)), q, A, b, cones, s).solve()
    assert np.allclose(full.x, [1 / 3, 1 / 3], atol=1e-7)  # Clarabel's default tol 1e-8
    assert np.allclose(lower.x, [1 / 2, 1 / 2], atol=1e-7)


def test_osqp_nonconvexity_escapes_qpsolvers_and_is_caught():
    osqp = pytest.importorskip("osqp")
    qpsolvers = pytest.importorskip("qpsolvers")
    if "osqp" not in qpsolvers.available_solvers:
        pytest.skip("qpsolvers does not see osqp here")
    from osqp.interface import OSQPException

    H = np.array([[0.0, 2.0], [2.0, 0.0]])  # the (P, D_T−) block of M + Mᵀ: indefinite
    # sparse, as qpsolvers wants it for OSQP (a dense one it converts, with a warning)
    prob = qpsolvers.Problem(scipy.sparse.csc_matrix(H), np.ones(2), lb=np.zeros(2))
    with pytest.raises(OSQPException):
        qpsolvers.solve_problem(prob, "osqp")
    assert osqp.__version__  # the trap as measured with the installed OSQP
    lcp = random_friction_problem(6, 0.5, seed=0).lcp()
    for name in ("qpsolvers:osqp", "osqp"):
        sol = lcpfric.solve(lcp, name, formulation="direct", polish=False)
        assert sol.status is Status.NONCONVEX and not sol.found


def test_no_load_is_solved_by_w_zero(qp_backend):
    """r ≥ 0 (here r = 0, an unloaded Example 1 LCP with its rigid-body rows): w = 0 is a
    solution, z = r ≥ 0 and wᵀz = 0, which every QP backend returns without a QP (a solver's
    round-off around zero has no scale to be judged against)."""
    from lcpfric.scenes.layer import layer

    lcp = layer().problem.lcp(None, 0.0)
    zero = lcpfric.LCP(lcp.M, np.zeros(lcp.n), layout=lcp.layout)
    sol = lcpfric.solve(zero, qp_backend)
    assert sol.found and sol.status is Status.SOLVED
    assert np.all(sol.w == 0.0) and np.all(lcp.M @ sol.w + zero.r >= 0)

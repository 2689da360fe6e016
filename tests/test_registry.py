import numpy as np
import pytest

import lcpfric
import lcpfric.backends
import lcpfric.testing
from lcpfric import LCP, BackendNotFound, InputError, Status, solve
from lcpfric.backends import BACKENDS, Entry
from lcpfric.solution import BackendResult

LCP1 = LCP(np.eye(2), [-1.0, 2.0])  # solution w = (1, 0), z = (0, 2)


def test_lemke_is_available_and_default():
    assert lcpfric.available_backends()[0] == "lemke"
    assert solve(LCP1).backend == "lemke"


def test_unknown_backend_lists_installed():
    with pytest.raises(BackendNotFound, match="'nope' is unknown; installed backends: \\['lemke'"):
        solve(LCP1, "nope")


def test_missing_backend_names_its_extra(monkeypatch):
    monkeypatch.setitem(BACKENDS, "fake", Entry("lcpfric.backends.lemke", ("no_such_mod_x",),
                                                "qp", "test"))
    assert "fake" not in lcpfric.available_backends()
    with pytest.raises(BackendNotFound, match=r"not installed.*pip install 'lcpfric\[qp\]'"):
        solve(LCP1, "fake")


def test_solver_flag_is_not_trusted():
    def liar(lcp, **_):
        return BackendResult(w=np.zeros(2), status=Status.SOLVED)

    s = solve(LCP1, liar)
    assert not s.found and s.status is Status.CERTIFICATE_FAILED
    assert s.extras["backend_status"] == "solved"


def test_certificate_decides_even_against_a_pessimistic_flag():
    def modest(lcp, **_):
        return BackendResult(w=np.array([1.0, 0.0]), status=Status.NOT_CONVERGED)

    s = solve(LCP1, modest)
    assert s.found and s.status is Status.SOLVED
    assert s.extras["backend_status"] == "not converged"


def test_bad_options():
    with pytest.raises(InputError, match="tol"):
        solve(LCP1, tol=0)
    with pytest.raises(InputError, match="max_iter"):
        solve(LCP1, max_iter=0)
    with pytest.raises(InputError, match="expected an LCP"):
        solve("not an lcp")


def test_a_contact_problem_is_accepted():
    p = lcpfric.ContactProblem(B_nn=[[1.0]], B_nt=[[0.0]], B_tn=[[0.0]], B_tt=[[1.0]], mu=0.3,
                               beta=[-0.5])
    s = solve(p)
    assert s.found and p.forces(s).P[0] == pytest.approx(0.5, abs=1e-14)


# --------------------------------------------------------------------------- capabilities
def _installed(name):
    if name not in lcpfric.available_backends():
        pytest.skip(f"backend {name!r} is not installed here")


def test_capabilities_of_names_and_functions():
    from lcpfric.backends import Capabilities, capabilities

    assert capabilities("lemke").returns_basis and not capabilities("lemke").needs_convex
    for name in ("osqp", "clarabel", "proxqp", "cvxpy", "qpsolvers:osqp"):
        c = capabilities(name)
        assert not c.returns_basis and c.needs_convex and c.accuracy and c.warm_start
    assert capabilities("qpsolvers:nonesuch").tol_floor is None  # runs on its own defaults
    with pytest.raises(BackendNotFound, match="'nope' is unknown"):
        capabilities("nope")

    def bare(lcp, **_):
        return BackendResult(w=np.zeros(lcp.n), status=Status.SOLVED)

    assert capabilities(bare) == Capabilities() and not capabilities(bare).returns_basis
    bare.capabilities = Capabilities(returns_basis=True, tol_floor=0.0)
    assert capabilities(bare).returns_basis and capabilities(bare).tol_floor == 0.0


def test_backend_info_rows_carry_the_capabilities():
    from lcpfric.backends import backend_info, capabilities

    rows = backend_info()
    assert [r["name"] for r in rows][:5] == list(BACKENDS)
    for row in rows:
        assert {k: row[k] for k in capabilities(row["name"]).as_dict()} == \
            capabilities(row["name"]).as_dict()


@pytest.mark.parametrize("name", [n for n, e in BACKENDS.items()
                                  if e.capabilities.returns_basis])
def test_returns_basis_means_a_warm_start_that_does_not_pivot(name):
    """``returns_basis``: the solution's basis reproduces its ``w`` (the basic values of the
    basis system) and a solve warm-started from it on the same LCP makes no pivot."""
    from lcpfric.backends import capabilities

    _installed(name)
    assert capabilities(name).returns_basis
    lcp = lcpfric.testing.random_friction_problem(6, 0.3, m=1, seed=4).lcp()
    sol = solve(lcp, name)
    assert sol.found and sol.basis is not None and sol.basis.shape == (lcp.n,)
    C = np.eye(lcp.n)
    C[:, sol.basis] = -lcp.M[:, sol.basis]
    x = np.linalg.solve(C, lcp.r)  # w_B and z_N of that basis
    scale = max(1.0, float(np.max(np.abs(sol.w))))
    # the basis system's condition number here is < 1e4 (6 nodes, one rigid body): 1e-9
    assert np.max(np.abs(np.where(sol.basis, x, 0.0) - sol.w)) <= 1e-9 * scale
    again = solve(lcp, name, warm_start=sol)
    assert again.found and again.iterations == 0


@pytest.mark.parametrize("name", list(BACKENDS))
def test_accuracy_flag_says_whether_the_setting_is_taken(name):
    from lcpfric.backends import capabilities

    _installed(name)
    prob = lcpfric.testing.random_friction_problem(3, 0.3, seed=1)
    if capabilities(name).accuracy:
        assert solve(prob, name, accuracy="low", tol=1e-4).found
    else:
        with pytest.raises(InputError, match="accuracy"):
            solve(prob, name, accuracy="low")


@pytest.mark.parametrize("name, read", [
    ("osqp", lambda inner: inner.solver.settings.eps_abs),
    ("clarabel", lambda inner: inner.settings.tol_gap_abs),
    ("proxqp", lambda inner: inner.model.settings.eps_abs),
])
def test_tol_floor_is_what_the_native_solver_gets(name, read):
    """Asked for eps = 1e-15, the native solver object holds the declared floor."""
    import importlib

    from lcpfric.backends import capabilities
    from lcpfric.backends.qp import Tresca

    _installed(name)
    module = importlib.import_module(BACKENDS[name].module)
    qp = Tresca(lcpfric.testing.random_friction_problem(3, 0.3, seed=1).lcp()).qp()
    inner = module.Inner(qp, 1e-15, None, {})
    assert read(inner) == capabilities(name).tol_floor > 0


def test_not_found_is_one_message_for_solve_and_the_command_line():
    from lcpfric.backends import require_backend

    with pytest.raises(BackendNotFound) as by_solve:
        solve(LCP1, "qpsolvers:nonesuch")
    with pytest.raises(BackendNotFound) as by_option:
        require_backend("qpsolvers:nonesuch", "--backend")
    assert str(by_option.value).replace("--backend", "backend", 1) == str(by_solve.value)
    assert "pip install 'lcpfric[qp]'" in str(by_solve.value)
    require_backend("lemke")  # installed: no error


def test_a_solution_pickles_with_its_residuals_and_factor():
    """A solution crosses a process boundary (pickle, as multiprocessing sends it): its
    residuals are computed on the way (not a closure over the LCP), and the factor it
    carries still warm-starts a solve of the same M."""
    import copy
    import pickle

    lcp = lcpfric.testing.random_friction_problem(6, 0.3, seed=2).lcp()
    sol = solve(lcp)
    for back in (pickle.loads(pickle.dumps(sol)), copy.deepcopy(sol)):
        assert back.found and back.status is Status.SOLVED
        np.testing.assert_array_equal(back.w, sol.w)
        assert back.residuals.natural == sol.residuals.natural
        again = solve(lcp.with_rhs(lcp.r), warm_start=back)
        assert again.found and again.extras["reused_factor"] and again.iterations == 0
        # the answer, checked here against the LCP's definition: w, z ≥ 0 and w·z = 0, at
        # round-off of the data's scale (the warm start recomputes the same basic values)
        z = lcp.M @ again.w + lcp.r
        scale = np.abs(lcp.M).max() * np.abs(again.w).max() + np.abs(lcp.r).max()
        assert again.w.min() >= 0 and z.min() >= -1e-12 * scale
        assert np.abs(again.w * z).max() <= 1e-12 * scale * max(np.abs(again.w).max(), 1.0)

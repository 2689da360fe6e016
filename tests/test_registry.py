import numpy as np
import pytest

import lcpfric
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

"""Solvers are quiet: a solve and a followed load path print nothing and warn of nothing,
with every backend installed here, unless the caller asks for the solver's log
(``verbose=True``), and then the log is printed.

The output is captured at the file-descriptor level (``capfd``), because the solvers print
from C; warnings are recorded with every filter set to ``"always"``, so that neither
pytest's filters nor Python's once-per-location registry can hide one.
"""

from __future__ import annotations

import warnings

import pytest

import lcpfric
from lcpfric import springs
from lcpfric.backends import QPSOLVERS_PREFIX, capabilities
from lcpfric.io import data_dir, read_siconos
from lcpfric.testing import random_friction_problem

FRICTION = data_dir() / "fc2d" / "FrictionContactProblem00031.dat"  # 11 contacts, n = 33


def _solve_friction_lcp(backend: str, tolerance, **native):
    return lcpfric.solve(read_siconos(FRICTION).lcp(), backend, tol=tolerance.solve,
                         **tolerance.options(), **native)


def _follow_springs(backend: str, tolerance, **native):
    # two nodes pressed and pulled to and fro: stick, slip and reversal on a short path
    return lcpfric.follow(springs.two_nodes(), [0.0, 1.0, -1.0], backend,
                          tol=tolerance.solve, **tolerance.options(), **native)


def _solve_nonconvex(backend: str, tolerance, **native):
    # a QP backend on the direct QP (45)-(47) of a friction LCP (μ > 0: nonconvex) gets as
    # far as its solver's own rejection (OSQP's and SCS's factorizations fail, and say so);
    # Lemke solves the LCP itself
    lcp = random_friction_problem(6, 0.5, seed=1).lcp()
    if capabilities(backend).needs_convex:
        native = dict(native, formulation="direct")
    return lcpfric.solve(lcp, backend, tol=tolerance.solve, **tolerance.options(), **native)


CALLS = {"solve a friction LCP": _solve_friction_lcp, "follow a spring path": _follow_springs,
         "solve a nonconvex QP": _solve_nonconvex}


def _run_recording(call, backend, tolerance, **native):
    """``call``'s result and the warnings it emitted, every filter set to always."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = call(backend, tolerance, **native)
    return result, caught


@pytest.mark.parametrize("what", CALLS)
def test_backend_prints_and_warns_nothing(backend, tolerance, capfd, what):
    capfd.readouterr()  # whatever came before this test
    result, caught = _run_recording(CALLS[what], backend, tolerance)
    out, err = capfd.readouterr()
    assert out == "" and err == "", f"{backend} printed:\n{(out + err)[:2000]}"
    assert not caught, f"{backend} warned: " + "; ".join(
        f"{w.category.__name__}: {w.message} ({w.filename}:{w.lineno})" for w in caught)
    # the call did its work, so that a quiet failure does not pass for a quiet solve
    if what == "follow a spring path":
        assert len(result.steps) >= 2
    else:
        assert result.w.shape == (result.z.shape[0],) and result.status is not None


def _verbose_backends() -> list[str]:
    """The backends whose native settings take ``verbose`` (all but Lemke, which has no log)."""
    import tolerances

    return [b for b in tolerances.known_backends() if b != "lemke"]


@pytest.mark.parametrize("name", _verbose_backends())
def test_verbose_prints_the_solvers_log(name, tolerances, capfd):
    """With ``verbose=True`` the solver's log appears: the quiet test above can fail."""
    if name not in lcpfric.available_backends():
        pytest.skip(f"backend {name!r} is not installed here")
    capfd.readouterr()
    with warnings.catch_warnings():
        # a solver's verbose mode may also warn (qpsolvers' Clarabel of an unused initial
        # guess); only the log is checked here
        warnings.simplefilter("ignore")
        _solve_friction_lcp(name, tolerances.tol_of(name), verbose=True)
    out, err = capfd.readouterr()
    solver = name[len(QPSOLVERS_PREFIX):] if name.startswith(QPSOLVERS_PREFIX) else name
    assert (out + err).strip(), f"{name}: verbose=True printed nothing ({solver}'s log)"


def test_lemke_rejects_verbose():
    """Lemke has no log to print: ``verbose`` is an unknown option, not silently ignored."""
    with pytest.raises(lcpfric.InputError, match="verbose"):
        lcpfric.solve(read_siconos(FRICTION).lcp(), "lemke", verbose=True)


def test_muting_drops_this_threads_output_only():
    """The mute that silences OSQP's and SCS's unconditional messages drops what the solving
    thread writes through ``sys.stdout``, lets another thread's output through, and puts the
    stream back afterwards."""
    import io
    import sys
    import threading
    from contextlib import redirect_stdout

    from lcpfric.backends._quiet import muted

    buf = io.StringIO()
    with redirect_stdout(buf):
        with muted():
            print("from the solver")
            other = threading.Thread(target=print, args=("from another thread",))
            other.start()
            other.join()
            with muted():  # nested: still muted after the inner block
                pass
            print("from the solver again")
        assert sys.stdout is buf
        with muted(False):  # verbose: nothing dropped
            print("the log")
    assert buf.getvalue() == "from another thread\nthe log\n"

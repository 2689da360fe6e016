"""Shared fixtures: every backend name the registry knows, and ONE tolerance table.

The table is ``tests/tolerances.py`` (a module, because the independent checker
``adversarial.py`` also runs outside pytest); tests reach it through the fixtures here:

- ``backend``: every backend the registry knows (``qp_backend``: all but Lemke); one not
  installed here skips, saying how to install it, so it never vanishes from a run;
- ``tolerance``: the table's entry for the test's ``backend`` or ``qp_backend``
  (``tolerance.solve``, ``.force``, ``.units``, ``.dlambda``, ``.must_solve``,
  ``.known_failures``; ``tolerance.options(**extra)`` the keyword options of the solve);
- ``tolerances``: the table's module, for a look-up of another backend (``tol_of(name)``).

Tests that take more than a few seconds are marked ``slow`` and left out by default
(``addopts`` in pyproject.toml); ``python -m pytest -m "slow or not slow"`` runs them too.
Whole tests are marked where they are defined; single parametrisations in ``SLOW`` below.
"""

from __future__ import annotations

import re

import pytest
import tolerances as _tolerances

import lcpfric
from lcpfric.backends import BACKENDS, QPSOLVERS_PREFIX

ALL_BACKENDS = _tolerances.known_backends()
QP_BACKENDS = [b for b in ALL_BACKENDS if b != "lemke"]

# Parametrisations marked slow (node ids relative to tests/, ``*`` any text), with the
# time measured on a 2-core machine (``python -m pytest -m slow --durations=0``); the rest of
# each test stays in the default run.
SLOW = {
    "test_adversarial.py::test_qp_backend[*-units]": "1.1-6.8 s each (cvxpy 6.8 s)",
    "test_qp_backends.py::test_direct_at_mu_positive_never_passes_a_wrong_answer[proxqp-1]":
        "15 s",
    "test_siconos_lemke.py::test_siconos_fc2d[fc2d_granularflowonwall_02020_00213]": "5.3 s",
    "test_siconos_lemke.py::test_siconos_fc2d[FrictionContactProblem00237]": "1.1 s",
    "test_lemke.py::test_friction_lcp_found_iff_a_solution_exists[11]": "7.5 s",
    "test_lemke.py::test_friction_lcp_found_iff_a_solution_exists[23]": "7.5 s",
    "test_lemke.py::test_friction_lcp_found_iff_a_solution_exists[35]": "7.5 s",
    "test_lemke.py::test_friction_lcp_found_iff_a_solution_exists[47]": "7.5 s",
    "test_lemke.py::test_friction_lcp_found_iff_a_solution_exists[59]": "7.4 s",
    "test_io.py::test_every_file_parses_with_consistent_sizes["
    "fc2d_granularflowonwall_02020_00213.dat]": "2.2 s",
}


_SLOW = re.compile("|".join(re.escape(p).replace(r"\*", ".*") for p in SLOW))


def pytest_collection_modifyitems(config, items):
    for item in items:
        if _SLOW.fullmatch(item.nodeid.split("tests/", 1)[-1]):
            item.add_marker(pytest.mark.slow)


def _skip_unless_installed(name: str) -> None:
    if name in lcpfric.available_backends():
        return
    entry = BACKENDS.get(name)
    if entry is not None:
        extra = f" (pip install 'lcpfric[{entry.extra}]')" if entry.extra else ""
        pytest.skip(f"backend {name!r} is not installed here{extra}")
    solver = name[len(QPSOLVERS_PREFIX):]
    pytest.skip(f"backend {name!r} is not installed here (qpsolvers with its solver "
                f"{solver!r}: pip install 'lcpfric[qp,cvxpy]')")


@pytest.fixture(params=ALL_BACKENDS)
def backend(request) -> str:
    """Every backend the registry knows; those not installed here skip, saying why."""
    _skip_unless_installed(request.param)
    return request.param


@pytest.fixture(params=QP_BACKENDS)
def qp_backend(request) -> str:
    """Every QP backend the registry knows (all but Lemke); uninstalled ones skip."""
    _skip_unless_installed(request.param)
    return request.param


@pytest.fixture
def tolerance(request) -> _tolerances.Tol:
    """The tolerance table's entry for this test's ``backend`` (or ``qp_backend``)."""
    for name in ("backend", "qp_backend"):
        if name in request.fixturenames:
            return _tolerances.tol_of(request.getfixturevalue(name))
    raise pytest.UsageError(f"{request.node.nodeid}: the tolerance fixture needs the test to "
                            "take a backend or qp_backend fixture")


@pytest.fixture(scope="session")
def tolerances():
    """The tolerance table (``tolerances.tol_of(name)``, ``tolerances.TOLERANCES``)."""
    return _tolerances

"""Shared fixtures: every backend name the registry knows, and ONE tolerance table."""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass

import pytest

import lcpfric
from lcpfric.backends import BACKENDS, QPSOLVERS_PREFIX


def _known_backends() -> list[str]:
    names = list(BACKENDS)
    if importlib.util.find_spec("qpsolvers") is not None:
        import qpsolvers

        names += [QPSOLVERS_PREFIX + s for s in sorted(qpsolvers.available_solvers)]
    return names


ALL_BACKENDS = _known_backends()
QP_BACKENDS = [b for b in ALL_BACKENDS if b != "lemke"]


@dataclass(frozen=True)
class Tol:
    """``solve``: the certificate tolerance a test passes to ``lcpfric.solve``; ``force``:
    the accepted ``max|F − F_ref| / max(1, max|F_ref|)`` on ``F = (P, S_T)``."""

    solve: float
    force: float


# Force tolerances are derived from the solve tolerance: on the active set the forces solve
# a linear system with B (and the equilibrium rows), so a residual ρ moves them by about
# ‖B_active⁻¹‖·ρ. The random test problems (lcpfric.testing) have λ_min(B) ≥ 0.05, i.e.
# ‖B⁻¹‖ ≤ 20; the natural residual is scaled by ‖r‖₂ (≈ √n larger than max|r|), and with
# rigid-body rows the saddle-point system is worse conditioned: force errors up to 900 × the
# residual were measured (m = 2). Hence force = 1000 × solve everywhere below.
TOLERANCES: dict[tuple[str, str | None], Tol] = {
    # pivoting in double precision: residuals ~1e-15 measured; 1e-10 is the library default
    ("lemke", None): Tol(1e-10, 1e-7),
    # ADMM with eps floored at 1e-9 plus OSQP's polishing and the LCP basis polish: the
    # measured residuals are 1e-12 … 1e-17; 1e-9 leaves room for an unpolished stop
    ("osqp", "high"): Tol(1e-9, 1e-6),
    # interior point at eps 1e-10: iterates stay O(√gap) inside at degenerate (grazing)
    # nodes, so the fixed point needs the basis polish to get below ~1e-7
    ("clarabel", "high"): Tol(1e-8, 1e-5),
    # proximal augmented Lagrangian at eps 1e-11: measured residuals 1e-12 … 1e-19
    ("proxqp", "high"): Tol(1e-9, 1e-6),
    # cvxpy hands the same QPs to Clarabel: the same limits as Clarabel
    ("cvxpy", "high"): Tol(1e-8, 1e-5),
    # the generic path rebuilds the solver each call; tolerances as for the native backends
    ("qpsolvers:osqp", "high"): Tol(1e-9, 1e-6),
    ("qpsolvers:clarabel", "high"): Tol(1e-8, 1e-5),
    ("qpsolvers:proxqp", "high"): Tol(1e-9, 1e-6),
    # HiGHS' QP solver stops at feasibility tolerances ≥ 1e-10: measured stalls at 3e-8
    ("qpsolvers:highs", "high"): Tol(1e-7, 1e-4),
    # SCS (conic ADMM, eps floored at 1e-9): measured residuals 1e-9 … 1e-16
    ("qpsolvers:scs", "high"): Tol(1e-8, 1e-5),
}
# any other qpsolvers solver runs with its own default tolerances (typically 1e-6 … 1e-8)
DEFAULT_QPSOLVERS_TOL = Tol(1e-5, 1e-2)


def accuracy_of(backend: str) -> str | None:
    """The accuracy setting the tests use: ``high`` for QP backends, none for Lemke."""
    return None if backend == "lemke" else "high"


def tol_of(backend: str, accuracy: str | None = "auto") -> Tol:
    acc = accuracy_of(backend) if accuracy == "auto" else accuracy
    if (backend, acc) in TOLERANCES:
        return TOLERANCES[(backend, acc)]
    if backend.startswith(QPSOLVERS_PREFIX):
        return DEFAULT_QPSOLVERS_TOL
    raise KeyError(f"no tolerance for backend {backend!r} at accuracy {acc!r}: add one to "
                   "tests/conftest.py TOLERANCES, with its justification")


def options_of(backend: str, **extra) -> dict:
    """Keyword options for ``lcpfric.solve`` with ``backend`` (none for Lemke)."""
    if backend == "lemke":
        return {}
    return dict(accuracy=accuracy_of(backend), **extra)


@pytest.fixture(params=ALL_BACKENDS)
def backend(request) -> str:
    """Every backend the registry knows; those not installed here skip, saying why."""
    name = request.param
    if name not in lcpfric.available_backends():
        entry = BACKENDS.get(name)
        extra = f" (pip install 'lcpfric[{entry.extra}]')" if entry and entry.extra else ""
        pytest.skip(f"backend {name!r} is not installed here{extra}")
    return name


@pytest.fixture(params=QP_BACKENDS)
def qp_backend(request) -> str:
    """Every QP backend the registry knows (all but Lemke); uninstalled ones skip."""
    name = request.param
    if name not in lcpfric.available_backends():
        pytest.skip(f"backend {name!r} is not installed here")
    return name

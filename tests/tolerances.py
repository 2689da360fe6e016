"""The suite's ONE tolerance table: per backend, what a test may accept from it.

Tests take it through the fixtures of ``conftest.py`` (``tolerance``: the entry of the
test's ``backend`` or ``qp_backend``; ``tolerances``: this module, for other look-ups); the
independent checker ``adversarial.py`` (also run by ``studies/adversarial.py``, outside
pytest) imports it as a module. Add a backend here, with the reason for each number.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from lcpfric.backends import BACKENDS, QPSOLVERS_PREFIX

__all__ = ["DEFAULT_QPSOLVERS_TOL", "KNOWN_QPSOLVERS", "TOLERANCES", "Tol", "accuracy_of",
           "options_of", "tol_of"]


@dataclass(frozen=True)
class Tol:
    """What the tests accept from one backend at one accuracy setting.

    solve : the certificate tolerance a test passes to ``lcpfric.solve``.
    force : the accepted ``max|F − F_ref| / max(1, max|F_ref|)`` on ``F = (P, S_T)``.
    units : the accepted change of the forces (relative to the force scale) when the same
        problem is posed in other force or length units (``test_qp_limits``).
    dlambda : the accepted distance of the event loads from Lemke's on Example 1
        (``test_scene_layer``).
    must_solve : the backend must find the well-conditioned random problems (a failure is a
        regression), not merely fail clearly.
    known_failures : measured failures of the backend on a named check (``"layer"``: Example
        1's path), each with its reason; the test marks them strict xfail.
    fragile : checks on which the backend gives up (a SolveFailed, never a wrong answer) or
        not depending on round-off-level changes of the data; the test marks them non-strict
        xfail, so that when the backend finishes its answer is still checked.
    accuracy : the ``accuracy=`` option the tests use with the backend (set by
        :func:`tol_of`); :meth:`options` gives the keyword options.
    """

    solve: float
    force: float
    units: float = 1e-6
    dlambda: float = 1e-6
    must_solve: bool = False
    known_failures: dict[str, str] = field(default_factory=dict)
    fragile: dict[str, str] = field(default_factory=dict)
    accuracy: str | None = None

    def options(self, **extra) -> dict:
        """Keyword options for ``lcpfric.solve`` with this backend (none for Lemke)."""
        if self.accuracy is None:
            return {}
        return dict(accuracy=self.accuracy, **extra)


# solve and force. Force tolerances are derived from the solve tolerance: on the active set
# the forces solve a linear system with B (and the equilibrium rows), so a residual ρ moves
# them by about ‖B_active⁻¹‖·ρ. The random test problems (lcpfric.testing) have
# λ_min(B) ≥ 0.05, i.e. ‖B⁻¹‖ ≤ 20; the natural residual is scaled by ‖r‖₂ (≈ √n larger than
# max|r|), and with rigid-body rows the saddle-point system is worse conditioned: force
# errors up to 900 × the residual were measured (m = 2). Hence force = 1000 × solve
# everywhere below.
#
# units. Agreement of the forces of a problem and its rescaled copy, relative to the
# problem's force scale (max |F| of the Lemke solution). The scaled QPs are equal up to a few
# ulps (B/c then /b' against B/b), so the iterates are the same up to round-off, except that
# a round-off change can move a stopping test across its threshold: a solver may then stop
# one check earlier or later, which moves its answer by about its own accuracy. Hence 10×
# the inner accuracy each backend runs at (accuracy "high": OSQP and SCS floored at 1e-9,
# Clarabel at 1e-10, ProxQP 1e-11, HiGHS' feasibility tolerance 1e-10). Measured worst:
# qpsolvers:osqp 3.3e-10, qpsolvers:scs 2.9e-10, Clarabel 1.8e-11, the rest ≤ 6e-11; the
# unscaled QPs were 2e-2 off at B × 1e8.
#
# dlambda. QP backends at high accuracy, certified at their solve tolerance. Event loads come
# from the ratio test on the identified basis, so a backend that identifies the right bases
# reproduces Lemke's loads to the certificate scale (≤ 1e-7): 1e-6 by default.
#
# must_solve. The dedicated backends (Lemke, OSQP, Clarabel, ProxQP, cvxpy) must solve the
# well-conditioned random problems (not just fail clearly): measured to converge there; a
# failure of theirs is a regression. The generic qpsolvers path need only fail clearly.
#
# known_failures["layer"]. Measured failures on Example 1 (the backends', not the scene's),
# each a SolveFailed, not a wrong answer. OSQP, ProxQP and HiGHS pass, their points polished.
#
# fragile["layer"]. Backends that give up (SolveFailed) at the preload λ = 0 of Example 1 or
# not depending on round-off alone. Measured on the scene built with E·(1 + j·1e-13),
# j = 0 … 5 (changes of the data far below the FE round-off; B's condition number is ~2e6):
# osqp and qpsolvers:osqp fail for j = 2, 3, 4 and qpsolvers:highs for j = 0, 1, 4 with the
# FE layer on scikit-fem's own forms (2 × 2 Gauss points); with the earlier hand-written
# forms and 3 × 3 points (the same problem up to round-off) highs failed for j = 1, 2, 4, 5
# and osqp for j = 3.
_ROUNDOFF_GIVES_UP = "gives up at λ = 0 for some round-off-level changes of the data"
_CLARABEL_STALL = (
    # Native Clarabel (and cvxpy, which hands the same QPs to it) stall at A (λ = 2.353) with
    # the slip zone's end nodes 14-17 off the cone's edge: forces 3.6e-4 from Lemke's, a
    # certificate measure of 6.4e-7 > 1e-8, and the basis the iterates point to is not the
    # exact one, so the polish cannot land (the natural residual that used to certify was
    # 9e-9 there).
    "Tresca fixed point stalls at A with forces 3.6e-4 off (measure 6.4e-7)")
# fragile["valve"], known_failures["valve"]. Example 2 at μ = 0.1 (below self-locking, where
# the fixed point can converge; tests/test_scene_valve.py), measured: Clarabel (and cvxpy,
# and qpsolvers:clarabel) stall near the first full-lift step at a measure of 6e-8 or finish,
# depending on the run; HiGHS finishes but, at its tolerance 1e-7, moves two grazing status
# changes 0.023 and 0.048 mm of lift early (a wrong event order, an AssertionError).
_VALVE_STALL = "Tresca fixed point stalls near full lift at a measure of 6e-8 (μ = 0.1)"
TOLERANCES: dict[tuple[str, str | None], Tol] = {
    # pivoting in double precision: residuals ~1e-15 measured; 1e-10 is the library default
    ("lemke", None): Tol(1e-10, 1e-7, must_solve=True),
    # ADMM with eps floored at 1e-9 plus OSQP's polishing and the LCP basis polish: the
    # measured residuals are 1e-12 … 1e-17; 1e-9 leaves room for an unpolished stop
    ("osqp", "high"): Tol(1e-9, 1e-6, units=1e-8, must_solve=True,
                          fragile={"layer": _ROUNDOFF_GIVES_UP}),
    # interior point at eps 1e-10: iterates stay O(√gap) inside at degenerate (grazing)
    # nodes, so the fixed point needs the basis polish to get below ~1e-7
    ("clarabel", "high"): Tol(1e-8, 1e-5, units=1e-9, must_solve=True,
                              known_failures={"layer": _CLARABEL_STALL},
                              fragile={"valve": _VALVE_STALL}),
    # proximal augmented Lagrangian at eps 1e-11: measured residuals 1e-12 … 1e-19
    ("proxqp", "high"): Tol(1e-9, 1e-6, units=1e-10, must_solve=True),
    # cvxpy hands the same QPs to Clarabel: the same limits as Clarabel
    ("cvxpy", "high"): Tol(1e-8, 1e-5, units=1e-9, must_solve=True, known_failures={
        "layer": "the same QPs as clarabel: stalls at A (measure 6.4e-7)"},
                                fragile={"valve": _VALVE_STALL}),
    # the generic path rebuilds the solver each call; tolerances as for the native backends
    ("qpsolvers:osqp", "high"): Tol(1e-9, 1e-6, units=1e-8,
                                    fragile={"layer": _ROUNDOFF_GIVES_UP}),
    # through qpsolvers (a new Clarabel solver per QP, no warm start) the Tresca fixed point
    # does not converge at a segment end of Example 1
    ("qpsolvers:clarabel", "high"): Tol(1e-8, 1e-5, units=1e-9, known_failures={
        "layer": "Tresca fixed point: no convergence at a segment end"},
                                        fragile={"valve": _VALVE_STALL}),
    ("qpsolvers:proxqp", "high"): Tol(1e-9, 1e-6, units=1e-10),
    # HiGHS' QP solver stops at feasibility tolerances ≥ 1e-10: measured stalls at 3e-8
    ("qpsolvers:highs", "high"): Tol(1e-7, 1e-4, units=1e-9,
                                     fragile={"layer": _ROUNDOFF_GIVES_UP},
                                     known_failures={"valve": "at its tolerance 1e-7 two "
                                                     "grazing status changes come early"}),
    # CVXOPT's interior point at eps 1e-10 (floored there, as Clarabel). Measured: on Example
    # 1 it stalls where Clarabel does, at A (λ = 2.353), measure 6.3e-7 after 12 QPs; on
    # Example 2 at λ = 7.425, measure 7.6e-7 after 14 QPs. On the direct QP of a problem with
    # a rigid-body unknown (μ = 0) the optimal objective is 0, so its relative gap is
    # undefined: it stops with status "unknown" at iteration 7 (gap 7.3e-9, residual 6.3e-9
    # against tol 1e-9) at unit scale but not with forces 1e8 times smaller
    ("qpsolvers:cvxopt", "high"): Tol(1e-9, 1e-6, units=1e-9, known_failures={
        "layer": "an interior point like Clarabel: stalls at A (measure 6.3e-7)",
        "valve": "stalls at λ = 7.425 (measure 7.6e-7 after 14 QPs)",
        "units k5-mu0.0-m1": "direct QP, objective 0 at the optimum: CVXOPT stops "
                             "(status unknown) at a residual 6.3e-9 in one unit, not another"}),
    # SCS (conic ADMM, eps floored at 1e-9): measured residuals 1e-9 … 1e-16. It stops at a
    # coarser residual on Example 1; dlambda 1e-2 still keeps the order of the closest
    # events (0.03 apart there)
    ("qpsolvers:scs", "high"): Tol(1e-8, 1e-5, units=1e-8, dlambda=1e-2),
}
# any other qpsolvers solver runs with its own default tolerances (typically 1e-6 … 1e-8,
# units: ≥ 1e-8)
DEFAULT_QPSOLVERS_TOL = Tol(1e-5, 1e-2, units=1e-6)
# the qpsolvers solvers this table knows: tested (or skipped, saying why) wherever they are
KNOWN_QPSOLVERS = sorted(b[len(QPSOLVERS_PREFIX):] for b, _ in TOLERANCES
                         if b.startswith(QPSOLVERS_PREFIX))


def accuracy_of(backend: str) -> str | None:
    """The accuracy setting the tests use: ``high`` for QP backends, none for Lemke."""
    return None if backend == "lemke" else "high"


def tol_of(backend: str, accuracy: str | None = "auto") -> Tol:
    """The entry of ``backend`` at ``accuracy`` (by default the one the tests use)."""
    acc = accuracy_of(backend) if accuracy == "auto" else accuracy
    if (backend, acc) in TOLERANCES:
        return replace(TOLERANCES[(backend, acc)], accuracy=acc)
    if backend.startswith(QPSOLVERS_PREFIX):
        return replace(DEFAULT_QPSOLVERS_TOL, accuracy=acc)
    raise KeyError(f"no tolerance for backend {backend!r} at accuracy {acc!r}: add one to "
                   "tests/tolerances.py TOLERANCES, with its justification")


def options_of(backend: str, **extra) -> dict:
    """Keyword options for ``lcpfric.solve`` with ``backend`` (none for Lemke)."""
    return tol_of(backend).options(**extra)


def known_backends() -> list[str]:
    """Every backend name the registry knows, plus every qpsolvers solver this table knows
    or qpsolvers offers here: installed or not, so that a missing one shows as a skip."""
    import importlib.util

    solvers = set(KNOWN_QPSOLVERS)
    if importlib.util.find_spec("qpsolvers") is not None:
        import qpsolvers

        solvers |= set(qpsolvers.available_solvers)
    return list(BACKENDS) + [QPSOLVERS_PREFIX + s for s in sorted(solvers)]

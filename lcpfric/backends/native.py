"""The native settings each QP solver gets from lcpfric's inner tolerance, in one table.

Every QP backend solves its QPs to an inner tolerance ``eps`` (``accuracy=``, else ``tol``;
:data:`lcpfric.backends.qp.ACCURACY`). :data:`SOLVERS` says, per solver, which of its
settings carry ``eps`` (floored at the smallest value the solver reaches), which fixed
settings go with them, which settings carry ``max_iter`` and the time left, and its default
iteration limit. The dedicated backends (``osqp``, ``clarabel``, ``proxqp``), the
``qpsolvers:<solver>`` backends and ``cvxpy`` all read it: a solver gets the same settings
whichever way it is reached. A solver not in the table runs on its own defaults.

=========  ==========================================  ==========  ==================
solver     settings set to ``max(eps, floor)``           floor       ``max_iter`` (default)
=========  ==========================================  ==========  ==================
osqp       ``eps_abs``, ``eps_rel``                     1e-9        ``max_iter`` (100 000)
clarabel   ``tol_gap_abs``, ``tol_gap_rel``,            1e-10       ``max_iter`` (its own)
           ``tol_feas``, ``tol_ktratio``
proxqp     ``eps_abs``, ``eps_duality_gap_abs``         1e-12       ``max_iter`` (100)
           (``eps_rel = eps_duality_gap_rel = 0``,
           ``check_duality_gap = True``)
scs        ``eps_abs``, ``eps_rel``                     1e-9        ``max_iters`` (200 000)
highs      ``primal_feasibility_tolerance``,            1e-10       ``qp_iteration_limit``
           ``dual_feasibility_tolerance``,                          (its own)
           ``qp_regularization_value``
cvxopt     ``abstol``, ``reltol``, ``feastol``          1e-10       ``maxiters`` (100)
=========  ==========================================  ==========  ==================
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass, field

__all__ = ["NativeSettings", "SOLVERS", "tolerances", "tol_floor", "SCS_SETTINGS",
           "CVXOPT_SETTINGS", "highs_knows"]


@dataclass(frozen=True)
class NativeSettings:
    """How one solver's own settings carry lcpfric's tolerance and limits."""

    floor: float  # the smallest eps passed on: below it the solver stalls or stops early
    eps: tuple[str, ...]  # the settings set to max(eps, floor)
    why: str  # the measurement behind the floor
    fixed: Mapping[str, object] = field(default_factory=dict)  # set with them
    max_iter: str | None = None  # the setting that carries max_iter
    max_iter_default: int | None = None  # what it is when max_iter is None (None: the solver's)
    time_limit: str | None = None  # the setting that carries the time left (seconds)


SOLVERS: dict[str, NativeSettings] = {
    "osqp": NativeSettings(
        1e-9, ("eps_abs", "eps_rel"),
        "ADMM's iterations grow like 1/eps; below 1e-9 OSQP rarely terminates",
        max_iter="max_iter", max_iter_default=100_000, time_limit="time_limit"),
    "clarabel": NativeSettings(
        1e-10, ("tol_gap_abs", "tol_gap_rel", "tol_feas", "tol_ktratio"),
        "at 1e-11 Clarabel was measured to stop with InsufficientProgress on an early iterate",
        max_iter="max_iter", time_limit="time_limit"),
    "proxqp": NativeSettings(
        1e-12, ("eps_abs", "eps_duality_gap_abs"),
        "close to double precision in the scaled units",
        # the duality gap is always checked: after a bound update a warm start can otherwise
        # end as SOLVED in 0 iterations with the stale answer (lcpfric.backends.proxqp)
        fixed=dict(eps_rel=0.0, check_duality_gap=True, eps_duality_gap_rel=0.0),
        max_iter="max_iter", max_iter_default=100),  # no time limit (see proxqp)
    "scs": NativeSettings(
        1e-9, ("eps_abs", "eps_rel"), "as OSQP's (first order)",
        max_iter="max_iters", max_iter_default=200_000, time_limit="time_limit_secs"),
    # HiGHS regularizes the Hessian by 1e-7 by default: in the scaled QPs, whose Hessian
    # diagonal can be 4e-5 (the layer scene: diag(B) / ‖B‖∞), that moved the answer by 1e-7
    # and the fixed point stalled at 1.8e-7; at the feasibility tolerance it converges
    # CVXOPT's interior point (coneqp): its duality-gap and feasibility tolerances; no time
    # limit (the deadline is checked between QPs)
    "cvxopt": NativeSettings(
        1e-10, ("abstol", "reltol", "feastol"),
        "an interior point, given Clarabel's floor (random friction LCPs with k = 20 were "
        "measured to converge at every eps from 1e-7 to 1e-12)",
        max_iter="maxiters", max_iter_default=100),
    "highs": NativeSettings(
        1e-10, ("primal_feasibility_tolerance", "dual_feasibility_tolerance",
                "qp_regularization_value"), "as Clarabel's",
        max_iter="qp_iteration_limit", time_limit="time_limit"),
}


def tolerances(solver: str, eps: float, max_iter: int | None = None) -> dict[str, object]:
    """The native settings that carry ``eps`` (and ``max_iter``, or the table's default
    limit) for ``solver`` (case-insensitive, e.g. cvxpy's ``"CLARABEL"``); empty for a
    solver not in :data:`SOLVERS`."""
    entry = SOLVERS.get(solver.lower())
    if entry is None:
        return {}
    e = max(float(eps), entry.floor)
    out: dict[str, object] = {name: e for name in entry.eps}
    out.update(entry.fixed)
    limit = max_iter if max_iter else entry.max_iter_default
    if entry.max_iter is not None and limit:
        out[entry.max_iter] = int(limit)
    return out


def tol_floor(solver: str) -> float | None:
    """The smallest inner tolerance ``solver`` is given (None: not in :data:`SOLVERS`, it
    runs on its own defaults)."""
    entry = SOLVERS.get(solver.lower())
    return None if entry is None else entry.floor


#: CVXOPT's ``coneqp`` options (``cvxopt.solvers.options``; the tests check every name
#: against the installed CVXOPT's source). ``show_progress`` is qpsolvers' ``verbose``.
CVXOPT_SETTINGS = frozenset({"abstol", "reltol", "feastol", "maxiters", "refinement",
                             "kktreg", "use_correction", "debug"})

#: SCS 3.x's keyword settings (its C extension has no settings object to read; every name
#: is checked against the installed SCS by the tests).
SCS_SETTINGS = frozenset({
    "verbose", "normalize", "scale", "adaptive_scale", "adaptive_diag_scale", "rho_x",
    "max_iters", "eps_abs", "eps_rel", "eps_infeas", "alpha", "time_limit_secs",
    "acceleration_lookback", "acceleration_interval", "acceleration_type_1",
    "acceleration_regularization", "acceleration_relaxation", "write_data_filename",
    "log_csv_filename", "linear_solver"})


@functools.cache
def highs_knows(name: str) -> bool:
    """Whether ``name`` is a HiGHS option (``Highs.getOptionType``; HiGHS has no list)."""
    import highspy

    h = highspy.Highs()
    h.setOptionValue("output_flag", False)  # no "unknown option" line on the console
    return h.getOptionType(name)[0] == highspy.HighsStatus.kOk

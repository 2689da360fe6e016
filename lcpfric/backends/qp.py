"""QP formulations of the contact LCP, shared by the QP backends (docs/formulation.md §4).

Every backend solves the same generic QP::

    min ½ xᵀ H x + gᵀ x   s.t.   A x = b,   l ≤ C x ≤ u,   lb ≤ x ≤ ub        (bounds may be ±∞)

through an *inner solver*: an object built from a :class:`QP` that can ``update`` the vectors
``g, b, l, u, lb, ub`` in place (the matrices never change) and ``solve(time_limit)``
warm-started from its previous iterate (``time_limit``: the seconds left, passed on as the
solver's own time limit where it has one), returning an :class:`InnerResult` whose ``y`` are
the multipliers of ``A x = b`` in the convention ``H x + g + Aᵀ y + (inequality terms) = 0``.

Formulations (``formulation=``):

``"direct"``
    The QP (45)–(47): ``min wᵀ(M w + r)`` s.t. ``M w + r ≥ 0``, ``w ≥ 0``, i.e.
    ``H = M + Mᵀ``, ``g = r``, ``C = M``, ``l = −r``. Convex only for μ = 0: the driver
    checks ``H`` (a shifted Cholesky factorization) and returns ``Status.NONCONVEX`` before
    any solver runs when it is indefinite, so every backend refuses it alike.
``"tresca"``
    The fixed point on the slip bound ``g = μ P``: each iteration the convex QP in
    ``F = (P, S_T)``::

        min ½ Fᵀ B F + Fᵀ [r_n; r_t]   s.t.   P ≥ 0,   |S_T| ≤ μ P^(k),   A_nᵀP + A_tᵀS_T + HF = 0

    with ``r_n, r_t, HF`` the P, T+ and V+ blocks of the LCP's ``r`` (so any increment of
    :meth:`ContactProblem.rhs` works). Its KKT conditions are ``D = B F + r_F − [A_n; A_t] q``
    with ``q = −y``, ``D_n ≥ 0 ⊥ P ≥ 0`` and the Tresca law on ``S_T``: at the fixed point
    ``P^(k+1) = P^(k)`` they are eq. (43) with Coulomb's law. The first iterate has no slip
    bound (all stick), unless a warm start gives ``P``.
``"saxce"``
    The modified-gap (de Saxcé) fixed point: fix ``s = μ |D_T^(k)|``; each iteration the
    convex QP over the friction cone ``T+ = S_T + μP ≥ 0``, ``T− = μP − S_T ≥ 0`` with the
    linear term ``[r_n + s; r_t]``. Its KKT conditions give ``D_n + s = μ(λ₊ + λ₋)``,
    ``D_T = λ₊ − λ₋``; at ``s = μ|D_T|`` that is Coulomb's law. Only ``g`` changes between
    iterations.

Units. Every QP is posed in the problem's own units (:class:`Scales`: forces over a force
scale, displacements over the flexibility scale times it, each rigid-body row over its own
norm; ``direct`` on the correspondingly scaled LCP, :func:`lcp_scaling`), so that the
solvers' absolute tolerances mean the same in every unit system: a change of force or length
unit leaves the QPs, and so the iterates, the same up to round-off, and the answer maps back
exactly.

Both fixed points relax with ``F ← (1 − ω) F + ω F_QP`` (``relax=ω``; for saxce on ``s``) and
stop when the mapped ``(w, z)`` passes the certificate at ``outer_tol``, or stall when its
certificate measure (``Residuals.relative``) has not improved for :data:`STALL` iterations.
When the active set the iterates point to repeats, or at a stall, the LCP is solved on that
basis (:func:`polish`, on by default) and accepted if it passes. The last QP's ``(F, q)`` is
projected onto its own feasible set and mapped to the LCP variables (:func:`contact_point`)
so that the library's certificate and the stepper apply unchanged.

Limits. ``time_limit`` (seconds) sets a deadline: the fixed point stops between QPs once it
has passed, and each inner solve gets the time left as its solver's own time limit where the
solver has one (``Status.TIME_LIMIT``). A run that ends without a certified point (time or
iteration limit, a failed inner QP, a stall) returns the best point it computed, the one
with the smallest certificate measure. ``max_iter`` bounds each inner solve's iterations.

Options every QP backend takes (keyword): ``time_limit`` (seconds, ``math.inf``: none);
``formulation`` (default ``"tresca"`` for a ``ContactProblem`` with some μ > 0, else
``"direct"``); ``accuracy`` (a name of
:data:`ACCURACY`, else the inner tolerance is ``tol``); ``max_iter`` (the inner solver's
iteration limit per QP); ``outer_tol`` (default ``max(tol, eps)``) and ``outer_max_iter``
(200) for the fixed point; ``relax`` (ω, 1); ``polish`` (True); ``warm_start``: a previous
``Solution`` of the same backend reuses its native solver (``Solution.factor`` carries it,
so the reuse is explicit and nothing is cached behind the caller's back); any other
``Solution`` of the same LCP size seeds the fixed point (``P`` for Tresca, ``s`` for saxce).
Anything else is a native option of the backend's solver, checked against the solver's own
settings before it is passed on (:func:`check_native`: an unknown one is an ``InputError``
naming it and the valid ones).

The pieces: the generic QP and the inner-solver protocol (:mod:`._inner`), the formulations
and their units (:mod:`._formulations`), the polish (:mod:`._polish`), the driver
(:mod:`._qp_driver`) and the native settings per solver (:mod:`.native`); this module
collects their public names.
"""


from __future__ import annotations

from ._formulations import (
    ACCURACY,
    FORMULATIONS,
    STALL,
    Direct,
    Formulation,
    Saxce,
    Scales,
    Tresca,
    contact_point,
    contact_scales,
    lcp_scaling,
    project_cone,
    scaled_matrix,
)
from ._inner import (
    BACKEND_OPTIONS,
    QP,
    Inner,
    InnerFactory,
    InnerResult,
    NonConvex,
    QPState,
    check_native,
    public_settings,
)
from ._polish import guess_basis, guess_units, polish
from ._qp_driver import qp_backend, solve_with

__all__ = ["QP", "Inner", "InnerFactory", "InnerResult", "QPState", "NonConvex", "ACCURACY",
           "Formulation", "FORMULATIONS", "STALL", "solve_with", "qp_backend", "contact_point",
           "project_cone",
           "Scales", "contact_scales", "lcp_scaling", "scaled_matrix", "Tresca", "Saxce",
           "Direct", "guess_basis", "guess_units", "polish", "check_native", "public_settings",
           "BACKEND_OPTIONS"]

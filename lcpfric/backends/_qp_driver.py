"""The driver of the QP backends: the outer fixed point, warm starts, the polish onto the
LCP's active set (see :mod:`lcpfric.backends.qp` for the method and the options), and
:func:`qp_backend`, which makes a backend's ``solve`` from its inner solver."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
import scipy.linalg as sla

from ..errors import InputError
from ..lcp import LCP
from ..solution import BackendResult, Status
from ..threads import blas_limit
from ._formulations import ACCURACY, STALL, Direct, Formulation, Saxce, Tresca, scaled_matrix
from ._inner import QP, Inner, InnerFactory, NonConvex, QPState, check_time_limit
from ._polish import guess_basis, guess_units, polish

__all__ = ["solve_with", "qp_backend"]

#: The native time a first QP gets when the deadline has already passed (during setup): the
#: solvers that have a time limit then return their first iterate, a point to return.
MIN_SLICE = 1e-3


def _formulation(lcp: LCP, formulation: str | None, warm_start: object):
    if formulation is None:
        prob = lcp.layout
        friction = prob is not None and prob.physical and np.any(prob.mu > 0)
        name = Formulation.TRESCA if friction else Formulation.DIRECT
    else:
        try:
            name = Formulation(formulation)
        except ValueError:
            raise InputError(f"formulation: {formulation!r} is not one of "
                             f"{[f.value for f in Formulation]}") from None
    if name is Formulation.DIRECT:
        return Direct(lcp)
    prev = getattr(warm_start, "w", None)
    if prev is not None and np.shape(prev) != (lcp.n,):
        prev = None  # a solution of another problem: start cold
    if name is Formulation.TRESCA:
        P0 = None if prev is None else np.asarray(prev)[lcp.layout.P]
        return Tresca(lcp, P0)
    if prev is None:
        return Saxce(lcp)
    f = lcp.layout.forces(np.asarray(prev), np.asarray(warm_start.z))
    return Saxce(lcp, lcp.layout.mu * np.abs(f.D_T))


def _check_convex(qp) -> None:
    """Raise :class:`NonConvex` unless the Hessian of ``qp`` is positive semidefinite to
    round-off: the QP (45)–(47) is nonconvex for every μ > 0, and a convex solver given it
    may run to its limit, stop on a numerical error, or claim a point the certificate then
    rejects; one check here makes every backend refuse it the same way, before its solver
    runs. ``H + τ I`` (τ = 1e-10 of ``H``'s largest entry: the round-off of a semidefinite
    ``H`` formed from data) has a Cholesky factor iff every eigenvalue of ``H`` is > −τ."""
    H = qp.H.toarray() if hasattr(qp.H, "toarray") else np.asarray(qp.H, dtype=float)
    H = 0.5 * (H + H.T)
    scale = float(np.abs(H).max(initial=0.0))
    if scale == 0.0:
        return
    try:
        sla.cholesky(H + 1e-10 * scale * np.eye(H.shape[0]), lower=True, check_finite=False,
                     overwrite_a=True)
    except np.linalg.LinAlgError:
        raise NonConvex("the direct QP (45)–(47) is nonconvex: H = M + Mᵀ has a negative "
                        "eigenvalue (as for every μ > 0); use formulation='tresca' or "
                        "'saxce'", "nonconvex Hessian") from None


def solve_with(
    make_inner: Callable[[QP, float, int | None], Inner],
    lcp: LCP,
    *,
    backend: str,
    tol: float,
    max_iter: int | None,
    warm_start: object,
    formulation: str | None,
    accuracy: str | None,
    relax: float = 1.0,
    outer_tol: float | None = None,
    outer_max_iter: int = 200,
    polish: bool = True,
    time_limit: float = math.inf,
    blas_threads: int | None = 1,
    settings_key: tuple = (),
) -> BackendResult:
    """Run ``formulation`` on ``lcp`` with inner solvers from ``make_inner(qp, eps, max_iter)``.

    ``make_inner`` is the backend's own constructor; the rest is the same for every backend:
    the formulation, the fixed point and its relaxation, warm start from a previous
    ``Solution`` (its ``factor`` holds the inner solver), the mapping back to ``(w, z)``, and
    the time limit: a deadline ``time_limit`` seconds after the call, checked between QPs,
    each inner solve getting what remains (``inner.solve(time_limit=…)``, the solver's own
    time limit where it has one). A run that stops short of a certified point (time limit,
    a failed inner QP, a stall, the outer limit) returns the best point it computed: the
    iterate with the smallest certificate measure ``lcp.residuals(w, z).relative``.
    """
    t0 = time.perf_counter()
    if accuracy is not None and accuracy not in ACCURACY:
        raise InputError(f"accuracy: {accuracy!r} is not one of {tuple(ACCURACY)}")
    if not 0.0 < relax <= 1.0:
        raise InputError(f"relax: the under-relaxation ω must be in (0, 1], got {relax}")
    time_limit = check_time_limit(time_limit)
    eps = ACCURACY[accuracy] if accuracy is not None else tol
    outer_tol = max(tol, eps) if outer_tol is None else outer_tol
    form = _formulation(lcp, formulation, warm_start)
    if np.all(lcp.r >= 0):
        # w = 0 solves it (z = r ≥ 0, wᵀz = 0), and no QP needs to find it: with no load a
        # solver's answer is round-off around zero, which a scale-free certificate must
        # judge against nothing (the Clarabel family fails r = 0 so)
        return BackendResult(w=np.zeros(lcp.n), z=np.array(lcp.r, dtype=float),
                             status=Status.SOLVED, message="r ≥ 0: w = 0 is a solution",
                             extras=dict(formulation=form.name, trivial=True),
                             iterations=dict(outer=0, inner=0),
                             solve_time=dict(setup=time.perf_counter() - t0, solve=0.0))
    qp = form.qp()
    key = (backend, form.name, eps, max_iter, settings_key)
    state = getattr(warm_start, "factor", None)
    if isinstance(state, QPState) and state.key == key and _same_matrix(state, lcp):
        inner = state.inner
        inner.update(**qp.vectors())
        reused = True
    else:
        try:
            if form.name == Formulation.DIRECT.value:
                _check_convex(qp)
            inner = make_inner(qp, eps, max_iter)
        except NonConvex as exc:
            n = lcp.n
            return BackendResult(w=np.zeros(n), status=Status.NONCONVEX, message=str(exc),
                                 extras=dict(native_status=exc.native, formulation=form.name),
                                 iterations=dict(outer=0, inner=0),
                                 solve_time=dict(setup=time.perf_counter() - t0, solve=0.0))
        reused = False
    setup = time.perf_counter() - t0
    run = _Run(lcp, form, inner, eps=eps, outer_tol=outer_tol, relax=relax, polish=polish,
               limit=outer_max_iter if form.fixed_point else 1,
               deadline=t0 + time_limit, time_limit=time_limit, n_x=qp.n)
    # numpy's dense work here (gaps, residuals, the polish solve) is small and BLAS-2 bound:
    # a multi-threaded BLAS on a busy 2-core machine made a 300 × 300 solve 37× slower
    with blas_limit(blas_threads if lcp.n >= 200 else None):
        run.loop()
    sc = getattr(form, "scales", None)
    return BackendResult(
        w=run.w if run.w is not None else np.zeros(lcp.n), z=run.z, status=run.status,
        message=run.message, basis=run.basis,
        iterations=dict(outer=run.outer, inner=run.inner_it),
        solve_time=dict(setup=setup + run.setup_t, solve=run.solve_t + run.polish_t),
        extras=dict(native_status=run.native, formulation=form.name, accuracy=accuracy,
                    eps=eps, relax=relax, reused_solver=reused, polished=run.basis is not None,
                    polish_time=run.polish_t, residual_history=run.history,
                    time_limit=time_limit,
                    scales=None if sc is None else dict(flexibility=sc.flex, force=sc.force)),
        factor=QPState(key=key, layout=lcp.layout, M=lcp.M, inner=inner),
    )


class _Run:
    """The outer loop: solve, map to ``(w, z)``, check, polish when the active set settles,
    advance the fixed point; stop at the deadline with the best point."""

    def __init__(self, lcp, form, inner, *, eps, outer_tol, relax, polish, limit, deadline,
                 time_limit, n_x):
        self.lcp, self.form, self.inner = lcp, form, inner
        self.eps, self.outer_tol, self.relax, self.polish, self.limit = (
            eps, outer_tol, relax, polish, limit)
        self.deadline, self.time_limit, self.n_x = deadline, time_limit, n_x
        self.w = self.z = self.basis = None
        self.best: tuple[float, np.ndarray, np.ndarray] | None = None
        self.status, self.message, self.native = Status.ITERATION_LIMIT, "", ""
        self.outer = self.inner_it = 0
        self.setup_t = self.solve_t = self.polish_t = 0.0
        self.history: list[float] = []
        self._tried: list[np.ndarray] = []
        self._scaled = None
        self._guess_units = None

    def _remaining(self) -> float:
        return self.deadline - time.perf_counter()

    def _consider(self, w, z):
        """The certificate's residuals of an iterate; the best one is kept."""
        res = self.lcp.residuals(w, z)
        if self.best is None or res.relative < self.best[0]:
            self.best = (res.relative, w, z)
        return res

    def _stop(self, status: Status, message: str):
        """End without a certified point: the best iterate is the answer."""
        self.status, self.message = status, message
        if self.best is not None:
            self.w, self.z = self.best[1], self.best[2]
            self.message += f"; best point returned (certificate measure {self.best[0]:.2e})"
        else:
            self.w, self.z = np.zeros(self.lcp.n), self.lcp.r.copy()
            self.message += "; no usable iterate: w = 0 returned"
        self.basis = None

    def _units(self):
        if self._guess_units is None:
            self._guess_units = guess_units(self.lcp)
        return self._guess_units

    def _scaled_lcp(self):
        if self._scaled is None:
            form = self.form
            Ms = getattr(form, "Ms", None)
            if Ms is None:
                Ms = scaled_matrix(self.lcp, form.sw, form.sz)
            self._scaled = (form.sw, form.sz, Ms)
        return self._scaled

    def _try_polish(self, better_than: float | None = None) -> bool:
        """Polish; keep the result if it passes (and, given ``better_than``, improves on
        that certificate measure). Skipped once the deadline has passed."""
        if self._remaining() <= 0:
            return False
        t0 = time.perf_counter()
        scaled = self._scaled_lcp()
        guess = guess_basis(self.lcp, self.w, self.z, self._units())
        if any(np.array_equal(guess, b) for b in self._tried):
            self.polish_t += time.perf_counter() - t0
            return False
        self._tried.append(guess)
        out = polish(self.lcp, self.w, self.z, scaled, self._units())
        ok = False
        if out is not None:
            res = self._consider(out[0], out[1])
            if res.passes(self.outer_tol) and (better_than is None
                                               or res.relative < better_than):
                self.w, self.z, self.basis = out
                ok = True
        self.polish_t += time.perf_counter() - t0
        return ok

    def loop(self) -> None:
        form, lcp, last_guess = self.form, self.lcp, None
        for outer in range(1, self.limit + 1):
            remaining = self._remaining()
            if remaining <= 0 and self.best is not None:
                self._stop(Status.TIME_LIMIT, f"time limit of {self.time_limit:g} s reached "
                                              f"after {outer - 1} QP(s)")
                return
            self.outer = outer
            # the first QP always runs (with at least MIN_SLICE of native time) so that there
            # is a point to return
            res = self.inner.solve(time_limit=max(remaining, MIN_SLICE))
            self.solve_t += res.solve_time
            self.setup_t += res.setup_time
            self.inner_it += res.iterations
            self.native = res.native
            x = np.asarray(res.x, dtype=float)
            y = np.asarray(res.y, dtype=float)
            finite = x.shape == (self.n_x,) and bool(np.all(np.isfinite(x))
                                                      and np.all(np.isfinite(y)))
            q = -y if finite else None
            resid = None
            if finite:
                w, z = form.point(x, q)
                resid = self._consider(w, z)
            status = res.status
            if status is Status.SOLVED and resid is None:
                status = Status.NUMERICAL_ERROR  # a claim of success without a usable point
            if status is not Status.SOLVED:
                self._stop(status, f"inner QP {outer}: {res.native}")
                return
            self.w, self.z = w, z
            self.history.append(resid.relative)
            if resid.passes(self.outer_tol):
                # converged: the exact point on the same active set, where it is better (the
                # residual can pass while forces are off by residual / flexibility)
                if self.polish:
                    self._try_polish(better_than=resid.relative)
                self.status = Status.SOLVED
                return
            guess = guess_basis(lcp, self.w, self.z, self._units())
            h = self.history
            # no progress: the best residual of the last STALL QPs is not 1 % below the best
            # before them (the inner accuracy is the limit, or the fixed point cycles)
            stalled = len(h) > STALL and min(h[-STALL:]) >= 0.99 * min(h[:-STALL])
            settled = not form.fixed_point or stalled or (
                last_guess is not None and np.array_equal(guess, last_guess))
            if self.polish and settled and self._try_polish():
                self.status = Status.SOLVED
                return
            if not form.fixed_point:
                self.status = Status.SOLVED  # the inner solver's claim; the certificate decides
                return
            if stalled:
                self._stop(Status.NOT_CONVERGED,
                           f"fixed point stalled after {outer} QPs at certificate measure "
                           f"{min(h):.2e} (no progress in {STALL} QPs; inner accuracy "
                           f"{self.eps:g})")
                return
            last_guess = guess
            self.inner.update(**form.advance(x, q, self.relax))
        if self.polish and self._try_polish():
            self.status = Status.SOLVED
            return
        self._stop(Status.ITERATION_LIMIT,
                   f"fixed point: no convergence in {self.limit} QPs (ω = {self.relax})")


def _same_matrix(state: QPState, lcp: LCP) -> bool:
    """The inner solver's matrices are those of ``lcp``: same problem object (the convex
    formulations use only B, A, μ), or an equal ``M`` (direct)."""
    if state.layout is not lcp.layout:
        return False
    if lcp.layout is not None and lcp.layout.physical and state.key[1] != "direct":
        return True
    return state.M is lcp.M or np.array_equal(state.M, lcp.M)


def qp_backend(
    name: str,
    inner: InnerFactory,
    check: Callable[[dict], None],
    *,
    label: Callable[[dict], str] | None = None,
    finish: Callable[[BackendResult, dict], None] | None = None,
    doc: str = "",
) -> Callable[..., BackendResult]:
    """The ``solve`` function of a QP backend (the registry's contract), made from what
    differs between backends: its ``name``, its constructor of inner solvers ``inner(qp, eps,
    max_iter, native)``, ``check(native)`` (raises :class:`~lcpfric.InputError` for an
    unknown native option before anything runs), ``label(native)`` (the backend's name as
    reported, default ``name``), ``finish(result, native)`` (adds to the result's extras) and
    ``doc``, the rest of its docstring. The options every QP backend takes are listed in
    :mod:`lcpfric.backends.qp`; the rest (``**native``) are the solver's."""

    def solve(
        lcp: LCP,
        *,
        tol: float,
        max_iter: int | None = None,
        warm_start: object = None,
        time_limit: float = math.inf,
        formulation: str | None = None,
        accuracy: str | None = None,
        relax: float = 1.0,
        outer_tol: float | None = None,
        outer_max_iter: int = 200,
        polish: bool = True,
        **native: object,
    ) -> BackendResult:
        check(native)
        result = solve_with(
            lambda qp, eps, mi: inner(qp, eps, mi, native), lcp,
            backend=name if label is None else label(native), tol=tol, max_iter=max_iter,
            warm_start=warm_start, formulation=formulation, accuracy=accuracy, relax=relax,
            outer_tol=outer_tol, outer_max_iter=outer_max_iter, polish=polish,
            time_limit=time_limit, settings_key=(repr(sorted(native.items())),),
        )
        if finish is not None:
            finish(result, native)
        return result

    solve.__doc__ = (f"Solve ``lcp`` with {name} on ``formulation`` (see "
                     f":mod:`lcpfric.backends.qp` for the options every QP backend takes).\n\n"
                     f"    {doc}")
    solve.__qualname__ = solve.__name__ = "solve"
    solve.__module__ = getattr(inner, "__module__", __name__)
    return solve

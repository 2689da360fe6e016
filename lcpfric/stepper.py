"""Follow a load history: the sensitivity stepper of the paper (§3–4, eq. (48)–(66)).

``strategy="sensitivity"`` (FORMULATION.md §5). From the state at ``λ_t`` the increment LCP
has ``r(Δλ) = r₀ + Δλ g`` (``g = dr/dλ``, eq. (56), signed by the segment's direction). Each
step

1. solves the rate problem at ``Δλ = 0`` over the nodes whose pairs are degenerate there
   (:func:`~lcpfric.rate.rate_solutions`): none → a **jump**, several → a **branching**,
   reported as events with the nodes involved (skipped, and so not detected, when more
   than 256 status combinations would have to be tried; ``Step.rate_solutions`` records
   the count, −1 where skipped);
2. finds the basis of the increment LCP for small ``Δλ > 0``:

   * *predicted* (``predict=True``, the default for Lemke): the last basis with the last
     event's pair exchanged — the complementary pivot a warm-started Lemke makes from it —
     (a closing node tries stick, slip+, slip− in turn; at a segment's start the last basis,
     then its slipping nodes stuck), or else the rate problem's unique solution;
   * otherwise, or when no prediction holds: the backend solves the increment LCP at a trial
     ``Δλ*`` (the last step's increment, capped at the segment end), warm-started from the
     last solution, and its basis is taken (the backend's own, or identified from the
     values, :func:`~lcpfric.rate.active_set`);

3. checks that this basis holds at ``Δλ = 0``: ``x₀ = C⁻¹r₀`` feasible, equal to the
   current state (not another solution of the same LCP) and feasible for a positive
   increment. If a trial's basis does not, an event lies inside ``(0, Δλ*)`` and the
   directional basis of step 1 is used instead (or, when the rate problem was too large to
   enumerate, ``Δλ*`` is halved, and a trial that shrinks below ``min_increment`` is
   reported as a jump);
4. takes ``dx/dλ = C⁻¹ g`` and the ratio test for the next event, capped at the segment
   end, and sets the state at the event to ``x₀ + Δλ dx/dλ``, certified by its residuals
   (a warm-started backend solve replaces it if it does not pass).

``C⁻¹`` comes from one :class:`~lcpfric.basis.BasisFactor` carried along the path: an LU of
some earlier basis, updated by the Woodbury formula in the few columns where the current one
differs, so that a step costs O(n²) (one triangular solve for ``r₀``; ``C₀⁻¹ g`` is kept)
and an LU (of the block of basic ``w`` only) is needed only every ``n/8`` exchanged
columns or so.

Within a step the basis is fixed, every basic value is linear in Δλ and each slipping node
slips one way, so the steps reproduce the quasi-static path exactly.

``strategy="fixed"``: ``increments`` equal increments per segment, each one LCP solve; the
basis changes wherever it will inside an increment (the paper's point).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ._segment import sensitivity_segment
from ._threads import blas_limit
from .backends import solve
from .basis import BasisFactor
from .certificate import problem_scales
from .errors import InputError, SolveFailed
from .loads import LoadHistory
from .path import Change, Event, EventKind, Failure, Path, Step
from .problem import ContactProblem
from .rate import active_set
from .scaling import rhs_level
from .sensitivity import node_status
from .solution import Status

__all__ = ["follow"]

_STRATEGIES = ("sensitivity", "fixed")
def _total(v) -> float:
    return float(sum(v.values())) if isinstance(v, dict) else float(v)


class _Run:
    """Mutable bookkeeping of one :func:`follow` call."""

    def __init__(self, problem, history, backend, tol, native):
        self.problem, self.history, self.backend = problem, history, backend
        self.tol, self.native = tol, native
        self.max_steps = 10_000
        self.deadline = math.inf
        self.level = None  # the level of the problem's data (_data_level)
        self.step_scales = None  # the current step's (sensitivity_segment)
        self.g = problem.load_direction()
        self.steps: list[Step] = []
        self.prev_sol = None
        self.iters, self.time, self.nsolves = 0, 0.0, 0
        self.predict = False
        self.factor = None  # BasisFactor of the last basis factorized
        self.basis = None  # the last step's basis

    def scales(self, lcp, w):
        """The scales the zero tests at the state ``w`` take (:func:`_data_level`)."""
        return problem_scales(lcp.units, lcp.r, w, level=self.level)

    def factor_for(self, lcp, basis):
        """A :class:`~lcpfric.basis.BasisFactor` of ``basis``, updated from the last one."""
        if self.factor is None or self.factor.M is not lcp.M:
            return BasisFactor(lcp, basis)
        return self.factor.with_basis(basis)

    def _within_budget(self, load):
        if len(self.steps) > self.max_steps:
            raise _Failed(Failure(len(self.steps), load, f"more than {self.max_steps} steps",
                                  status=Status.ITERATION_LIMIT))
        if time.perf_counter() > self.deadline:
            raise _Failed(Failure(len(self.steps), load, "the path's time limit was reached",
                                  status=Status.TIME_LIMIT))

    def lcp(self, state, load):
        self._within_budget(load)
        return self.problem.lcp(state, load)

    def solve(self, lcp, load):
        self._within_budget(load)
        left = self.deadline - time.perf_counter()
        limit = None if left > 3600.0 else max(left, 1e-3)  # None: the solve's own default
        sol = solve(lcp, self.backend, tol=self.tol, warm_start=self.prev_sol, time_limit=limit,
                    **self.native)
        self.iters += int(_total(sol.iterations))
        self.time += _total(sol.solve_time)
        self.nsolves += 1
        if not sol.found:
            raise _Failed(Failure(len(self.steps), load, f"{sol.status}: {sol.message}", sol,
                                  status=sol.status))
        self.prev_sol = sol
        return sol

    def record(self, seg, load, incr, event, basis, status, state, breakdown=None,
               source="", rate=0):
        hist = self.history
        t = hist.knot_times[0] if seg < 0 else hist.time_of(seg, load)
        self.steps.append(Step(
            index=len(self.steps), segment=seg, time=float(t), load=float(load),
            increment=float(incr), event=event, basis=np.asarray(basis, bool),
            status=tuple(status), P=state.P, S_T=state.S_T, D_n=state.gap, slip=state.slip,
            q=state.q, iterations=self.iters, solve_time=self.time, solves=self.nsolves,
            breakdown=breakdown, basis_source=source, rate_solutions=rate,
        ))
        self.basis = np.asarray(basis, bool)
        self.iters, self.time, self.nsolves = 0, 0.0, 0


class _Failed(Exception):
    def __init__(self, failure: Failure):
        super().__init__(failure.message)
        self.failure = failure


def _fixed_segment(run, state, seg, a, b, n):
    problem = run.problem
    g = (1.0 if b > a else -1.0) * run.g
    for j in range(1, n + 1):
        lam1 = b if j == n else a + (b - a) * j / n
        lcp1 = run.lcp(state, lam1)
        sol = run.solve(lcp1, lam1)
        basis = sol.basis if sol.basis is not None else active_set(
            lcp1, sol.w, sol.z, g, scales=run.scales(lcp1, sol.w)).basis
        status = node_status(lcp1, sol.w, sol.z, start=(state.P, state.S_T),
                             load_step=lam1 - state.load, cert_tol=run.tol, g=run.g)
        state = problem.advance(state, sol, lam1)
        kind = EventKind.SEGMENT_END if j == n else EventKind.INCREMENT
        run.record(seg, lam1, (b - a) / n, Event(kind), basis, status, state)
    return state


def _data_level(problem, history):
    """The level of the problem's data the stepper's zero tests take (with the state's own
    size, :func:`lcpfric.certificate.problem_scales`): the data ``|r|`` of the unloaded body
    plus the largest ``|λ|`` of the history times ``|g|``. An increment LCP at a state with
    no force and no gap has no scale of its own; the whole problem has, in any units."""
    span = float(np.abs(history.knots).max())
    base = problem.lcp()
    return rhs_level(base.units, np.abs(base.r) + span * np.abs(problem.load_direction()))


def _with_changes(steps):
    """Fill each step's event with the status changes into the next step."""
    out = list(steps)
    for j in range(len(out) - 1):
        s, nxt = out[j], out[j + 1]
        ev = s.event
        named = set(ev.nodes) if ev.kind is EventKind.STATUS_CHANGE else set()
        ch = tuple(Change(i, x, y, i in named and (not ev.expected or y in ev.expected))
                   for i, (x, y) in enumerate(zip(s.status, nxt.status, strict=True)) if x != y)
        if ev.kind is EventKind.INCREMENT and ch:
            ev = dataclasses.replace(ev, kind=EventKind.STATUS_CHANGE)
        out[j] = dataclasses.replace(s, event=dataclasses.replace(
            ev, changes=ch, nodes=ev.nodes or tuple(c.node for c in ch)))
    return tuple(out)


def follow(problem, history, backend="lemke", strategy: str = "sensitivity", *,
           first_increment: float | None = None, tol: float = 1e-10,
           on_failure: str = "raise", increments: int | None = None,
           on_breakdown: str = "continue", min_increment: float = 1e-9,
           blas_threads: int | None = 1, max_steps: int | None = None,
           predict: bool | None = None, time_limit: float | None = None,
           **native) -> Path:
    """Follow ``history`` on ``problem`` and return the :class:`~lcpfric.Path`.

    Returns a :class:`~lcpfric.path.Path` (see :mod:`lcpfric.path`); for example::

        >>> from lcpfric import springs
        >>> path = follow(springs.two_nodes(), [0, 1, -1])
        >>> [(round(s.load, 4), s.event.kind.value) for s in path.steps]
        ... # doctest: +NORMALIZE_WHITESPACE
        [(0.0, 'preload'), (0.3, 'status change'), (0.4125, 'status change'),
         (1.0, 'segment end'), (0.4, 'status change'), (0.175, 'status change'),
         (-1.0, 'segment end')]
        >>> [c.how for c in path.steps[1].event.changes]
        ['stick → slip+']

    Parameters
    ----------
    problem : ContactProblem
    history : LoadHistory or sequence of λ values
    backend : str or callable
        Any name of :func:`~lcpfric.available_backends` (or a backend function).
    strategy : {"sensitivity", "fixed"}
    first_increment : float, optional
        The first trial Δλ of each segment (> 0; default 1 % of the segment, as the paper's
        ``0.01 λ₁``).
    tol : float
        Certificate tolerance of every solve.
    on_failure : {"raise", "record"}
        A failed solve raises :class:`~lcpfric.SolveFailed` (naming the step and λ, with the
        partial path in ``.path``) or ends the path with ``Path.failure`` set.
    increments : int, optional
        Increments per segment for ``strategy="fixed"`` (default 10).
    on_breakdown : {"continue", "stop"}
        After a jump, branching or singular basis (always recorded as an event): continue
        along the backend's solution, or stop with ``Path.stopped`` set.
    min_increment : float
        Relative to the segment length: the smallest trial increment before a jump is
        reported (used when the rate problem is too large to enumerate).
    time_limit : float, optional
        Seconds for the whole path (default: none); past it the path ends as a failure
        with ``Status.TIME_LIMIT`` (raised or recorded, as ``on_failure`` says). Each solve
        also has its own limit (:func:`~lcpfric.backends.default_time_limit`, or less when
        the path's time is nearly up).
    max_steps : int, optional
        A path longer than this is recorded as a failure (a backend whose solutions never
        yield a usable basis would otherwise crawl on in minimal increments). Default:
        ``max(10 000, 20 k × segments)``, room for every node to change status a few times
        per segment (the k = 400 chain's full cycle takes 1133 steps).
    predict : bool, optional
        Take each step's basis from the last event's pivot (see the module docstring)
        before asking the backend. Default: for ``"lemke"``, whose warm-started solve makes
        that very pivot; off for the other backends, so that each finds its own basis.
    blas_threads : int or None
        BLAS threads while following (through threadpoolctl, when installed). The many
        small factorizations of a path run fastest on one thread; multithreaded LU of a
        few hundred unknowns can be 10–100× slower on a busy machine. None: leave as is.
    **native
        Passed to the backend.
    """
    if not isinstance(problem, ContactProblem):
        raise InputError(f"problem: follow needs a ContactProblem (its load pattern is what λ "
                         f"scales), got {type(problem).__name__}")
    if not isinstance(history, LoadHistory):
        history = LoadHistory(history)
    if not np.any(problem.load_direction()):
        raise InputError("problem: no load pattern (dF_n, dF_t and dHF are all zero), so the "
                         "load history has nothing to scale; give the problem a load pattern")
    if time_limit is not None and not (isinstance(time_limit, int | float)
                                       and time_limit > 0):
        raise InputError(f"time_limit: must be seconds > 0, got {time_limit!r}")
    if strategy not in _STRATEGIES:
        raise InputError(f"strategy: expected one of {_STRATEGIES}, got {strategy!r}")
    if on_failure not in ("raise", "record"):
        raise InputError(f"on_failure: expected 'raise' or 'record', got {on_failure!r}")
    if on_breakdown not in ("continue", "stop"):
        raise InputError(f"on_breakdown: expected 'continue' or 'stop', got {on_breakdown!r}")
    if first_increment is not None and not (np.isfinite(first_increment)
                                            and first_increment > 0):
        raise InputError(f"first_increment: must be a finite Δλ > 0, got {first_increment!r}")
    if increments is not None and not (isinstance(increments, int | np.integer)
                                       and increments >= 1):
        raise InputError(f"increments: must be an integer ≥ 1, got {increments!r}")
    if not (min_increment > 0):
        raise InputError(f"min_increment: must be > 0, got {min_increment!r}")
    if max_steps is not None and not (isinstance(max_steps, int | np.integer)
                                      and max_steps >= 1):
        raise InputError(f"max_steps: must be an integer ≥ 1, got {max_steps!r}")
    name = backend if isinstance(backend, str) else getattr(backend, "__name__", "custom")
    run = _Run(problem, history, backend, tol, native)
    run.deadline = math.inf if time_limit is None else time.perf_counter() + time_limit
    run.level = _data_level(problem, history)
    run.max_steps = int(max_steps) if max_steps is not None else max(
        10_000, 20 * problem.k * len(history.segments))
    run.predict = bool(backend == "lemke") if predict is None else bool(predict)
    failure = stopped = None
    with blas_limit(blas_threads):
        try:
            stopped = _follow(run, strategy, first_increment, increments, min_increment,
                              on_breakdown)
        except _Failed as exc:
            failure = exc.failure
    path = Path(problem, history, name, strategy, _with_changes(run.steps), failure, stopped)
    if failure is not None and on_failure == "raise":
        raise SolveFailed(f"step {failure.step}: the solve at λ = {failure.load:.12g} failed "
                          f"({failure.message})", failure.solution, path)
    return path


def _follow(run, strategy, first_increment, increments, min_increment, on_breakdown):
    """The preload, then every segment; returns the breakdown it stopped at, if any."""
    problem, history = run.problem, run.history
    lam0 = history.start
    lcp = run.lcp(None, lam0)
    sol = run.solve(lcp, lam0)
    state = problem.advance(None, sol, lam0)
    run.record(-1, lam0, lam0, Event(EventKind.PRELOAD),
               sol.basis if sol.basis is not None else np.zeros(lcp.n, bool),
               node_status(lcp, sol.w, sol.z, cert_tol=run.tol), state)
    for seg, (a, b) in enumerate(history.segments):
        if strategy == "fixed":
            state = _fixed_segment(run, state, seg, a, b, increments or 10)
            continue
        h0 = first_increment if first_increment is not None else 0.01 * abs(b - a)
        state, stopped = sensitivity_segment(run, state, seg, a, b, h0, min_increment,
                                              on_breakdown)
        if stopped is not None:
            return stopped
    return None

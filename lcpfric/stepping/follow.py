"""Follow a load history: :func:`follow` and the table of strategies (the algorithm is
described in :mod:`lcpfric.stepping`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..backends import capabilities
from ..errors import InputError, SolveFailed
from ..problem import ContactProblem, ContactState
from ..threads import blas_limit
from .loads import LoadHistory, PatternHistory
from .path import Change, Event, EventKind, Path, Step
from .run import (
    Failed,
    OnBreakdown,
    OnFailure,
    Run,
    Settings,
    Strategy,
    as_option,
    data_level,
    deadline,
)
from .segment import fixed_segment, sensitivity_segment
from .sensitivity import node_status
from .tolerances import DEFAULT, Tolerances

__all__ = ["follow", "STRATEGIES", "StrategyRow"]

@dataclass(frozen=True)
class StrategyRow:
    """How a strategy follows one segment ``(a, b)``: ``segment(run, state, index, a, b,
    arg)`` with ``arg = argument(a, b, first_increment, increments)``."""

    segment: Callable
    argument: Callable[[float, float, float | None, int | None], float | int]


#: One row per strategy (a new strategy: a segment function and a row here).
STRATEGIES: dict[Strategy, StrategyRow] = {
    # the first trial increment: 1 % of the segment by default, as the paper's 0.01 λ₁
    Strategy.SENSITIVITY: StrategyRow(
        sensitivity_segment, lambda a, b, first, n: first if first is not None
        else 0.01 * abs(b - a)),
    # equal increments: 10 per segment by default
    Strategy.FIXED: StrategyRow(fixed_segment, lambda a, b, first, n: n or 10),
}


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


def _predicts(backend) -> bool:
    """Whether the backend declares that its solutions carry the complementary basis a
    warm-started solve pivots from (:class:`~lcpfric.backends.Capabilities`): then the
    stepper predicts each step's basis by that pivot."""
    return capabilities(backend).returns_basis


def _positive_int(name, value):
    if value is not None and not (isinstance(value, int | np.integer) and value >= 1):
        raise InputError(f"{name}: must be an integer ≥ 1, got {value!r}")


def follow(problem, history, backend="lemke", strategy: str = "sensitivity", *,
           first_increment: float | None = None, tol: float = 1e-10,
           on_failure: str = "raise", increments: int | None = None,
           on_breakdown: str = "continue", min_increment: float = 1e-9,
           blas_threads: int | None = 1, max_steps: int | None = None,
           predict: bool | None = None, time_limit: float | None = None,
           tolerances: Tolerances = DEFAULT, start=None, until: str | None = None,
           max_cycles: int = 20, on_branching=None, **native) -> Path:
    """Follow ``history`` on ``problem`` and return the :class:`~lcpfric.Path`.

    Returns a :class:`~lcpfric.stepping.Path` (see :mod:`lcpfric.stepping.path`); for
    example::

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
        per segment (``springs.chain(400, seed=1)``'s full cycle takes 1133 steps).
    predict : bool, optional
        Take each step's basis from the last event's pivot (see :mod:`lcpfric.stepping`)
        before asking the backend. Default: what the backend's capabilities declare
        (``returns_basis``: Lemke, whose warm-started solve makes that very pivot); off for
        the others, so that each finds its own basis.
    tolerances : Tolerances
        Every threshold of the stepper (:class:`~lcpfric.stepping.Tolerances`).
    on_branching : callable, optional
        At a branching (the rate problem has several solutions, recorded as an
        :attr:`EventKind.BRANCHING` event either way), ``on_branching(options)`` receives
        each branch's node statuses (a list of tuples of :class:`~lcpfric.NodeStatus`) and
        returns the index of the branch to follow, or None for the default. Default (None):
        the path goes on along the backend's solution at a trial increment (with Lemke,
        the branch its pivoting reaches). A branch whose basis does not hold falls back to
        the default.
    until : {None, "steady"}
        ``"steady"``: traverse the history's values (the pass ``values[0] → … →
        values[-1]``, repeated as with ``LoadHistory(values, cycles=…)``) until the response
        settles (:meth:`Path.steady_state` says shakedown, cyclic slip or ratcheting: the
        state at a cycle's end repeats the one before), at most ``max_cycles`` times; the
        path's ``history`` has the cycles run. None: the history as given.
    max_cycles : int
        The cycle budget of ``until="steady"`` (default 20).
    start : Path, Step or ContactState, optional
        Continue from this state instead of applying the preload to the unloaded body:
        the last step of a :class:`~lcpfric.stepping.Path`, a :class:`~lcpfric.stepping.Step`
        or a :class:`~lcpfric.problem.ContactState` (forces, gaps, accumulated slip and
        rigid motion, e.g. one a user builds). ``history`` must start at its load. The new
        path's first step is that state (:attr:`EventKind.START`, no solve). From a path or
        a step the last basis comes too, so a history followed in two parts gives the steps
        of one part, to round-off; a ContactState carries no basis, so the first step finds
        its basis as at a segment's start after a solve (the rate problem, or a trial
        solve).
    blas_threads : int or None
        BLAS threads while following (through threadpoolctl, when installed). The many
        small factorizations of a path run fastest on one thread (``springs.chain(100,
        seed=1)``, n = 300: 2.2× slower with OpenBLAS's default threads on a 2-core machine
        busy with two other processes, 1.4× when idle). None: leave as is.
    **native
        Passed to the backend.
    """
    if not isinstance(problem, ContactProblem):
        raise InputError(f"problem: follow needs a ContactProblem (its load pattern is what λ "
                         f"scales), got {type(problem).__name__}")
    patterns = history if isinstance(history, PatternHistory) else None
    if patterns is not None:
        if np.any(problem.load_direction()):
            raise InputError("problem: it has a load pattern of its own; with a PatternHistory "
                             "every pattern is in the history (Pattern.of(problem)), so build "
                             "the problem with its preload only")
        if until is not None:
            raise InputError("until: not available with a PatternHistory (give cycles=)")
        history = patterns.time_history
        problem_of = patterns.segment_problem
    elif not isinstance(history, LoadHistory):
        history = LoadHistory(history)
    if patterns is None and not np.any(problem.load_direction()):
        raise InputError("problem: no load pattern (dF_n, dF_t and dHF are all zero), so the "
                         "load history has nothing to scale; give the problem a load pattern")
    if time_limit is not None and not (isinstance(time_limit, int | float)
                                       and time_limit > 0):
        raise InputError(f"time_limit: must be seconds > 0, got {time_limit!r}")
    if until not in (None, "steady"):
        raise InputError(f"until: expected None or 'steady', got {until!r}")
    _positive_int("max_cycles", max_cycles)
    if on_branching is not None and not callable(on_branching):
        raise InputError(f"on_branching: expected a callable or None, got "
                         f"{type(on_branching).__name__}")
    if until == "steady":
        history = LoadHistory(history.values, history.times, cycles=int(max_cycles))
    strategy = as_option(Strategy, "strategy", strategy)
    on_failure = as_option(OnFailure, "on_failure", on_failure)
    on_breakdown = as_option(OnBreakdown, "on_breakdown", on_breakdown)
    if first_increment is not None and not (np.isfinite(first_increment)
                                            and first_increment > 0):
        raise InputError(f"first_increment: must be a finite Δλ > 0, got {first_increment!r}")
    _positive_int("increments", increments)
    _positive_int("max_steps", max_steps)
    if not (min_increment > 0):
        raise InputError(f"min_increment: must be > 0, got {min_increment!r}")
    if not isinstance(tolerances, Tolerances):
        raise InputError(f"tolerances: expected a Tolerances, got {type(tolerances).__name__}")
    name = backend if isinstance(backend, str) else getattr(backend, "__name__", "custom")
    base = problem
    if patterns is not None:  # the stepper runs on each piece's problem (λ ≡ pseudo-time)
        problem = problem_of(base, 0)
    settings = Settings(
        problem=problem, history=history, backend=backend, tol=tol, native=native,
        predict=_predicts(backend) if predict is None else bool(predict),
        on_breakdown=on_breakdown, min_increment=min_increment,
        max_steps=int(max_steps) if max_steps is not None else max(
            10_000, 20 * problem.k * len(history.segments)),
        deadline=deadline(time_limit),
        level=data_level(problem, history) if patterns is None else max(
            data_level(problem_of(base, j), history) for j in range(len(history.segments))),
        tolerances=tolerances, on_branching=on_branching, pieces=patterns, base=base)
    origin = _start(problem, history, start)
    run = Run(settings)
    failure = stopped = None
    with blas_limit(blas_threads):
        try:
            stopped = _follow(run, strategy, first_increment, increments, origin,
                              until == "steady")
        except Failed as exc:
            failure = exc.failure
    if until == "steady":
        history = _cycles_run(history, run.steps[-1].time)
    path = Path(base, patterns or history, name, strategy.value, _with_changes(run.steps),
                failure, stopped)
    if failure is not None and on_failure is OnFailure.RAISE:
        raise SolveFailed(f"step {failure.step}: the solve at λ = {failure.load:.12g} failed "
                          f"({failure.message})", failure.solution, path)
    return path


def _start(problem: ContactProblem, history: LoadHistory, start):
    """``(state, basis or None, statuses)`` that ``start`` gives (None: the preload)."""
    if start is None:
        return None
    if isinstance(start, Path):
        if not start.steps:
            raise InputError("start: the path has no steps")
        start = start.steps[-1]
    if isinstance(start, Step):
        state = ContactState(start.load, start.P, start.S_T, start.D_n, start.slip, start.q)
        basis, status = np.asarray(start.basis, bool), start.status
    elif isinstance(start, ContactState):
        state, basis = start, None
        status = None
    else:
        raise InputError(f"start: expected a Path, a Step or a ContactState, got "
                         f"{type(start).__name__}")
    k, m = problem.k, problem.m
    for name, v, n in (("P", state.P, k), ("S_T", state.S_T, k), ("gap", state.gap, k),
                       ("slip", state.slip, k), ("q", state.q, m)):
        v = np.asarray(v, dtype=float)
        if v.shape != (n,) or not np.all(np.isfinite(v)):
            raise InputError(f"start: {name} must be {n} finite values for this problem, got "
                             f"shape {v.shape}")
    if basis is not None and basis.shape != (problem.layout.n,):
        raise InputError(f"start: its basis has {basis.size} entries, the problem's LCP "
                         f"{problem.layout.n}: a state of another problem?")
    if not np.isclose(state.load, history.start, rtol=1e-12, atol=1e-300):
        raise InputError(f"start: the state is at λ = {state.load:.12g}, but the history "
                         f"starts at λ = {history.start:.12g}")
    return state, basis, status


def _period_end(history: LoadHistory, seg: int) -> int | None:
    """The number of cycles complete when segment ``seg`` ends, if it ends one (else None)."""
    t0, T = history.times[0], history.times[-1] - history.times[0]
    c = (history.knot_times[seg + 1] - t0) / T
    return int(round(c)) if abs(c - round(c)) < 1e-9 and round(c) >= 1 else None


def _cycles_run(history: LoadHistory, t_end: float) -> LoadHistory:
    """``history`` cut to the cycles complete at pseudo-time ``t_end``."""
    t0, T = history.times[0], history.times[-1] - history.times[0]
    n = max(1, int(round((t_end - t0) / T)))
    return LoadHistory(history.values, history.times, cycles=n)


def _settled(run: Run) -> bool:
    """Whether the cycles followed so far have a steady response."""
    from .cycles import Response, steady_state

    s = run.settings
    path = Path(s.problem, s.history, "", "", tuple(run.steps))
    return steady_state(path).response is not Response.NOT_STEADY


def _follow(run: Run, strategy: Strategy, first_increment, increments, origin=None,
            until_steady: bool = False):
    """The preload (or the given start), then every segment (with ``until_steady``, up to
    the end of the first cycle that repeats the one before); returns the breakdown it
    stopped at, if any."""
    s = run.settings
    problem, history = s.problem, s.history
    lam0 = history.start
    if origin is None:
        lcp = run.lcp(None, lam0)
        sol = run.solve(lcp, lam0)
        state = problem.advance(None, sol, lam0)
        run.record(-1, lam0, lam0, Event(EventKind.PRELOAD),
                   sol.basis if sol.basis is not None else np.zeros(lcp.n, bool),
                   node_status(lcp, sol.w, sol.z, cert_tol=s.tol, tol=s.tolerances.status),
                   state)
    else:
        state, basis, status = origin
        lay = problem.layout
        if status is None:  # a bare state: closed nodes stick, the others are open
            lcp = run.lcp(state, lam0)
            w0, z0 = lay.point(state.P, state.S_T, state.gap)
            status = node_status(lcp, w0, z0, tol=s.tolerances.status)
        run.record(-1, lam0, 0.0, Event(EventKind.START),
                   basis if basis is not None else lay.basis(status), status, state)
    row = STRATEGIES[strategy]
    for seg, (a, b) in enumerate(history.segments):
        arg = row.argument(a, b, first_increment, increments)
        if s.pieces is not None:  # this piece's load, linear in pseudo-time
            run.settings = dataclasses.replace(
                s, problem=s.pieces.segment_problem(s.base, seg))
            if not np.any(run.settings.g):  # a dwell: no load changes, nothing happens
                state = dataclasses.replace(state, load=b)
                run.record(seg, b, b - a, Event(EventKind.SEGMENT_END), run.basis,
                           run.steps[-1].status, state)
                continue
        state, stopped = row.segment(run, state, seg, a, b, arg)
        if stopped is not None:
            return stopped
        if until_steady and (_period_end(history, seg) or 0) >= 2 and _settled(run):
            return None
    return None

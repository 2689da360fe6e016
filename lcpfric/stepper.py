"""Follow a load history: the sensitivity stepper of the paper (§3–4, eq. (48)–(66)).

``strategy="sensitivity"`` (FORMULATION.md §5). From the state at ``λ_t`` the increment LCP
has ``r(Δλ) = r₀ + Δλ g`` (``g = dr/dλ``, eq. (56), signed by the segment's direction). Each
step

1. solves the rate problem at ``Δλ = 0`` over the nodes whose pairs are degenerate there
   (:func:`~lcpfric.rate.rate_solutions`): none → a **jump**, several → a **branching**,
   reported as events with the nodes involved (skipped, and so not detected, when more
   than 256 status combinations would have to be tried);
2. solves the increment LCP at a trial ``Δλ*`` (the last step's increment, capped at the
   segment end) with the backend, warm-started from the last solution, and takes its basis
   (the backend's own, or identified from the values, :func:`~lcpfric.rate.active_set`);
3. checks that this basis also holds at ``Δλ = 0``: ``x₀ = C⁻¹r₀`` feasible, equal to the
   current state (not another solution of the same LCP) and feasible for a positive
   increment. If not, an event lies inside ``(0, Δλ*)`` and the directional basis of step 1
   is used instead (or, when the rate problem was too large to enumerate, ``Δλ*`` is
   halved, and a trial that shrinks below ``min_increment`` is reported as a jump);
4. takes ``dx/dλ = C⁻¹ g`` and the ratio test for the next event, capped at the segment
   end, and sets the state at the event to ``x₀ + Δλ dx/dλ``, certified by its residuals
   (a warm-started solve replaces it if it does not pass).

Within a step the basis is fixed, every basic value is linear in Δλ and each slipping node
slips one way, so the steps reproduce the quasi-static path exactly.

``strategy="fixed"``: ``increments`` equal increments per segment, each one LCP solve; the
basis changes wherever it will inside an increment (the paper's point).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ._threads import blas_limit
from .backends import solve
from .basis import BasisFactor
from .errors import InputError, SolveFailed
from .loads import LoadHistory
from .path import Change, Event, EventKind, Failure, Path, Step
from .rate import active_set, rate_solutions
from .sensitivity import (
    _NODE_BASIS,
    NodeStatus,
    SingularBasis,
    basic_values,
    basis_status,
    canonical_point,
    node_status,
    ratio_test,
    signed_mask,
    step_status,
)

__all__ = ["follow"]

_STRATEGIES = ("sensitivity", "fixed")
_CLOSED = (NodeStatus.STICK, NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS)
# what the ratio test's blocking variable predicts for its node's next status
_EXPECTED = {"P": (NodeStatus.OPEN,), "D_n": _CLOSED, "T+": (NodeStatus.SLIP_PLUS,),
             "T-": (NodeStatus.SLIP_MINUS,), "D_T+": (NodeStatus.STICK,),
             "D_T-": (NodeStatus.STICK,)}


def _total(v) -> float:
    return float(sum(v.values())) if isinstance(v, dict) else float(v)


class _Run:
    """Mutable bookkeeping of one :func:`follow` call."""

    def __init__(self, problem, history, backend, tol, native):
        self.problem, self.history, self.backend = problem, history, backend
        self.tol, self.native = tol, native
        self.max_steps = 10_000
        self.g = problem.load_direction()
        self.steps: list[Step] = []
        self.prev_sol = None
        self.iters, self.time, self.nsolves = 0, 0.0, 0
        self.predict = False
        self.factor = None  # BasisFactor of the last basis factorized
        self.basis = None  # the last step's basis

    def factor_for(self, lcp, basis):
        """A :class:`~lcpfric.basis.BasisFactor` of ``basis``, updated from the last one."""
        if self.factor is None or self.factor.M is not lcp.M:
            return BasisFactor(lcp, basis)
        return self.factor.with_basis(basis)

    def lcp(self, state, load):
        return self.problem.lcp(state, load)

    def solve(self, lcp, load):
        if len(self.steps) >= self.max_steps:
            raise _Failed(Failure(len(self.steps), load, f"more than {self.max_steps} steps"))
        sol = solve(lcp, self.backend, tol=self.tol, warm_start=self.prev_sol, **self.native)
        self.iters += int(_total(sol.iterations))
        self.time += _total(sol.solve_time)
        self.nsolves += 1
        if not sol.found:
            raise _Failed(Failure(len(self.steps), load, f"{sol.status}: {sol.message}", sol))
        self.prev_sol = sol
        return sol

    def record(self, seg, load, incr, event, basis, status, state, breakdown=None):
        hist = self.history
        t = hist.knot_times[0] if seg < 0 else hist.time_of(seg, load)
        self.steps.append(Step(
            index=len(self.steps), segment=seg, time=float(t), load=float(load),
            increment=float(incr), event=event, basis=np.asarray(basis, bool),
            status=tuple(status), P=state.P, S_T=state.S_T, D_n=state.gap, slip=state.slip,
            q=state.q, iterations=self.iters, solve_time=self.time, solves=self.nsolves,
            breakdown=breakdown,
        ))
        self.basis = np.asarray(basis, bool)
        self.iters, self.time, self.nsolves = 0, 0.0, 0


class _Failed(Exception):
    def __init__(self, failure: Failure):
        super().__init__(failure.message)
        self.failure = failure


def _zero_point(problem, state):
    """``(w, z)`` of the increment LCP from ``state`` at zero increment."""
    k, m, mu = problem.k, problem.m, problem.mu
    z0k, z0m = np.zeros(k), np.zeros(m)
    w = np.concatenate([state.P, state.S_T + mu * state.P, z0k, z0m, z0m])
    z = np.concatenate([state.gap, z0k, mu * state.P - state.S_T, z0m, z0m])
    return np.maximum(w, 0.0), np.maximum(z, 0.0)


def _start_on(lcp0, basis, g, w0, z0, length, tol, factor=None):
    """``(x0, dx, mask, h_event, index)`` when ``basis`` reproduces the state at zero
    increment (``x₀ = C⁻¹r₀`` feasible and equal to it, within ``max(1e-8, 100 tol)``: the
    state is only as exact as the solve that made it) and stays feasible for a positive
    increment; None otherwise. Raises SingularBasis."""
    if isinstance(factor, BasisFactor) and factor.M is lcp0.M:
        factor = factor.with_basis(basis)
        x0, dx = factor.solve(lcp0.r), factor.direction(g)
    else:
        x0, dx = basic_values(lcp0, basis, lcp0.r, g, factor=factor)
    mask = signed_mask(lcp0, basis)
    scale = max(1.0, np.abs(x0).max()) * max(1e-8, 100 * tol)
    if np.any(x0[mask] < -scale):
        return None
    k = lcp0.blocks.k
    w, z = canonical_point(lcp0, basis, x0)
    dt = (z[k:2 * k] - w[2 * k:3 * k])
    if (np.abs(w[:2 * k] - w0[:2 * k]).max() > scale
            or np.abs(z[:k] - z0[:k]).max() > scale or np.abs(dt).max() > scale):
        return None  # another solution of the same LCP: not the state we are at
    h_ev, idx = ratio_test(x0, dx, mask)
    if h_ev <= 1e-12 * length:
        return None  # feasible at zero but not beyond: the wrong directional basis
    return x0, dx, mask, h_ev, idx


def _rate_breakdown(lcp0, sols, w0, z0, atol):
    """A JUMP or BRANCHING event from the rate problem's solutions, or None."""
    k = lcp0.blocks.k
    deg = (w0 <= atol) & (z0 <= atol)
    deg_nodes = tuple(sorted({int(i % k) for i in np.flatnonzero(deg[:3 * k])}))
    if len(sols) == 0:
        return Event(EventKind.JUMP, deg_nodes,
                     message="no basis stays feasible for a small increment: the rate "
                             "problem has no solution and the state must jump")
    if len(sols) > 1:
        st = [basis_status(lcp0, s.basis) for s in sols]
        nodes = tuple(i for i in range(k) if len({x[i] for x in st}) > 1) or deg_nodes
        opts = "; ".join(", ".join(f"{i}:{x[i]}" for i in nodes) for x in st)
        return Event(EventKind.BRANCHING, nodes,
                     message=f"the rate problem has {len(sols)} solutions ({opts})")
    return None


def _with_node(basis, k, i, status):
    b = basis.copy()
    b[i], b[k + i], b[2 * k + i] = _NODE_BASIS[status]
    return b


def _after_event(basis, k, idx, label):
    """The bases the event's pivot leads to: node ``idx``'s blocking pair exchanged, i.e.
    the node in each status the blocking variable predicts (a closing node: stick first)."""
    return [_with_node(basis, k, idx % k, st) for st in _EXPECTED[label.split("[")[0]]]


def _at_reversal(basis, k):
    """Guesses at a segment's start: the last basis, then its slipping nodes stuck."""
    if basis is None:
        return []
    slipping = basis[:k] & (~basis[k:2 * k] | basis[2 * k:3 * k])
    stuck = basis.copy()
    stuck[k:2 * k][slipping] = True
    stuck[2 * k:3 * k][slipping] = False
    return [basis, stuck] if slipping.any() else [basis]


def _predicted(run, lcp0, guesses, sols, g, w0, z0, length):
    """``(basis, start, factor)`` of the first guess that holds (:func:`_start_on`), the
    unique rate-problem solution last; None if none does."""
    if sols is not None and len(sols) == 1 and sols[0].dx is not None:
        guesses = [*guesses, sols[0].basis]
    for basis in guesses:
        try:
            F = run.factor_for(lcp0, basis)
            start = _start_on(lcp0, basis, g, w0, z0, length, run.tol, factor=F)
        except SingularBasis:
            continue
        if start is not None:
            return basis, start, F
    return None


def _trial(run, state, lam, sgn, g, lcp0, w0, z0, sols, h_try, length, min_inc,
           on_breakdown):
    """The backend's solve at a trial increment, halved until its basis holds at the start
    (FORMULATION.md §5). Returns ``(basis, start, h_try, breakdown, sol, lcp_t)`` with
    ``start`` None for a jump found by the shrinking trial, or ``("stop", event)``."""
    problem, tol, breakdown = run.problem, run.tol, None
    while True:
        lcp_t = run.lcp(state, lam + sgn * h_try)
        sol = run.solve(lcp_t, lam + sgn * h_try)
        basis = sol.basis if sol.basis is not None else active_set(
            lcp_t, sol.w, sol.z, g).basis
        own = sol.factor if getattr(sol.factor, "basis", None) is not None and \
            np.array_equal(sol.factor.basis, basis) else None
        try:
            start = _start_on(lcp0, basis, g, w0, z0, length, tol,
                              factor=own or run.factor_for(lcp0, basis))
        except SingularBasis as exc:
            start, singular = None, exc
        else:
            singular = None
        if start is not None:
            return basis, start, h_try, breakdown, sol, lcp_t
        if sols is not None and len(sols) >= 1:  # the directional basis of step 1
            try:
                start = _start_on(lcp0, sols[0].basis, g, w0, z0, length, tol,
                                  factor=run.factor_for(lcp0, sols[0].basis))
            except SingularBasis:
                start = None
            if start is not None:  # the trial was beyond an event: do not offer it again
                return sols[0].basis, start, 0.0, breakdown, sol, lcp_t
        if singular is not None:
            ev = Event(EventKind.SINGULAR_BASIS, (int(singular.index % problem.k),),
                       pair=singular.label, message=str(singular))
            if on_breakdown == "stop":
                return "stop", ev
            breakdown = ev
        if h_try <= min_inc * length:
            ev = Event(EventKind.JUMP, (), message=f"the trial increment shrank to "
                       f"{h_try:.3g} with no basis valid at the start of the step")
            if on_breakdown == "stop":
                return "stop", ev
            return basis, None, h_try, ev, sol, lcp_t
        h_try = 0.5 * h_try


def _sensitivity_segment(run, state, seg, a, b, h0, min_inc, on_breakdown):
    problem, tol, k = run.problem, run.tol, run.problem.k
    sgn = 1.0 if b > a else -1.0
    g = sgn * run.g
    lam, h_prev, length = a, h0, abs(b - a)
    guesses = _at_reversal(run.basis, k) if run.predict else []
    while abs(b - lam) > 1e-14 * max(1.0, abs(b)):
        h_rem = abs(b - lam)
        lcp0 = run.lcp(state, lam)
        w0, z0 = _zero_point(problem, state)
        atol0 = 1e-9 * max(1.0, w0.max(), z0.max())
        sols = rate_solutions(lcp0, w0, z0, g, tol=1e-9, factor=run.factor)
        breakdown = None if sols is None else _rate_breakdown(lcp0, sols, w0, z0, atol0)
        if breakdown is not None and on_breakdown == "stop":
            return state, breakdown
        if breakdown is not None and breakdown.kind is EventKind.JUMP:
            h = min(h_rem, max(min_inc * length, 1e-6 * length))
            lam1 = lam + sgn * h
            lcp1 = run.lcp(state, lam1)
            sol = run.solve(lcp1, lam1)
            state = problem.advance(state, sol, lam1)
            end = abs(b - lam1) <= 1e-14 * max(1.0, abs(b))
            run.record(seg, lam1, sgn * h, Event(
                EventKind.SEGMENT_END if end else EventKind.INCREMENT),
                sol.basis if sol.basis is not None else np.zeros(lcp1.n, bool),
                node_status(lcp1, sol.w, sol.z), state, breakdown)
            lam, guesses = lam1, []
            continue
        found = None
        if breakdown is None and run.predict:
            found = _predicted(run, lcp0, guesses, sols, g, w0, z0, length)
        if found is not None:
            basis, start, run.factor = found
            h_try = 0.0
        else:
            out = _trial(run, state, lam, sgn, g, lcp0, w0, z0, sols, min(h_prev, h_rem),
                         length, min_inc, on_breakdown)
            if isinstance(out[0], str):
                return state, out[1]
            basis, start, h_try, bd, sol, lcp_t = out
            breakdown = bd or breakdown
        if start is None:  # a jump found by the shrinking trial: take the trial's solution
            lam1 = lam + sgn * h_try
            state = problem.advance(state, sol, lam1)
            run.record(seg, lam1, sgn * h_try, Event(EventKind.INCREMENT), basis,
                       node_status(lcp_t, sol.w, sol.z), state, breakdown)
            lam, guesses = lam1, []
            continue
        x0, dx, mask, h_ev, idx = start
        h = min(h_ev, h_rem)
        end = h >= h_rem * (1 - 1e-12)
        lam1 = b if end else lam + sgn * h
        h = abs(lam1 - lam)
        lcp1 = lcp0.with_rhs(lcp0.r + h * g)  # = run.lcp(state, lam1): r is linear in λ
        atol = 1e-9 * max(1.0, np.abs(x0).max())
        w1, z1 = canonical_point(lcp1, basis, x0 + h * dx, atol=atol)
        if not lcp1.residuals(w1, z1).passes(tol):
            s1 = run.solve(lcp1, lam1)
            w1, z1 = s1.w, s1.z
        status = step_status(lcp0, basis, x0, dx, h)
        state = problem.advance(state, (w1, z1), lam1)
        if end:
            ev, guesses = Event(EventKind.SEGMENT_END), []
        else:
            label = lcp0.blocks.label(idx, "w" if basis[idx] else "z")
            ev = Event(EventKind.STATUS_CHANGE, (int(idx % k),), pair=label,
                       expected=_EXPECTED[label.split("[")[0]])
            guesses = _after_event(basis, k, idx, label) if run.predict else []
        run.record(seg, lam1, sgn * h, ev, basis, status, state, breakdown)
        lam, h_prev = lam1, max(h, h_try) if h > 0 else h_prev
    return state, None


def _fixed_segment(run, state, seg, a, b, n):
    problem = run.problem
    g = (1.0 if b > a else -1.0) * run.g
    for j in range(1, n + 1):
        lam1 = b if j == n else a + (b - a) * j / n
        lcp1 = run.lcp(state, lam1)
        sol = run.solve(lcp1, lam1)
        basis = sol.basis if sol.basis is not None else active_set(lcp1, sol.w, sol.z, g).basis
        status = node_status(lcp1, sol.w, sol.z)
        state = problem.advance(state, sol, lam1)
        kind = EventKind.SEGMENT_END if j == n else EventKind.INCREMENT
        run.record(seg, lam1, (b - a) / n, Event(kind), basis, status, state)
    return state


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
           blas_threads: int | None = 1, max_steps: int = 10_000, predict: bool | None = None,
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
    max_steps : int
        A path longer than this is recorded as a failure (a backend whose solutions never
        yield a usable basis would otherwise crawl on in minimal increments).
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
    if not isinstance(history, LoadHistory):
        history = LoadHistory(history)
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
    name = backend if isinstance(backend, str) else getattr(backend, "__name__", "custom")
    run = _Run(problem, history, backend, tol, native)
    run.max_steps = int(max_steps)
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
               node_status(lcp, sol.w, sol.z), state)
    for seg, (a, b) in enumerate(history.segments):
        if strategy == "fixed":
            state = _fixed_segment(run, state, seg, a, b, increments or 10)
            continue
        h0 = first_increment if first_increment is not None else 0.01 * abs(b - a)
        state, stopped = _sensitivity_segment(run, state, seg, a, b, h0, min_increment,
                                              on_breakdown)
        if stopped is not None:
            return stopped
    return None

"""One segment of the history: the sensitivity strategy (the algorithm is described in
:mod:`lcpfric.stepping`: the rate problem, the predicted or trial basis, the ratio test) and
the fixed-increment strategy."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..layout import Layout, NodeStatus
from ..problem import ContactState
from ..solution import Solution, Status
from .basis import BasisFactor, SingularBasis
from .path import BasisSource, Event, EventKind, Failure
from .rate import RateSolution, active_set, rate_solutions, zero_tolerance
from .run import Failed, OnBreakdown, Run
from .sensitivity import basic_values, canonical_point, node_status, ratio_test, step_status

__all__ = ["sensitivity_segment", "fixed_segment"]

_CLOSED = (NodeStatus.STICK, NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS)
# what the ratio test's blocking variable predicts for its node's next status
_EXPECTED = {"P": (NodeStatus.OPEN,), "D_n": _CLOSED, "T+": (NodeStatus.SLIP_PLUS,),
             "T-": (NodeStatus.SLIP_MINUS,), "D_T+": (NodeStatus.STICK,),
             "D_T-": (NodeStatus.STICK,)}


@dataclass(frozen=True, eq=False)
class Origin:
    """The increment LCP at a step's start (zero increment) and what every candidate basis
    of the step is checked against."""

    state: ContactState
    lam: float  # λ at the start
    sign: float  # +1 or −1: the segment's direction
    g: np.ndarray  # the load direction, signed by the segment's direction
    lcp: object  # the increment LCP at zero increment
    w: np.ndarray  # the state's (w, z) in it
    z: np.ndarray
    scales: object  # the zero tests' scales (Run.scales)
    length: float  # the segment's length
    rate: list[RateSolution] | None  # the rate problem's solutions (None: not enumerated)


@dataclass(frozen=True, eq=False)
class Start:
    """A basis that holds at the state and stays feasible for a positive increment: its
    basic values ``x0``, their rates ``dx``, the signed ones (``mask``) and the ratio
    test's next event ``(h_event, index)``; ``basis`` is the basis itself (the one tried,
    or the one its degenerate pivots reached, :func:`_pivot_at_start`) and ``pivots`` how
    many such pivots that took."""

    x0: np.ndarray
    dx: np.ndarray
    mask: np.ndarray
    h_event: float
    index: int | None
    basis: np.ndarray
    pivots: int = 0


@dataclass(frozen=True, eq=False)
class Found:
    """The basis a step is taken on and how it was found; ``start`` None for a jump found
    by a shrinking trial (then ``solution``, the trial's, is where the path goes)."""

    basis: np.ndarray
    start: Start | None
    source: BasisSource
    factor: BasisFactor | None = None  # to carry on (a predicted basis' factorization)
    h_trial: float = 0.0  # the trial increment that gave it (0: none)
    breakdown: Event | None = None
    solution: Solution | None = None
    lcp: object = None  # the trial's LCP


class _Stop(Exception):
    """A breakdown at which the path stops (``on_breakdown="stop"``)."""

    def __init__(self, event: Event):
        super().__init__(event.message)
        self.event = event


def _start_on(run: Run, o: Origin, basis, factor=None, *, pivot: bool = False
              ) -> Start | None:
    """The :class:`Start` of ``basis`` when it holds at the state and stays feasible for a
    positive increment; None otherwise. Raises SingularBasis.

    The state solves the increment LCP at zero increment (``z0 = M w0 + r0``, to its
    certificate), so a basis holds there exactly when every non-basic member is zero in the
    state (:meth:`Tolerances.start_zero` of the problem's scales: the state is only as exact
    as the solve that made it); its basic values ``x₀ = C⁻¹r₀`` are then the state's own.

    ``pivot``: when the basis holds but its blocking value is zero already (an event at the
    very start of the step), make that event's pivot and try again
    (:func:`_pivot_at_start`); the Start is then the basis reached."""
    return _start_from(run, o, basis, factor, set() if pivot else None)


def _start_from(run: Run, o: Origin, basis, factor, seen: set | None) -> Start | None:
    """:func:`_start_on`; ``seen``: the bases its degenerate pivots visited (None: no
    pivots)."""
    tl = run.settings.tolerances
    lcp0 = o.lcp
    x0 = np.where(basis, o.w, o.z)
    aw, az = zero_tolerance(lcp0, tl.start_zero(run.settings.tol), o.scales)
    if np.any(np.where(basis, o.z > az, o.w > aw)):
        return None  # a value the basis calls zero is not: not the state we are at
    if isinstance(factor, BasisFactor) and factor.M is lcp0.M:
        dx = factor.with_basis(basis).direction(o.g)
    else:
        (dx,) = basic_values(lcp0, basis, o.g, factor=factor, tolerances=tl)
    mask = lcp0.layout.signed(basis)
    eq = lcp0.units
    h_ev, idx = ratio_test(x0, dx, mask, unit=np.where(basis, eq.dw, eq.dz), rtol=tl.ratio,
                           tie=tl.tie)
    zw, zz = zero_tolerance(lcp0, tl.zero, o.scales)
    if idx is not None and (x0[idx] <= (zw[idx] if basis[idx] else zz[idx])
                            or h_ev <= tl.blocking * o.length):
        # the blocking value is zero already (to the rate problem's tolerance: what is left
        # is round-off): feasible at zero but not beyond, the wrong directional basis
        if seen is None:
            return None
        return _pivot_at_start(run, o, basis, idx, seen)
    return Start(x0, dx, mask, h_ev, idx, np.asarray(basis, bool))


def _pivot_at_start(run: Run, o: Origin, basis, idx: int, seen: set) -> Start | None:
    """The Start reached from ``basis`` by degenerate pivots: its blocking value ``idx`` is
    zero at the state and decreasing, so the event it names happens at a zero increment;
    the pivot :func:`_after_event` gives is made (the value leaves the basis at zero, the
    state does not change) and the basis it leads to is checked in turn, and so on for
    every event found at the start (the least index first, as the ratio test breaks ties),
    at most :attr:`Tolerances.degenerate_pivots` bases beyond the first, none twice; None
    when none of them holds.

    This is what resolves a degenerate point (several status changes at one λ, e.g. a node
    that starts to slip and, through it, a slipping neighbour whose slip rate turns) when
    the rate problem is too large to enumerate (:attr:`Tolerances.max_combinations`): a
    trial solve cannot, since on the wrong directional basis the infeasibility after an
    increment ``h`` is ``h·|x'|``, which a certified solve at a smaller ``h`` accepts all
    the more (the backend, warm-started, returns the same basis at every halving)."""
    lay = o.lcp.layout
    limit = run.settings.tolerances.degenerate_pivots
    seen.add(np.packbits(basis).tobytes())
    for nxt in _after_event(lay, basis, idx):
        key = np.packbits(nxt).tobytes()
        if key in seen or len(seen) > limit:
            continue
        try:
            st = _start_from(run, o, nxt, run.factor_for(o.lcp, nxt), seen)
        except SingularBasis:
            seen.add(key)
            continue
        if st is not None:
            return dataclasses.replace(st, pivots=st.pivots + 1)
    return None


def _rate_breakdown(o: Origin, atol) -> Event | None:
    """A JUMP or BRANCHING event from the rate problem's solutions, or None."""
    sols, lay = o.rate, o.lcp.layout
    if sols is None:
        return None
    deg = (o.w <= atol[0]) & (o.z <= atol[1])
    deg_nodes = tuple(sorted({lay.node_of(i) for i in np.flatnonzero(deg[lay.contact])}))
    if len(sols) == 0:
        return Event(EventKind.JUMP, deg_nodes,
                     message="no basis stays feasible for a small increment: the rate "
                             "problem has no solution and the state must jump")
    if len(sols) > 1:
        st = [lay.statuses(s.basis) for s in sols]
        nodes = tuple(i for i in range(lay.k) if len({x[i] for x in st}) > 1) or deg_nodes
        opts = "; ".join(", ".join(f"{i}:{x[i]}" for i in nodes) for x in st)
        return Event(EventKind.BRANCHING, nodes,
                     message=f"the rate problem has {len(sols)} solutions ({opts})")
    return None


def _jump_step(o: Origin, tol: float, h: float, h_max: float) -> float:
    """The step that carries a jump: the first of ``h, 2h, 4h, …`` (at most ``h_max``) at
    which the state no longer passes the certificate (``z₀ + h g`` on the old point), so
    that the backend's solution there is measurably another state and the jump is one
    event, not a run of steps on which the old state still passes within the tolerance."""
    lcp0, g = o.lcp, o.g
    while h < h_max and lcp0.with_rhs(lcp0.r + h * g).passes(o.w, o.z + h * g, tol):
        h = min(2.0 * h, h_max)
    return h


def _after_event(lay: Layout, basis, idx: int) -> list[np.ndarray]:
    """The bases the event's pivot leads to: node ``idx``'s blocking pair exchanged, i.e.
    the node in each status the blocking variable predicts (a closing node: stick first)."""
    node = lay.node_of(idx)
    kind = lay.kind(idx, "w" if basis[idx] else "z")
    return [lay.with_node(basis, node, st) for st in _EXPECTED[kind]]


def _at_reversal(lay: Layout, basis) -> list[np.ndarray]:
    """Guesses at a segment's start: the last basis, then its slipping nodes stuck."""
    if basis is None:
        return []
    slipping = [i for i, s in enumerate(lay.statuses(basis))
                if s in (NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS)]
    if not slipping:
        return [basis]
    stuck = basis
    for i in slipping:
        stuck = lay.with_node(stuck, i, NodeStatus.STICK)
    return [basis, stuck]


def _predicted(run: Run, o: Origin, guesses) -> Found | None:
    """The first guess that holds (:func:`_start_on`), the unique rate-problem solution
    last; when the rate problem was not enumerated, then the guesses again with their
    degenerate pivots (:func:`_pivot_at_start`); None if none does."""
    cands = [(b, BasisSource.PIVOT, False) for b in guesses]
    if o.rate is not None and len(o.rate) == 1 and o.rate[0].dx is not None:
        cands.append((o.rate[0].basis, BasisSource.RATE_PROBLEM, False))
    if o.rate is None:
        cands += [(b, BasisSource.PIVOT, True) for b in guesses]
    for basis, source, pivot in cands:
        try:
            F = run.factor_for(o.lcp, basis)
            start = _start_on(run, o, basis, factor=F, pivot=pivot)
        except SingularBasis:
            continue
        if start is not None:
            return Found(start.basis, start, source, factor=F)
    return None


def _chosen(run: Run, o: Origin, choose) -> Found | None:
    """The branch ``choose`` picks among the rate problem's solutions (it receives each
    one's node statuses and returns an index, or None for the default, the backend's
    solution at a trial increment)."""
    lay = o.lcp.layout
    options = [lay.statuses(r.basis) for r in o.rate]
    i = choose(options)
    if i is None:
        return None
    if not (isinstance(i, int | np.integer) and 0 <= i < len(options)):
        raise InputError(f"on_branching: returned {i!r}, not an index into the "
                         f"{len(options)} branches")
    basis = o.rate[int(i)].basis
    try:
        F = run.factor_for(o.lcp, basis)
        start = _start_on(run, o, basis, factor=F)
    except SingularBasis:
        return None
    if start is None:
        return None
    run.keep(F)
    return Found(basis, start, BasisSource.RATE_PROBLEM, factor=F)


def _trial(run: Run, o: Origin, h_try: float) -> Found:
    """The backend's solve at a trial increment, halved until its basis holds at the start
    (docs/formulation.md §5). A jump found by the shrinking trial has ``start`` None. Raises
    :class:`_Stop` at a breakdown when the path is to stop there."""
    s = run.settings
    breakdown = None
    while True:
        lam_t = o.lam + o.sign * h_try
        lcp_t = run.lcp(o.state, lam_t)
        sol = run.solve(lcp_t, lam_t)
        basis = sol.basis if sol.basis is not None else active_set(
            lcp_t, sol.w, sol.z, o.g, scales=run.scales(lcp_t, sol.w)).basis
        own = sol.factor if getattr(sol.factor, "basis", None) is not None and \
            np.array_equal(sol.factor.basis, basis) else None
        trial = dict(h_trial=h_try, solution=sol, lcp=lcp_t)
        try:
            start = _start_on(run, o, basis, factor=own or run.factor_for(o.lcp, basis),
                              pivot=o.rate is None)
        except SingularBasis as exc:
            start, singular = None, exc
        else:
            singular = None
        if start is not None:
            return Found(start.basis, start, BasisSource.TRIAL_SOLVE, breakdown=breakdown,
                         **trial)
        if o.rate:  # the directional basis of the rate problem
            b0 = o.rate[0].basis
            try:
                start = _start_on(run, o, b0, factor=run.factor_for(o.lcp, b0))
            except SingularBasis:
                start = None
            if start is not None:  # the trial was beyond an event: do not offer it again
                return Found(b0, start, BasisSource.RATE_PROBLEM, breakdown=breakdown,
                             solution=sol, lcp=lcp_t)
        if singular is not None:
            node = o.lcp.layout.node_of(singular.index) if singular.index >= 0 else None
            ev = Event(EventKind.SINGULAR_BASIS, () if node is None else (node,),
                       pair=singular.label, message=str(singular))
            if s.on_breakdown is OnBreakdown.STOP:
                raise _Stop(ev)
            breakdown = ev
        if h_try <= s.min_increment * o.length:
            ev = Event(EventKind.JUMP, (), message=f"the trial increment shrank to "
                       f"{h_try:.3g} with no basis valid at the start of the step")
            if s.on_breakdown is OnBreakdown.STOP:
                raise _Stop(ev)
            return Found(basis, None, BasisSource.TRIAL_SOLVE, breakdown=ev, **trial)
        h_try = 0.5 * h_try


def _take_solution(run: Run, o: Origin, seg: int, lam1: float, h: float, end: bool,
                   sol: Solution, lcp1, basis, breakdown, source=BasisSource.NONE,
                   rate: int = 0) -> ContactState:
    """Record a step that goes where the backend's solution ``sol`` (of ``lcp1``, at
    ``lam1``, an increment ``h``) says, and return the new state."""
    s = run.settings
    status = node_status(lcp1, sol.w, sol.z, start=(o.state.P, o.state.S_T),
                         load_step=o.sign * h, cert_tol=s.tol, g=o.g,
                         tol=s.tolerances.status)
    state = s.problem.advance(o.state, sol, lam1)
    kind = EventKind.SEGMENT_END if end else EventKind.INCREMENT
    run.record(seg, lam1, o.sign * h, Event(kind),
               basis if basis is not None else np.zeros(lcp1.n, bool), status, state,
               breakdown, source, rate)
    return state


def sensitivity_segment(run: Run, state: ContactState, seg: int, a: float, b: float,
                        h0: float) -> tuple[ContactState, Event | None]:
    """Follow segment ``seg`` from λ = ``a`` to ``b`` from ``state``, with first trial
    increment ``h0``. Returns the state at the end and the breakdown it stopped at (when
    ``on_breakdown`` is stop), else None."""
    s = run.settings
    tl, problem = s.tolerances, s.problem
    lay = problem.layout
    sign = 1.0 if b > a else -1.0
    g = sign * s.g
    lam, h_prev, length = a, h0, abs(b - a)
    guesses = _at_reversal(lay, run.basis) if s.predict else []
    span = max(abs(a), abs(b), length)  # λ's own scale in this segment
    stalled = 0  # shrunk-trial jumps in a row that changed no status
    try:
        while abs(b - lam) > tl.end * span:
            h_rem = abs(b - lam)
            lcp0 = run.lcp(state, lam)
            w0, z0 = lay.point(state.P, state.S_T, state.gap)
            scales = run.scales(lcp0, w0)  # this step's zero tests
            atol0 = zero_tolerance(lcp0, tl.zero, scales)
            sols = rate_solutions(lcp0, w0, z0, g, tol=tl.zero, factor=run.factor,
                                  scales=scales, max_combinations=tl.max_combinations,
                                  tolerances=tl)
            o = Origin(state, lam, sign, g, lcp0, w0, z0, scales, length, sols)
            breakdown = _rate_breakdown(o, atol0)
            rate = -1 if sols is None else len(sols)
            if breakdown is not None and s.on_breakdown is OnBreakdown.STOP:
                raise _Stop(breakdown)
            if breakdown is not None and breakdown.kind is EventKind.JUMP:
                h = _jump_step(o, s.tol, min(h_rem, max(s.min_increment * length,
                                                        tl.jump_step * length)), h_rem)
                lam1 = b if h >= h_rem else lam + sign * h
                lcp1 = run.lcp(state, lam1)
                sol = run.solve(lcp1, lam1)
                state = _take_solution(run, o, seg, lam1, h, abs(b - lam1) <= tl.end * span,
                                       sol, lcp1, sol.basis, breakdown, rate=rate)
                lam, guesses = lam1, []
                continue
            found = None
            if breakdown is None and s.predict:
                found = _predicted(run, o, guesses)
                if found is not None:
                    run.keep(found.factor)
            elif (breakdown is not None and breakdown.kind is EventKind.BRANCHING
                  and s.on_branching is not None):
                found = _chosen(run, o, s.on_branching)
            if found is None:
                found = _trial(run, o, min(h_prev, h_rem))
                breakdown = found.breakdown or breakdown
            if found.start is None:  # a jump found by the shrinking trial: take its solution
                lam1 = lam + sign * found.h_trial
                before = run.steps[-1].status if run.steps else None
                state = _take_solution(run, o, seg, lam1, found.h_trial, False,
                                       found.solution, found.lcp, found.basis, breakdown,
                                       found.source, rate)
                stalled = stalled + 1 if run.steps[-1].status == before else 0
                if stalled > tl.stalled_jumps:
                    raise Failed(Failure(
                        len(run.steps), lam1, f"no progress: {stalled} steps in a row of "
                        f"Δλ = {found.h_trial:.3g} found no basis valid at their start and "
                        f"changed no status, from λ = {lam1 - sign * stalled * found.h_trial:.12g}"
                        " (a degenerate point the stepper cannot resolve; "
                        "Tolerances.stalled_jumps)", status=Status.NOT_CONVERGED))
                lam, guesses = lam1, []
                continue
            stalled = 0
            st, basis = found.start, found.basis
            h = min(st.h_event, h_rem)
            end = h >= h_rem * (1 - tl.reach)
            lam1 = b if end else lam + sign * h
            h = abs(lam1 - lam)
            lcp1 = lcp0.with_rhs(lcp0.r + h * g)  # = run.lcp(state, lam1): r is linear in λ
            w1, z1 = canonical_point(lcp1, basis, st.x0 + h * st.dx, atol=atol0)
            if not lcp1.passes(w1, z1, s.tol):
                s1 = run.solve(lcp1, lam1)
                w1, z1 = s1.w, s1.z
            status = step_status(lcp0, basis, st.x0, st.dx, h, tol=tl.status)
            state = problem.advance(state, (w1, z1), lam1)
            if end:
                ev, guesses = Event(EventKind.SEGMENT_END), []
            else:
                of = "w" if basis[st.index] else "z"
                ev = Event(EventKind.STATUS_CHANGE, (lay.node_of(st.index),),
                           pair=lay.label(st.index, of),
                           expected=_EXPECTED[lay.kind(st.index, of)])
                guesses = _after_event(lay, basis, st.index) if s.predict else []
            run.record(seg, lam1, sign * h, ev, basis, status, state, breakdown,
                       found.source, rate)
            lam = lam1
            h_prev = max(h, found.h_trial) if h > 0 else h_prev
    except _Stop as stop:
        return state, stop.event
    return state, None


def fixed_segment(run: Run, state: ContactState, seg: int, a: float, b: float,
                  n: int) -> tuple[ContactState, None]:
    """``n`` equal increments from λ = ``a`` to ``b``, one LCP solve each (the basis
    changes wherever it will inside an increment)."""
    s = run.settings
    g = (1.0 if b > a else -1.0) * s.g
    for j in range(1, n + 1):
        lam1 = b if j == n else a + (b - a) * j / n
        lcp1 = run.lcp(state, lam1)
        sol = run.solve(lcp1, lam1)
        basis = sol.basis if sol.basis is not None else active_set(
            lcp1, sol.w, sol.z, g, scales=run.scales(lcp1, sol.w)).basis
        status = node_status(lcp1, sol.w, sol.z, start=(state.P, state.S_T),
                             load_step=lam1 - state.load, cert_tol=s.tol, g=s.g,
                             tol=s.tolerances.status)
        state = s.problem.advance(state, sol, lam1)
        kind = EventKind.SEGMENT_END if j == n else EventKind.INCREMENT
        run.record(seg, lam1, (b - a) / n, Event(kind), basis, status, state)
    return state, None

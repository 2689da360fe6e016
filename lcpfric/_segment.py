"""One segment of the sensitivity strategy (the algorithm is described in
:mod:`lcpfric.stepper`): the rate problem, the predicted or trial basis, the ratio test."""

from __future__ import annotations

import numpy as np

from .basis import BasisFactor
from .path import Event, EventKind
from .rate import active_set, rate_solutions, zero_tolerance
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

_CLOSED = (NodeStatus.STICK, NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS)
# what the ratio test's blocking variable predicts for its node's next status
_EXPECTED = {"P": (NodeStatus.OPEN,), "D_n": _CLOSED, "T+": (NodeStatus.SLIP_PLUS,),
             "T-": (NodeStatus.SLIP_MINUS,), "D_T+": (NodeStatus.STICK,),
             "D_T-": (NodeStatus.STICK,)}
_ZERO = 1e-9  # relative: a basic value this small is zero (rate_solutions' tol, as called)


def _zero_point(problem, state):
    """``(w, z)`` of the increment LCP from ``state`` at zero increment."""
    k, m, mu = problem.k, problem.m, problem.mu
    z0k, z0m = np.zeros(k), np.zeros(m)
    w = np.concatenate([state.P, state.S_T + mu * state.P, z0k, z0m, z0m])
    z = np.concatenate([state.gap, z0k, mu * state.P - state.S_T, z0m, z0m])
    return np.maximum(w, 0.0), np.maximum(z, 0.0)


def _start_on(lcp0, basis, g, w0, z0, length, tol, factor=None, scales=None):
    """``(x0, dx, mask, h_event, index)`` when ``basis`` holds at the state and stays
    feasible for a positive increment; None otherwise. Raises SingularBasis.

    The state solves the increment LCP at zero increment (``z0 = M w0 + r0``, to its
    certificate), so a basis holds there exactly when every non-basic member is zero in the
    state (within ``max(1e-8, 100 tol)`` of the problem's scales, :func:`zero_tolerance`: the
    state is only as exact as the solve that made it); its basic values ``x₀ = C⁻¹r₀`` are
    then the state's own."""
    x0 = np.where(basis, w0, z0)
    aw, az = zero_tolerance(lcp0, max(1e-8, 100 * tol), scales)
    if np.any(np.where(basis, z0 > az, w0 > aw)):
        return None  # a value the basis calls zero is not: not the state we are at
    if isinstance(factor, BasisFactor) and factor.M is lcp0.M:
        dx = factor.with_basis(basis).direction(g)
    else:
        (dx,) = basic_values(lcp0, basis, g, factor=factor)
    mask = signed_mask(lcp0, basis)
    eq = lcp0.units
    h_ev, idx = ratio_test(x0, dx, mask, unit=np.where(basis, eq.dw, eq.dz))
    zw, zz = zero_tolerance(lcp0, _ZERO, scales)
    if idx is not None and (x0[idx] <= (zw[idx] if basis[idx] else zz[idx])
                            or h_ev <= 1e-12 * length):
        # the blocking value is zero already (to the rate problem's tolerance: what is left
        # is round-off): feasible at zero but not beyond, the wrong directional basis
        return None
    return x0, dx, mask, h_ev, idx


def _rate_breakdown(lcp0, sols, w0, z0, atol):
    """A JUMP or BRANCHING event from the rate problem's solutions, or None."""
    k = lcp0.layout.k
    deg = (w0 <= atol[0]) & (z0 <= atol[1])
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


def _jump_step(lcp0, w0, z0, g, tol, h, h_max):
    """The step that carries a jump: the first of ``h, 2h, 4h, …`` (at most ``h_max``) at
    which the state no longer passes the certificate (``z₀ + h g`` on the old point), so
    that the backend's solution there is measurably another state and the jump is one
    event, not a run of steps on which the old state still passes within the tolerance."""
    while h < h_max and lcp0.with_rhs(lcp0.r + h * g).passes(w0, z0 + h * g, tol):
        h = min(2.0 * h, h_max)
    return h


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
    """``(basis, start, factor, source)`` of the first guess that holds (:func:`_start_on`),
    the unique rate-problem solution last; None if none does."""
    cands = [(b, "pivot") for b in guesses]
    if sols is not None and len(sols) == 1 and sols[0].dx is not None:
        cands.append((sols[0].basis, "rate problem"))
    for basis, source in cands:
        try:
            F = run.factor_for(lcp0, basis)
            start = _start_on(lcp0, basis, g, w0, z0, length, run.tol, factor=F,
                             scales=run.step_scales)
        except SingularBasis:
            continue
        if start is not None:
            return basis, start, F, source
    return None


def _trial(run, state, lam, sgn, g, lcp0, w0, z0, sols, h_try, length, min_inc,
           on_breakdown):
    """The backend's solve at a trial increment, halved until its basis holds at the start
    (FORMULATION.md §5). Returns ``(basis, start, h_try, breakdown, sol, lcp_t, source)`` with
    ``start`` None for a jump found by the shrinking trial, or ``("stop", event)``."""
    problem, tol, breakdown = run.problem, run.tol, None
    while True:
        lcp_t = run.lcp(state, lam + sgn * h_try)
        sol = run.solve(lcp_t, lam + sgn * h_try)
        basis = sol.basis if sol.basis is not None else active_set(
            lcp_t, sol.w, sol.z, g, scales=run.scales(lcp_t, sol.w)).basis
        own = sol.factor if getattr(sol.factor, "basis", None) is not None and \
            np.array_equal(sol.factor.basis, basis) else None
        try:
            start = _start_on(lcp0, basis, g, w0, z0, length, tol,
                              factor=own or run.factor_for(lcp0, basis), scales=run.step_scales)
        except SingularBasis as exc:
            start, singular = None, exc
        else:
            singular = None
        if start is not None:
            return basis, start, h_try, breakdown, sol, lcp_t, "trial solve"
        if sols is not None and len(sols) >= 1:  # the directional basis of step 1
            try:
                start = _start_on(lcp0, sols[0].basis, g, w0, z0, length, tol,
                                  factor=run.factor_for(lcp0, sols[0].basis),
                                  scales=run.step_scales)
            except SingularBasis:
                start = None
            if start is not None:  # the trial was beyond an event: do not offer it again
                return sols[0].basis, start, 0.0, breakdown, sol, lcp_t, "rate problem"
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
            return basis, None, h_try, ev, sol, lcp_t, "trial solve"
        h_try = 0.5 * h_try


def sensitivity_segment(run, state, seg, a, b, h0, min_inc, on_breakdown):
    problem, tol, k = run.problem, run.tol, run.problem.k
    sgn = 1.0 if b > a else -1.0
    g = sgn * run.g
    lam, h_prev, length = a, h0, abs(b - a)
    guesses = _at_reversal(run.basis, k) if run.predict else []
    span = max(abs(a), abs(b), length)  # λ's own scale in this segment
    while abs(b - lam) > 1e-14 * span:
        h_rem = abs(b - lam)
        lcp0 = run.lcp(state, lam)
        w0, z0 = _zero_point(problem, state)
        scales = run.step_scales = run.scales(lcp0, w0)  # this step's zero tests
        atol0 = zero_tolerance(lcp0, _ZERO, scales)
        sols = rate_solutions(lcp0, w0, z0, g, tol=_ZERO, factor=run.factor, scales=scales)
        breakdown = None if sols is None else _rate_breakdown(lcp0, sols, w0, z0, atol0)
        rate = -1 if sols is None else len(sols)
        if breakdown is not None and on_breakdown == "stop":
            return state, breakdown
        if breakdown is not None and breakdown.kind is EventKind.JUMP:
            h = _jump_step(lcp0, w0, z0, g, tol, min(h_rem, max(min_inc * length,
                                                                 1e-6 * length)), h_rem)
            lam1 = b if h >= h_rem else lam + sgn * h
            lcp1 = run.lcp(state, lam1)
            sol = run.solve(lcp1, lam1)
            start = (state.P, state.S_T)
            state = problem.advance(state, sol, lam1)
            end = abs(b - lam1) <= 1e-14 * span
            run.record(seg, lam1, sgn * h, Event(
                EventKind.SEGMENT_END if end else EventKind.INCREMENT),
                sol.basis if sol.basis is not None else np.zeros(lcp1.n, bool),
                node_status(lcp1, sol.w, sol.z, start=start, load_step=sgn * h,
                            cert_tol=tol, g=g), state, breakdown, rate=rate)
            lam, guesses = lam1, []
            continue
        found = None
        if breakdown is None and run.predict:
            found = _predicted(run, lcp0, guesses, sols, g, w0, z0, length)
        if found is not None:
            basis, start, run.factor, source = found
            h_try = 0.0
        else:
            out = _trial(run, state, lam, sgn, g, lcp0, w0, z0, sols, min(h_prev, h_rem),
                         length, min_inc, on_breakdown)
            if isinstance(out[0], str):
                return state, out[1]
            basis, start, h_try, bd, sol, lcp_t, source = out
            breakdown = bd or breakdown
        if start is None:  # a jump found by the shrinking trial: take the trial's solution
            lam1 = lam + sgn * h_try
            start = (state.P, state.S_T)
            state = problem.advance(state, sol, lam1)
            run.record(seg, lam1, sgn * h_try, Event(EventKind.INCREMENT), basis,
                       node_status(lcp_t, sol.w, sol.z, start=start, load_step=sgn * h_try,
                                   cert_tol=tol, g=g), state, breakdown, source, rate)
            lam, guesses = lam1, []
            continue
        x0, dx, mask, h_ev, idx = start
        h = min(h_ev, h_rem)
        end = h >= h_rem * (1 - 1e-12)
        lam1 = b if end else lam + sgn * h
        h = abs(lam1 - lam)
        lcp1 = lcp0.with_rhs(lcp0.r + h * g)  # = run.lcp(state, lam1): r is linear in λ
        w1, z1 = canonical_point(lcp1, basis, x0 + h * dx, atol=atol0)
        if not lcp1.passes(w1, z1, tol):
            s1 = run.solve(lcp1, lam1)
            w1, z1 = s1.w, s1.z
        status = step_status(lcp0, basis, x0, dx, h)
        state = problem.advance(state, (w1, z1), lam1)
        if end:
            ev, guesses = Event(EventKind.SEGMENT_END), []
        else:
            label = lcp0.layout.label(idx, "w" if basis[idx] else "z")
            ev = Event(EventKind.STATUS_CHANGE, (int(idx % k),), pair=label,
                       expected=_EXPECTED[label.split("[")[0]])
            guesses = _after_event(basis, k, idx, label) if run.predict else []
        run.record(seg, lam1, sgn * h, ev, basis, status, state, breakdown, source, rate)
        lam, h_prev = lam1, max(h, h_try) if h > 0 else h_prev
    return state, None

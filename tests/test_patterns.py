"""Non-proportional loading: several load patterns with their own amplitudes in
pseudo-time (lcpfric.stepping.PatternHistory)."""

import numpy as np
import pytest

import lcpfric
from lcpfric import springs
from lcpfric.errors import InputError
from lcpfric.stepping import Pattern, PatternHistory


def _preload_only(p):
    """``p`` with its load pattern removed (the patterns go into the history)."""
    return p.preload_only()


def _changes(path):
    """(node, new status, time) of every status change, in order."""
    return [(c.node, c.after, s.time) for s in path.steps for c in s.event.changes]


def test_one_pattern_is_the_load_history_it_generalizes():
    """A single pattern with the amplitude 0 → 1 → −1 → 1 at t = 0, 1, 2, 3 is
    ``follow(p, [0, 1, -1, 1])``: the same changes, at the times the λ of each maps to."""
    p = springs.two_nodes()
    one = lcpfric.follow(p, [0, 1, -1, 1])
    hist = PatternHistory({"Q": (Pattern.of(p), [0, 1, 2, 3], [0, 1, -1, 1])})
    two = lcpfric.follow(_preload_only(p), hist)
    lam = [s.load for s in one.steps]
    assert [c[:2] for c in _changes(two)] == [(c.node, c.after) for s in one.steps
                                             for c in s.event.changes]
    assert [hist.amplitude("Q", s.time) for s in two.steps] == pytest.approx(lam, abs=1e-12)
    forces = np.abs(one.steps[-1].P).max()
    assert np.abs(two.steps[-1].P - one.steps[-1].P).max() < 1e-12 * forces


def _out_of_phase():
    """Two nodes pressed by a preload; pattern N presses both harder (a normal force on
    each), pattern Q pulls them along the obstacle; N peaks at t = 1 and is released below
    the preload at t = 3 while Q peaks at t = 1.5 and reverses at t = 3."""
    p = springs.two_nodes()
    B, k = p.B, p.k
    N = Pattern(*np.split(B @ np.r_[-np.ones(k), np.zeros(k)], 2))
    hist = PatternHistory({
        "N": (N, [0, 1, 2, 3, 4], [0, 0.5, 0, -0.3, 0]),
        "Q": (Pattern.of(p), [0, 1.5, 3, 4], [0, 1, -1, 0]),
    })
    return _preload_only(p), hist


def test_out_of_phase_patterns_are_followed_exactly():
    """Every step's state satisfies the contact conditions at its own time, checked here
    from the totals with the load terms rebuilt from the history (gap D_n = β + F_n(t) +
    B_nn P + B_nt S_T: P ≥ 0, D_n ≥ 0, P·D_n = 0, |S_T| ≤ μP, each to 1e-10 of the
    problem's scales, the certificate's default tolerance)."""
    prob, hist = _out_of_phase()
    path = lcpfric.follow(prob, hist)
    assert path.complete and len(path.steps) > 8
    N, Q = hist.patterns["N"][0], hist.patterns["Q"][0]
    force = max(np.abs(s.P).max() for s in path.steps)
    length = float(np.abs(prob.B).max()) * force
    for s in path.steps:
        aN, aQ = hist.amplitude("N", s.time), hist.amplitude("Q", s.time)
        F_n = prob.F_n + aN * np.asarray(N.dF_n) + aQ * np.asarray(Q.dF_n)
        gap = prob.beta + F_n + prob.B_nn @ s.P + prob.B_nt @ s.S_T
        assert np.allclose(gap, s.D_n, rtol=0, atol=1e-10 * length)
        assert s.P.min() >= -1e-10 * force and gap.min() >= -1e-10 * length
        assert np.all(np.minimum(s.P / force, gap / length) <= 1e-10)
        assert np.all(np.abs(s.S_T) <= prob.mu * s.P + 1e-10 * force)


def test_out_of_phase_events_agree_with_fine_fixed_increments():
    """The same history in 400 equal increments per piece finds the same status changes,
    in the same order, each inside the increment that the fixed path reports it at."""
    prob, hist = _out_of_phase()
    exact = _changes(lcpfric.follow(prob, hist))
    n = 400
    fixed = lcpfric.follow(prob, hist, strategy="fixed", increments=n)
    coarse = _changes(fixed)
    assert [c[:2] for c in coarse] == [c[:2] for c in exact] and len(exact) >= 4
    widest = max(b - a for a, b in hist.segments) / n
    for (_, _, te), (_, _, tf) in zip(exact, coarse, strict=True):
        # a change is recorded at the end of the last step before it: the fixed path's
        # increment (tf, tf + h] holds the sensitivity path's event
        assert 0 <= te - tf <= widest + 1e-12


def test_bad_pattern_histories_are_named():
    p = springs.two_nodes()
    with pytest.raises(InputError, match="same pseudo-time"):
        PatternHistory({"a": (Pattern.of(p), [0, 1], [0, 1]), "b": (Pattern.of(p), [0, 2], [0, 1])})
    with pytest.raises(InputError, match="end where it starts"):
        PatternHistory({"a": (Pattern.of(p), [0, 1], [0, 1])}, cycles=2)
    with pytest.raises(InputError, match="Pattern"):
        PatternHistory({"a": ("dF", [0, 1], [0, 1])})
    with pytest.raises(InputError, match="load pattern of its own"):
        lcpfric.follow(p, PatternHistory({"a": (Pattern.of(p), [0, 1], [0, 1])}))
    with pytest.raises(InputError, match="Pattern.dF_n"):
        lcpfric.follow(_preload_only(p), PatternHistory({"a": (Pattern(dF_n=[1.0]), [0, 1],
                                                               [0, 1])}))


def test_an_fe_model_gives_its_patterns_to_a_pattern_history():
    """Example 1's load Q as a named pattern of its FE model: the pattern history with Q's
    amplitude 0 → λ₁ → −λ₁ → λ₁ meets the scene's events (1e-9 of λ₁: the same solves
    on the same M, reached through another parametrization)."""
    from lcpfric.scenes.layer import LAMBDA1, layer, run

    sc = layer()
    built = sc.built
    assert list(built.patterns) == ["Q"]
    hist = PatternHistory({"Q": (built.patterns["Q"], [0, 1, 2, 3],
                                 [0, LAMBDA1, -LAMBDA1, LAMBDA1])})
    path = lcpfric.follow(built.preload_problem, hist, first_increment=0.01)
    ref = run(sc).path
    got = [(c.node, c.after, hist.amplitude("Q", s.time)) for s in path.steps
           for c in s.event.changes]
    want = [(c.node, c.after, s.load) for s in ref.steps for c in s.event.changes]
    assert [g[:2] for g in got] == [w[:2] for w in want]
    assert np.allclose([g[2] for g in got], [w[2] for w in want], rtol=0, atol=1e-9 * LAMBDA1)
    assert np.all(built.preload_problem.load_direction() == 0)


def test_a_normal_load_held_while_a_tangential_one_cycles():
    """Pattern N held at 0.5 (its amplitude jumps nowhere: 0.5 from start to end) while Q
    cycles: the same path as one pattern Q on the problem whose preload includes 0.5 N."""
    p = springs.two_nodes()
    B, k = p.B, p.k
    N = Pattern(*np.split(B @ np.r_[-np.ones(k), np.zeros(k)], 2))
    held = PatternHistory({"N": (N, [0, 3], [0.5, 0.5]),
                           "Q": (Pattern.of(p), [0, 1, 2, 3], [0, 1, -1, 1])})
    path = lcpfric.follow(_preload_only(p), held)
    pressed = p.with_loads(F_n=p.F_n + 0.5 * np.asarray(N.dF_n), F_t=p.F_t + 0.5 *
                           np.asarray(N.dF_t), HF=p.HF, dF_n=p.dF_n, dF_t=p.dF_t, dHF=p.dHF)
    ref = lcpfric.follow(pressed, [0, 1, -1, 1])
    assert [c[:2] for c in _changes(path)] == [c[:2] for c in _changes(ref)]
    assert [held.amplitude("Q", s.time) for s in path.steps] == pytest.approx(
        [s.load for s in ref.steps], abs=1e-12)
    assert len(_changes(ref)) >= 4

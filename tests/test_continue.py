"""Paths that continue from a state: follow(..., start=)."""

import numpy as np
import pytest

import lcpfric
from lcpfric import springs
from lcpfric.errors import InputError
from lcpfric.problem import ContactState
from lcpfric.stepping import EventKind


def _events(path):
    """(node, new status, λ) of every status change, in order."""
    return [(c.node, c.after, s.load) for s in path.steps
            if s.event.kind is not EventKind.PRELOAD for c in s.event.changes]


@pytest.fixture(scope="module")
def scene():
    from lcpfric.scenes.layer import layer

    return layer()


def test_a_history_in_two_parts_gives_the_path_of_one(scene):
    """Example 1 at λ₁ = 3.5 (slip on every segment), cut inside the unloading at λ = −1:
    the second part, started from the first's last step, meets the same events at the same
    loads and ends in the same state. Round-off: the factorizations are rebuilt in the
    second part, so 1e-9 of the forces' scale (the flexibility's condition number, about
    2e6, times ε, with margin)."""
    sc, lam = scene, 3.5
    h0 = 0.01 * lam
    one = lcpfric.follow(sc.problem, [0, lam, -lam, lam], first_increment=h0)
    first = lcpfric.follow(sc.problem, [0, lam, -1.0], first_increment=h0)
    second = lcpfric.follow(sc.problem, [-1.0, -lam, lam], first_increment=h0, start=first)
    assert second.steps[0].event.kind is EventKind.START
    assert second.steps[0].load == -1.0 and second.steps[0].increment == 0.0
    ev1, ev2 = _events(one), _events(first) + _events(second)
    assert [e[:2] for e in ev2] == [e[:2] for e in ev1] and len(ev1) > 20
    assert np.allclose([e[2] for e in ev2], [e[2] for e in ev1], rtol=0, atol=1e-9 * lam)
    end1, end2 = one.steps[-1], second.steps[-1]
    force = np.abs(end1.P).max()
    assert np.abs(end2.P - end1.P).max() < 1e-9 * force
    assert np.abs(end2.S_T - end1.S_T).max() < 1e-9 * force
    slip = np.abs(end1.slip).max()
    assert np.abs(end2.slip - end1.slip).max() < 1e-9 * slip
    # the dissipation adds up: the start step carries none of the first part's
    e1 = one.energy.dissipation.sum()
    e2 = first.energy.dissipation.sum() + second.energy.dissipation.sum()
    assert second.energy.dissipation[0].sum() == 0.0
    assert e2 == pytest.approx(e1, rel=1e-9)


def test_a_bare_state_continues_too(scene):
    """A ContactState carries no basis: the first step finds its own, and the path is the
    same to round-off. The cut is at the reversal A, where the one-part path records the
    slipping nodes sticking (slip → stick, between its segments' steps); a path records
    changes between its own steps only, so those at the cut are left out of the
    comparison."""
    sc, lam = scene, 2.353
    h0 = 0.01 * lam
    one = lcpfric.follow(sc.problem, [0, lam, -lam], first_increment=h0)
    part = lcpfric.follow(sc.problem, [0, lam], first_increment=h0)
    st = part.steps[-1]
    state = ContactState(st.load, st.P, st.S_T, st.D_n, st.slip, st.q)
    rest = lcpfric.follow(sc.problem, [lam, -lam], first_increment=h0, start=state)
    away = lambda ev: [e[:2] for e in ev if e[2] != lam]  # noqa: E731
    assert away(_events(part) + _events(rest)) == away(_events(one))
    assert len(away(_events(one))) > 5
    force = np.abs(one.steps[-1].P).max()
    assert np.abs(rest.steps[-1].P - one.steps[-1].P).max() < 1e-9 * force


def test_bad_starts_are_named():
    prob = springs.two_nodes()
    path = lcpfric.follow(prob, [0.0, 1.0])
    with pytest.raises(InputError, match="starts at λ"):
        lcpfric.follow(prob, [0.5, -1.0], start=path)
    with pytest.raises(InputError, match="expected a Path"):
        lcpfric.follow(prob, [1.0, -1.0], start="last")
    other = springs.three_nodes()
    with pytest.raises(InputError, match="finite values for this problem"):
        lcpfric.follow(other, [1.0, -1.0], start=path)
    st = path.steps[-1]
    bad = ContactState(st.load, st.P * np.nan, st.S_T, st.D_n, st.slip, st.q)
    with pytest.raises(InputError, match="P must be"):
        lcpfric.follow(prob, [1.0, -1.0], start=bad)

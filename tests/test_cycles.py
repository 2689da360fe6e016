"""The cycles of a periodic history and its steady response (lcpfric.stepping.cycles)."""

import numpy as np
import pytest

import lcpfric
from lcpfric.errors import InputError
from lcpfric.layout import NodeStatus
from lcpfric.stepping import LoadHistory, Response

SLIP = (NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS)


def _one_node(mu, b_n, b_t, press):
    """One node, no normal–tangential coupling, pressed by ``F_n = −press`` and pulled by
    ``dF_t = 1`` per unit λ (tests/test_energy.py derives its loop)."""
    return lcpfric.ContactProblem(B_nn=[[b_n]], B_nt=[[0.0]], B_tn=[[0.0]], B_tt=[[b_t]],
                                  mu=mu, beta=[0.0], F_n=[-press], dF_t=[1.0])


def test_one_node_settles_into_its_closed_form_loop():
    """One uncoupled node (tests/test_energy.py derives it): pressed to P = N, its free slip
    cycled 0 → U → −U → U three times. The first cycle dissipates μN(U − f*) on loading and
    μN(2U − 2f*) on each of its two reversals; every later cycle 4μN(U − f*), the loop's
    area, with zero net slip: cyclic slip from the second cycle."""
    mu, b_n, b_t, press = 0.4, 2.0, 0.5, 0.6
    N, f_star = press / b_n, mu * press / b_n * b_t
    U = 3.0 * f_star
    prob = _one_node(mu, b_n, b_t, press)
    path = lcpfric.follow(prob, LoadHistory([0.0, U, -U, U], cycles=3))
    cs = path.cycles()
    assert [c.index for c in cs] == [0, 1, 2]
    loop = 4 * mu * N * (U - f_star)
    # exact to round-off: 1e-12 (Lemke and the stepper's linear updates)
    assert cs[0].total == pytest.approx(mu * N * (U - f_star) + 2 * mu * N * (2 * U - 2 * f_star),
                                        rel=1e-12)
    assert [c.total for c in cs[1:]] == pytest.approx([loop, loop], rel=1e-12)
    assert cs[0].net_slip[0] == pytest.approx(U - f_star, rel=1e-12)
    assert abs(cs[1].net_slip[0]) < 1e-12 * U and cs[1].slipped[0] == pytest.approx(
        4 * (U - f_star), rel=1e-12)
    st = path.steady_state()
    assert st.response is Response.CYCLIC_SLIP and st.from_cycle == 1 and st.cycles == 3
    assert st.dissipation == pytest.approx(loop, rel=1e-12)


def test_below_the_slip_load_it_shakes_down_at_once():
    mu, b_n, b_t, press = 0.4, 2.0, 0.5, 0.6
    f_star = mu * press / b_n * b_t
    prob = _one_node(mu, b_n, b_t, press)
    path = lcpfric.follow(prob, LoadHistory([0.0, 0.5 * f_star, -0.5 * f_star, 0.5 * f_star],
                                            cycles=2))
    st = path.steady_state()
    assert st.response is Response.SHAKEDOWN and st.from_cycle == 1
    one = lcpfric.follow(prob, [0.0, 0.5 * f_star])  # one cycle: nothing to compare with
    assert one.steady_state().response is Response.NOT_STEADY
    with pytest.raises(InputError, match="period"):
        path.cycles(period=0.0)
    with pytest.raises(InputError, match="rtol"):
        path.steady_state(rtol=0.0)


@pytest.fixture(scope="module")
def scene():
    from lcpfric.scenes.layer import layer

    return layer()


def _cycled(sc, lam, n=3):
    return lcpfric.follow(sc.problem, LoadHistory([0, lam, -lam, lam], cycles=n),
                          first_increment=0.01 * lam)


def test_example_1_shakes_down_after_the_first_unloading(scene):
    path = _cycled(scene, 2.353)
    st = path.steady_state()
    assert st.response is Response.SHAKEDOWN and st.from_cycle == 1
    cs = path.cycles()
    assert cs[0].total > 0 and cs[1].total == 0.0 and cs[2].total == 0.0
    # the first cycle slips on loading and unloading, never on reloading
    first = [path.steps[i] for i in cs[0].steps]
    assert not any(st in SLIP for s in first if s.segment == 2 for st in s.status)


def test_example_1_cycles_with_slip_above_the_threshold(scene):
    """At λ₁ = 3.2 (above the reload threshold, about 3.13 on this mesh) every cycle slips:
    two slip zones mirror each other (the mesh is symmetric about x = 0), the cycles after
    the first dissipate the same (1e-9: the round-off of a cycle's steps) and return every
    node to its slip at the cycle's start."""
    sc = scene
    path = _cycled(sc, 3.2)
    st = path.steady_state()
    assert st.response is Response.CYCLIC_SLIP and st.from_cycle == 1
    cs = path.cycles()
    assert cs[2].total == pytest.approx(cs[1].total, rel=1e-9) and cs[1].total > 0
    regions = sc.built.regions
    assert cs[1].by_region(regions) == {"interface": pytest.approx(cs[1].total, rel=1e-12)}
    assert cs[1].by_region(regions, "wear")["interface"] == pytest.approx(
        cs[1].wear.sum(), rel=1e-12)
    assert np.allclose(sum(c.wear for c in cs), path.energy.wear.sum(axis=0), rtol=1e-12)
    steps = [path.steps[i] for i in cs[1].steps]
    plus = {round(float(sc.x[n]), 9) for s in steps for n, x in enumerate(s.status)
            if x is NodeStatus.SLIP_PLUS}
    minus = {round(float(sc.x[n]), 9) for s in steps for n, x in enumerate(s.status)
             if x is NodeStatus.SLIP_MINUS}
    assert plus and minus
    assert {abs(v) for v in plus} == {abs(v) for v in minus}  # mirror images
    assert any(v < 0 for v in plus) and any(v > 0 for v in plus)  # a zone each side


def test_the_reload_threshold_is_where_the_response_changes(scene):
    """The bisection of ``reload_threshold`` (slip on the first reloading) brackets the
    amplitude at which the steady response turns from shakedown to cyclic slip."""
    from lcpfric.scenes.layer import reload_threshold

    thr, trials = reload_threshold(scene, rtol=1e-3)
    below = max(v for v, s in trials if not s)
    above = min(v for v, s in trials if s)
    assert below < thr <= above
    assert _cycled(scene, below, 2).steady_state().response is Response.SHAKEDOWN
    assert _cycled(scene, above, 2).steady_state().response is Response.CYCLIC_SLIP


def test_follow_until_steady_stops_at_the_first_repeating_cycle(scene):
    """At λ₁ = 3.2 the second cycle repeats the first's end state: ``until="steady"`` stops
    there, with the steps of two cycles followed in one go; a budget of one cycle leaves
    it not yet steady."""
    lam = 3.2
    steady = lcpfric.follow(scene.problem, [0, lam, -lam, lam], until="steady",
                            first_increment=0.01 * lam)
    assert steady.history.cycles == 2
    two = _cycled(scene, lam, 2)
    assert len(steady.steps) == len(two.steps)
    assert [s.load for s in steady.steps] == pytest.approx([s.load for s in two.steps],
                                                           abs=1e-12)
    assert steady.steady_state().response is Response.CYCLIC_SLIP
    short = lcpfric.follow(scene.problem, [0, lam, -lam, lam], until="steady", max_cycles=1,
                           first_increment=0.01 * lam)
    assert short.history.cycles == 1
    assert short.steady_state().response is Response.NOT_STEADY
    with pytest.raises(InputError, match="until"):
        lcpfric.follow(scene.problem, [0, lam], until="forever")


@pytest.mark.parametrize("scale", [1e-8, 1.0, 1e8])
def test_the_classification_and_the_loop_do_not_depend_on_units(scale):
    """The one-node loop with every load term (a displacement) times ``scale``: forces and
    slips scale with it, the loop's area with its square, and the response is cyclic slip
    from the second cycle in any units (the comparison tolerances are relative)."""
    mu, b_n, b_t, press = 0.4, 2.0, 0.5, 0.6 * scale
    N, f_star = press / b_n, mu * press / b_n * b_t
    U = 3.0 * f_star
    prob = _one_node(mu, b_n, b_t, press)
    path = lcpfric.follow(prob, LoadHistory([0.0, U, -U, U], cycles=3))
    st = path.steady_state()
    assert st.response is Response.CYCLIC_SLIP and st.from_cycle == 1
    assert st.dissipation == pytest.approx(4 * mu * N * (U - f_star), rel=1e-12)


def test_a_drift_per_cycle_is_ratcheting():
    """The classifier on a constructed record: the one-node loop's path with a slip drift
    added to every step of cycle c (c times d): forces and gaps still repeat, the net slip
    per cycle is d, so the response is ratcheting (no simple spring model here ratchets: a
    node's slip is a function of its forces and load, so only rigid-body drift can)."""
    import dataclasses

    mu, b_n, b_t, press = 0.4, 2.0, 0.5, 0.6
    f_star = mu * press / b_n * b_t
    U = 3.0 * f_star
    prob = _one_node(mu, b_n, b_t, press)
    path = lcpfric.follow(prob, LoadHistory([0.0, U, -U, U], cycles=3))
    cs = path.cycles()
    d = 0.1 * U
    steps = list(path.steps)
    for c in cs:
        for i in c.steps:
            steps[i] = dataclasses.replace(steps[i], slip=steps[i].slip + c.index * d)
    drifted = dataclasses.replace(path, steps=tuple(steps))
    st = drifted.steady_state()
    assert st.response is Response.RATCHETING and st.from_cycle == 1
    assert st.net_slip[0] == pytest.approx(d, rel=1e-9)

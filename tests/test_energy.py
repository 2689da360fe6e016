"""Dissipation, slip and wear along a path (lcpfric.stepping.energy) against closed forms."""

import numpy as np
import pytest

import lcpfric
from lcpfric.errors import InputError
from lcpfric.layout import NodeStatus


def _one_node(mu=0.4, b_n=2.0, b_t=0.5, press=0.6):
    """One node on a rigid plane, no normal–tangential coupling (B_nt = 0): pressed by the
    preload F_n = −press (so P = press / b_n throughout) and pulled tangentially by
    dF_t = 1 per unit λ (a prescribed free slip, the load term being a displacement)."""
    return lcpfric.ContactProblem(B_nn=[[b_n]], B_nt=[[0.0]], B_tn=[[0.0]], B_tt=[[b_t]],
                                  mu=mu, beta=[0.0], F_n=[-press], dF_t=[1.0])


def test_hysteresis_loop_of_one_node_matches_its_closed_form():
    """With P = N constant, the node sticks while |S_T| = |F_t − D_T| / b_t < μN, i.e. until
    the load term has moved f* = μ N b_t since the last reversal, and then slips as fast as
    F_t moves. Under 0 → U → −U → U → −U → U (U > f*) it slips U − f* on first loading and
    2U − 2f* on every later half cycle, each at |S_T| = μN: the dissipation of the first
    half cycle is μN(U − f*), of every steady cycle (unloading + reloading) 4μN(U − f*),
    the area of the (S_T, D_T) loop. The wear indicator ∫ P |ds| is the same over μ."""
    mu, b_n, b_t, press = 0.4, 2.0, 0.5, 0.6
    N = press / b_n
    f_star = mu * N * b_t
    U = 3.0 * f_star
    prob = _one_node(mu, b_n, b_t, press)
    path = lcpfric.follow(prob, [0.0, U, -U, U, -U, U])
    assert path.complete
    assert all(abs(s.P[0] - N) < 1e-12 * N for s in path.steps)  # P is constant indeed
    en = path.energy
    seg = np.array([s.segment for s in path.steps])
    per_segment = [en.dissipation[seg == j].sum() for j in range(5)]
    exact = [mu * N * (U - f_star)] + [mu * N * (2 * U - 2 * f_star)] * 4
    # Lemke's solutions and the stepper's linear updates are exact to round-off: 1e-12
    assert per_segment == pytest.approx(exact, rel=1e-12)
    assert en.dissipation[seg == 1].sum() + en.dissipation[seg == 2].sum() == pytest.approx(
        4 * mu * N * (U - f_star), rel=1e-12)
    assert en.wear.sum() == pytest.approx(en.dissipation.sum() / mu, rel=1e-12)
    # the slip path length and the net slip: U − f* out, then ∓(2U − 2f*) in turn
    assert en.accumulated_slip[-1, 0] == pytest.approx((U - f_star) + 4 * (2 * U - 2 * f_star),
                                                       rel=1e-12)
    assert path.steps[-1].slip[0] == pytest.approx(U - f_star, rel=1e-12)
    # a sticking step dissipates nothing; a slipping one dissipates μN|Δs|
    for j, s in enumerate(path.steps):
        if s.status[0] is NodeStatus.STICK:  # zero up to the round-off of a solve's D_T
            assert abs(en.dslip[j, 0]) <= 1e-12 * U
            assert en.dissipation[j, 0] <= 1e-12 * mu * N * U
        else:
            assert en.dissipation[j, 0] == pytest.approx(mu * N * abs(en.dslip[j, 0]),
                                                         rel=1e-12)


def test_no_slip_dissipates_nothing():
    mu, b_n, b_t, press = 0.4, 2.0, 0.5, 0.6
    f_star = mu * press / b_n * b_t
    path = lcpfric.follow(_one_node(mu, b_n, b_t, press), [0.0, 0.5 * f_star, -0.5 * f_star])
    assert path.complete
    # zero up to the round-off of the preload solve's D_T (ε times the load terms)
    assert np.abs(path.energy.dslip).max() <= 1e-12 * f_star
    assert path.energy.dissipation.max() <= 1e-12 * mu * press / b_n * f_star


def test_energy_in_the_tidy_table_and_by_region():
    pytest.importorskip("pandas")
    from lcpfric import springs

    prob = springs.two_nodes()
    path = lcpfric.follow(prob, [0.0, 1.0, -1.0])
    en = path.energy
    df = path.to_frame()
    for col, arr in (("dslip", en.dslip), ("dissipation", en.dissipation),
                     ("wear", en.wear)):
        assert np.allclose(df.pivot(index="step", columns="node", values=col).to_numpy(), arr)
    both = en.by_region({"all": [0, 1], "first": [0]})
    assert np.allclose(both["all"], en.total) and np.allclose(both["first"],
                                                              en.dissipation[:, 0])
    assert np.all(en.dissipation >= 0) and np.all(en.wear >= 0)
    with pytest.raises(InputError, match="measure"):
        en.wear_per_area([1.0])
    with pytest.raises(InputError, match="of"):
        en.by_region({"all": [0, 1]}, of="heat")


def test_example_1_dissipation_and_wear_per_area():
    """On Example 1 only slipping nodes dissipate, the regions' totals add up, and the wear
    per area is ∫ p |ds| with p = P / measure; the dissipation of the loading segment
    approaches its mesh limit (relative change under refinement shrinks)."""
    from lcpfric.scenes.layer import layer, run

    totals = []
    for refine in (1, 2):
        sc = layer(refine=refine)
        res = run(sc)
        en = res.path.energy
        slipping = np.array([[st in (NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS)
                              for st in s.status] for s in res.path.steps])
        # a node that does not slip dissipates nothing but the round-off of its D_T (the
        # preload solve's: ε times the data's scale, far below a slipping node's share)
        assert en.dissipation[~slipping].max() <= 1e-12 * en.dissipation.max()
        assert en.dissipation[slipping].min() > 0
        regions = sc.built.regions
        assert list(regions) == ["interface"]
        assert np.allclose(en.by_region(regions)["interface"], en.total)
        wpa = en.wear_per_area(sc.built.measure)
        assert np.allclose(wpa * sc.measure, en.wear)
        seg = np.array([s.segment for s in res.path.steps])
        totals.append([en.total[seg == j].sum() for j in range(3)])
    (l1, u1, r1), (l2, u2, r2) = totals
    assert r1 == r2 == 0.0  # no slip on reloading: shakedown after the first unloading
    # the loading and unloading dissipations agree between the two meshes to 10 % (measured
    # 8.5 %; the first-slip load moves by 0.6 %, but the slip is a small difference of large
    # displacements)
    assert l2 == pytest.approx(l1, rel=0.1) and u2 == pytest.approx(u1, rel=0.1)


@pytest.mark.slow
def test_example_1_dissipation_converges_with_the_mesh():
    """Dissipation on loading and over the whole first cycle (0 → A → B → C; the later
    cycles shake down and dissipate nothing), in units of P₀²a²/E, measured at refine 1, 2,
    4, 8 (39 … 305 nodes): loading 0.0147, 0.0159, 0.0180, 0.0188; cycle 0.0290, 0.0314,
    0.0355, 0.0369. The last halving of the spacing changes each by 4 %, so 5 % bounds
    it, and both grow toward their limits as the slip zones' ends resolve."""
    from lcpfric.scenes.layer import layer, run

    loading, cycle = [], []
    for refine in (4, 8):
        sc = layer(refine=refine)
        res = run(sc)
        seg = np.array([s.segment for s in res.path.steps])
        unit = (sc.P0 * sc.a) ** 2 / sc.params["E"]
        loading.append(res.path.energy.total[seg == 0].sum() / unit)
        cycle.append(res.path.cycles()[0].total / unit)
    for a, b in (loading, cycle):
        assert b == pytest.approx(a, rel=0.05) and b > a

"""Example 2 (valve, cotter and retainer): the scene, its mechanics checked from first
principles in this file, and the paper's statements (§4, Example 2) as far as a
representative geometry can reproduce them."""

import math

import numpy as np
import pytest

import lcpfric
from lcpfric.cli import main
from lcpfric.errors import InputError
from lcpfric.layout import NodeStatus
from lcpfric.scenes import SCENES
from lcpfric.scenes.valve import GEOMETRY, PAPER, REGIONS, SPRINGS, run, valve_cotter
from lcpfric.scenes.valve_paper import observations
from lcpfric.scenes.valve_report import cycle_rows, event_rows, increment_rows
from lcpfric.testing import time_limit

SLIP = {NodeStatus.SLIP_PLUS: 1, NodeStatus.SLIP_MINUS: -1}


@pytest.fixture(scope="module")
def scene():
    return valve_cotter()


@pytest.fixture(scope="module")
def result(scene):
    return run(scene)


def _geo(scene):
    return dict(zip(REGIONS, scene.built.model.regions, strict=True))


def _step_at(res, segment):
    """The last step of ``segment`` (the load point at its end)."""
    return [s for s in res.path.steps if s.segment == segment][-1]


def _signs(res, segment, idx):
    return np.array([[SLIP.get(s.status[i], 0) for i in idx] for s in res.path.steps
                     if s.segment == segment])


# --------------------------------------------------------------------------------- scene
def test_scene_builds_with_the_papers_contact_node_counts(scene):
    assert "valve" in SCENES
    assert tuple(len(scene.regions[n]) for n in REGIONS) == PAPER["nodes"] == (10, 14, 23)
    assert scene.problem.k == 47 and scene.problem.m == 2  # the cotter's and retainer's z
    assert scene.quads == {"valve": 412, "cotter": 132, "retainer": 92}
    bodies = scene.built.model.bodies
    for geo in scene.built.model.regions:
        a = bodies[geo.pair.contactor].mesh.p[:, geo.a]
        b = bodies[geo.pair.target].mesh.p[:, geo.b]
        assert np.abs(a - b).max() < 1e-12  # matched nodes are the same points
        assert np.abs(geo.beta).max() < 1e-12


def test_contact_normals_are_the_faces_normals(scene):
    """The flank is radial (normal ±z), the bore cylindrical (normal ±r) and the cone at
    the scene's half-angle: n ∝ (−cos α, sin α) into the cotter."""
    g = _geo(scene)
    al = math.radians(GEOMETRY["cone_angle"])
    np.testing.assert_allclose(np.abs(g[REGIONS[0]].n), [[0, 1]] * 10, atol=1e-12)
    np.testing.assert_allclose(np.abs(g[REGIONS[1]].n), [[1, 0]] * 14, atol=1e-12)
    np.testing.assert_allclose(g[REGIONS[2]].n, [[-math.cos(al), math.sin(al)]] * 23,
                               atol=1e-12)
    z = g[REGIONS[2]].x[:, 1]
    r = g[REGIONS[2]].x[:, 0]
    np.testing.assert_allclose(r, GEOMETRY["cone_radius"] + z * math.tan(al), atol=1e-12)


def test_refine_splits_every_interval(scene):
    fine = valve_cotter(refine=2)
    assert tuple(len(fine.regions[n]) for n in REGIONS) == (19, 27, 45)
    assert fine.quads == {k: 4 * v for k, v in scene.quads.items()}


@pytest.mark.parametrize("kw, words", [
    (dict(refine=0), "refine"), (dict(cycles=0), "cycles"), (dict(mu=-0.1), "mu"),
    (dict(E=float("nan")), "E"), (dict(lift=0.0), "lift"),
    (dict(springs={"inner": {"preload": 1.0, "rate": 1.0}}), "springs")])
def test_bad_parameters_name_the_problem(kw, words):
    with pytest.raises(InputError, match=words):
        valve_cotter(**kw)


# ----------------------------------------------------------------------------- mechanics
def _spring_total(s):
    return sum(v["preload"] + v["rate"] * s for v in SPRINGS.values())


def test_cotter_and_retainer_are_in_axial_equilibrium_at_every_step(scene, result):
    """Forces in z on each rigidly movable body, summed here from the pair forces
    (−P n + S_T t on the contactor, the opposite on the target, ring totals): the springs
    and the cone on the retainer, the valve and the cone on the cotter. The path is solved
    to a relative residual of 1e-10 and the rigid rows are equations of the LCP, so they
    hold to that order; 1e-9 of the spring force leaves a decade for the products."""
    g = _geo(scene)

    def fz(step, name):
        idx, geo = scene.regions[name], g[name]
        return float(np.sum(-step.P[idx] * geo.n[:, 1] + step.S_T[idx] * geo.t[:, 1]))

    for s in result.path.steps:
        F = _spring_total(s.load)
        retainer = fz(s, REGIONS[2]) + F
        cotter = fz(s, REGIONS[0]) + fz(s, REGIONS[1]) - fz(s, REGIONS[2])
        assert abs(retainer) < 1e-9 * F and abs(cotter) < 1e-9 * F, s.index


def test_wedge_at_full_lift(scene, result):
    """At B every closed node of the cone slips the loading way, so the retainer's balance
    along z is the wedge's: N (sin α + μ cos α) = F, with N the cone's normal force."""
    B = _step_at(result, 0)
    idx = scene.regions[REGIONS[2]]
    closed = [B.status[i] is not NodeStatus.OPEN for i in idx]
    assert {B.status[i] for i, c in zip(idx, closed, strict=True) if c} == {
        NodeStatus.SLIP_MINUS}
    al, mu = math.radians(GEOMETRY["cone_angle"]), scene.params["mu"]
    N = B.P[idx].sum()
    assert N * (math.sin(al) + mu * math.cos(al)) == pytest.approx(_spring_total(7.5),
                                                                    rel=1e-9)


def test_installation_in_one_step_equals_the_stepped_installation(scene, result):
    """With zero gaps and unstressed bodies the installed forces are reached in one solve
    (the LCP is positively homogeneous); the stepper, from a thousandth of them (at zero
    every node is degenerate, P = 0 and no gap) to the whole, finds no status change and
    the same state."""
    p = scene.problem
    k, m = p.k, p.m
    zero = p.with_loads(F_n=np.zeros(k), F_t=np.zeros(k), HF=np.zeros(m),
                        dF_n=p.F_n, dF_t=p.F_t, dHF=p.HF)
    path = lcpfric.follow(zero, [1e-3, 1.0])
    A = result.path.steps[0]
    end = path.steps[-1]
    assert [s.status for s in path.steps[1:]] == [A.status] * (len(path.steps) - 1)
    np.testing.assert_allclose(end.P, A.P, rtol=0, atol=1e-9 * A.P.max())
    np.testing.assert_allclose(end.S_T, A.S_T, rtol=0, atol=1e-9 * A.P.max())


def test_friction_never_exceeds_the_cone_and_slips_at_it(scene, result):
    """|S_T| ≤ μP at every node and step, with equality where a node slips."""
    mu = scene.params["mu"]
    for s in result.path.steps:
        assert np.all(np.abs(s.S_T) <= mu * s.P + 1e-9 * s.P.max())
        slip = np.array([st in SLIP for st in s.status])
        np.testing.assert_allclose(np.abs(s.S_T[slip]), mu * s.P[slip], rtol=1e-8,
                                   atol=1e-9 * s.P.max())


# ------------------------------------------------------------------ the paper's statements
def test_region_1_slips_on_loading_and_carries_the_highest_pressure(scene, result):
    r1 = scene.regions[REGIONS[0]]
    assert np.all(_signs(result, 0, r1) != 0)
    B = _step_at(result, 0)
    peak = {n: (B.P[i] / scene.measure[i]).max() for n, i in scene.regions.items()}
    mean = {n: B.P[i].sum() / scene.measure[i].sum() for n, i in scene.regions.items()}
    assert max(peak, key=peak.get) == max(mean, key=mean.get) == REGIONS[0]
    obs = {o.key: o for o in observations(result)}
    assert obs["region 1 slips on loading"].verdict == "holds"
    assert obs["region 1 pressure highest"].verdict == "holds"


def test_region_2_back_slips_where_it_closes_on_unloading(scene, result):
    """Every node of region 2 that is closed at some step of B → C back-slips; the ones
    that never close are said in the report (verdict "in part")."""
    r2 = scene.regions[REGIONS[1]]
    load_dir = np.sign(_signs(result, 0, r2)[-1].sum())
    unl = _signs(result, 1, r2)
    closed = np.array([[s.status[i] is not NodeStatus.OPEN for i in r2]
                       for s in result.path.steps if s.segment == 1]).any(axis=0)
    assert load_dir != 0 and np.all(np.any(unl == -load_dir, axis=0)[closed])
    obs = {o.key: o for o in observations(result)}["region 2 back-slips on unloading"]
    assert obs.verdict == ("holds" if closed.all() else "in part")
    assert f"{int((~closed).sum())} never close" in obs.ours


def test_pressure_and_shear_at_C_exceed_B_and_D_in_region_2(scene, result):
    r2 = scene.regions[REGIONS[1]]
    B, C, D = (_step_at(result, j) for j in (0, 1, 2))
    closed = C.P[r2] > 0
    assert closed.sum() >= 10
    for X in (B, D):
        assert np.all(C.P[r2][closed] > X.P[r2][closed])
        assert np.all(np.abs(C.S_T[r2][closed]) > np.abs(X.S_T[r2][closed]))


def test_region_1_slips_on_unloading_and_the_report_says_it_differs(scene, result):
    """The paper: no slip in region 1 on unloading. Here the bead slides; the report's
    verdict must say so."""
    slips = np.any(_signs(result, 1, scene.regions[REGIONS[0]]) != 0)
    obs = {o.key: o for o in observations(result)}["region 1 sticks on unloading"]
    assert obs.verdict == ("differs" if slips else "holds")
    assert slips and obs.why


def test_region_3_on_unloading_as_the_report_says(scene, result):
    """At C the cone's lower end sticks and its middle back-slips, as in the paper; the
    report's verdict is "holds" only if the upper end sticks too."""
    idx = scene.regions[REGIONS[2]]
    z = _geo(scene)[REGIONS[2]].x[:, 1]
    o = np.argsort(z)
    st = [_step_at(result, 1).status[i] for i in idx[o]]
    assert st[0] is NodeStatus.STICK
    back = -np.sign(_signs(result, 0, idx)[-1].sum())
    assert any(SLIP.get(x, 0) == back for x in st)
    upper_sticks = st[-1] is NodeStatus.STICK
    obs = {o.key: o for o in observations(result)}["region 3 back-slips in its middle"]
    assert (obs.verdict == "holds") == upper_sticks
    assert obs.verdict == "holds" or obs.why


def test_A_and_C_differ_and_B_and_D_are_nearly_equal(scene, result):
    """The same load at A and C, other tractions; at B and D nearly the same where the
    pressure is high (regions 1 and 3, within 2 % of the region's peak: measured 1.2 and
    1.4 %)."""
    A, B, C, D = result.path.steps[0], *(_step_at(result, j) for j in (0, 1, 2))
    r2 = scene.regions[REGIONS[1]]
    assert C.P[r2].sum() > 2 * A.P[r2].sum()
    for n in (REGIONS[0], REGIONS[2]):
        i = scene.regions[n]
        pB, pD = B.P[i] / scene.measure[i], D.P[i] / scene.measure[i]
        assert np.abs(pD - pB).max() < 0.02 * pB.max()


def test_increments_and_events_tables(result):
    rows = increment_rows(result)
    assert [r["increments"] for r in rows] == list(result.increments)
    assert [r["paper"] for r in rows[:3]] == [6, 15, 24]
    assert sum(result.increments) == len(result.path.steps) - 1
    ev = event_rows(result)
    assert len(ev) == sum(len(s.event.changes) for s in result.path.steps[1:])
    assert {r["region"] for r in ev} <= set(REGIONS)


def test_cycle_rows_add_up_to_the_path_energy(scene, result):
    """The per-region dissipation of the cycles adds up to the path's total (energy module,
    exact per step)."""
    rows = cycle_rows(result)
    assert len(rows) == 2
    total = sum(r[f"dissipation {n}"] for r in rows for n in REGIONS)
    assert total == pytest.approx(float(result.path.energy.dissipation.sum()), rel=1e-12)
    assert all(r[f"dissipation {n}"] >= 0 for r in rows for n in REGIONS)


# ---------------------------------------------------------------------------- command line
def test_cli_writes_the_report(tmp_path, capsys):
    out = tmp_path / "valve"
    assert main(["run", "valve", "--out", str(out)]) == 0
    text = (out / "report.md").read_text(encoding="utf-8")
    for section in ("## The paper's statements, checked", "## Increments",
                    "## Periodic response", "## Events", "representative"):
        assert section in text
    for fig in ("tractions.png", "status.png", "cycles.png"):
        assert (out / fig).stat().st_size > 10_000 and f"]({fig})" in text
    printed = capsys.readouterr().out
    assert "Increments" in printed and "| 6 |" in printed


@pytest.mark.parametrize("argv, words", [
    (["run", "valve", "--lambda1", "3"], "--lambda1"),
    (["run", "valve", "--cycles", "0"], "--cycles"),
    (["run", "valve", "--refine", "0"], "--refine")])
def test_cli_bad_arguments_exit_2(argv, words, capsys):
    assert main(argv) == 2
    assert words in capsys.readouterr().err


# ------------------------------------------------------------------------------ backends
# μ = 0.3 > tan 7° ≈ 0.123: the cone is self-locking. The QP backends solve the LCP by a
# fixed point on the normal forces (a Tresca bound μP from the last iterate); on the wedge
# the retainer's balance N sin α + (bound) cos α = F gives the next N from the last one
# with slope −μ cos α / sin α, of magnitude > 1 exactly when μ > tan α, so the iteration
# cannot settle at the paper's μ and can at μ = 0.1.
@pytest.fixture(scope="module")
def lemke_one_cycle():
    return {mu: run(valve_cotter(mu=mu, cycles=1)) for mu in (0.3, 0.1)}


def _same_events(a, b):
    ev = [[(s.segment, c.node, c.after) for c in s.event.changes] for s in a.path.steps]
    return ev == [[(s.segment, c.node, c.after) for c in s.event.changes]
                  for s in b.path.steps]


def test_qp_backends_never_return_a_wrong_path_on_the_self_locking_wedge(
        qp_backend, lemke_one_cycle, tolerance):
    """At the paper's μ a QP backend either says it failed (SolveFailed) or follows
    Lemke's event sequence; measured: all fail at the first solve."""
    sc = valve_cotter(cycles=1)
    # the slowest measured failure took 0.9 s (cvxpy): 60 s is far beyond any honest one
    with time_limit(60):
        try:
            res = run(sc, qp_backend, tol=tolerance.solve, **tolerance.options())
        except lcpfric.SolveFailed as exc:
            assert "not converged" in str(exc) or "not found" in str(exc)
            return
    assert _same_events(res, lemke_one_cycle[0.3])


@pytest.mark.slow
def test_qp_backends_reproduce_lemkes_events_below_self_locking(
        qp_backend, lemke_one_cycle, tolerance, request):
    if "valve" in tolerance.known_failures:  # measured: a wrong event order or a stall
        request.applymarker(pytest.mark.xfail(strict=True,  # (tolerances.py)
                                              raises=(AssertionError, lcpfric.SolveFailed),
                                              reason=tolerance.known_failures["valve"]))
    if "valve" in tolerance.fragile:  # gives up (SolveFailed) or finishes, run to run
        request.applymarker(pytest.mark.xfail(strict=False, raises=lcpfric.SolveFailed,
                                              reason=tolerance.fragile["valve"]))
    sc = valve_cotter(mu=0.1, cycles=1)
    with time_limit(120):  # the slowest measured: 4.0 s (qpsolvers:scs)
        res = run(sc, qp_backend, tol=tolerance.solve, **tolerance.options())
    ref = lemke_one_cycle[0.1]
    assert _same_events(res, ref)
    assert np.max(np.abs(res.path.loads - ref.path.loads)) < tolerance.dlambda * 7.5


def test_cli_says_why_a_qp_backend_fails_on_the_self_locking_cone(capsys):
    pytest.importorskip("osqp")
    assert main(["run", "valve", "--backend", "osqp"]) == 2
    err = capsys.readouterr().err
    assert "fixed point" in err and "self-locking" in err and "tan α" in err


# ---------------------------------------------------------------------------------- units
@pytest.mark.parametrize("units", [(1e-8, 1.0), (1e8, 1.0), (1.0, 1e-8), (1.0, 1e8),
                                   (1.0, 1e-3)], ids=str)
def test_the_valve_in_other_units_follows_the_same_path(scene, units):
    """Forces × c and lengths × l (the last: mm → m): one lift cycle gives the same
    statuses and events, and the forces, mapped back, agree to 1e-8 of their largest (both
    paths are exact up to round-off; the copy carries one rounding per entry). The LCP of
    the first solve is checked against its definition here, each row relative to its own
    scale (|M| |w| + |r|, floored within its block of eq. (43), whose rows share units), so
    the 1e-10 holds at any units; Lemke's residuals are ~1e-15."""
    from test_units import in_units

    c, ell = units
    one = valve_cotter(cycles=1)
    ref = run(one)
    p2 = in_units(one.problem, c, ell)
    other = lcpfric.follow(p2, one.history)
    assert [s.status for s in other.steps] == [s.status for s in ref.path.steps]
    np.testing.assert_allclose(other.loads, ref.path.loads, rtol=0, atol=1e-9 * 7.5)
    F = np.array([np.concatenate([s.P, s.S_T]) for s in ref.path.steps])
    F2 = np.array([np.concatenate([s.P, s.S_T]) for s in other.steps]) / c
    assert np.abs(F2 - F).max() <= 1e-8 * np.abs(F).max()
    lcp = p2.lcp()  # the installation: every entry of w ≥ 0 (rigid motions as q± ≥ 0)
    w = lcpfric.solve(lcp, backend="lemke").w
    z = lcp.M @ w + lcp.r
    scale = np.abs(lcp.M) @ np.abs(w) + np.abs(lcp.r)  # each row's own size, floored at
    kind = np.array([lcp.layout.kind(i, "z") for i in range(lcp.n)])  # 1e-12 of its block's
    for b in set(kind):  # (a row of an open node's zero forces is round-off alone)
        scale[kind == b] = np.maximum(scale[kind == b], 1e-12 * scale[kind == b].max())
    assert np.all(w >= -1e-12 * np.abs(w).max())
    assert np.all(z >= -1e-10 * scale)
    assert np.all(np.minimum(w / np.abs(w).max(), z / scale) <= 1e-10)  # one of them is 0


def test_what_the_report_says_of_region_1_on_unloading(scene, result):
    """The report's account of region 1's slip on unloading, each fact checked: the cone's
    normal force at C within 5 % of B's, the bead's axial force down by more than 30 %,
    the bore's up, and the bead sliding only the way it slid on loading."""
    r1, r2, r3 = (scene.regions[n] for n in REGIONS)
    B, C = _step_at(result, 0), _step_at(result, 1)
    assert C.P[r3].sum() > 0.95 * B.P[r3].sum()
    assert C.P[r1].sum() < 0.7 * B.P[r1].sum()
    assert C.P[r2].sum() > B.P[r2].sum()
    d = np.sign(_signs(result, 0, r1)[-1].sum())
    unl = _signs(result, 1, r1)
    assert np.any(unl == d) and not np.any(unl == -d)
    why = {o.key: o for o in observations(result)}["region 1 sticks on unloading"].why
    assert f"{B.P[r3].sum():.4g} N at B" in why and f"{C.P[r3].sum():.4g} N at C" in why

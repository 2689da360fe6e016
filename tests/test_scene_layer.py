"""Example 1 (layer on a half-plane under a periodic tangential force) against the paper and
Comninou & Barber (1983), as quoted in the paper's §4: first slip at λ = 2.054 (C&B 2.03) on
x < 0; stick on unloading until λ = −2.057, then back slip on x > 0; no slip on reloading;
reload threshold λ₁ = 3.051 (C&B 3.1)."""

import os

import numpy as np
import pytest

import lcpfric
from lcpfric.cli import main
from lcpfric.errors import InputError
from lcpfric.layout import NodeStatus
from lcpfric.scenes import SCENES
from lcpfric.scenes.layer import (
    COMNINOU_BARBER,
    LAMBDA1,
    PAPER,
    layer,
    reference,
    reload_threshold,
    run,
    slip_zones,
)
from lcpfric.scenes.layer_tractions import converged, tractions, write_converged
from lcpfric.scenes.report import backend_rows, comparison_rows, event_rows
from lcpfric.testing import time_limit


@pytest.fixture(scope="module")
def paper():
    sc = layer()
    return sc, run(sc)


@pytest.fixture(scope="module", params=[1, 2], ids=["39-nodes", "77-nodes"])
def refined(request):
    sc = layer(refine=request.param)
    return sc, run(sc)


def _slip_nodes(res, seg):
    """Node indices slipping during any step of segment ``seg``, and their statuses."""
    out = {}
    for s in res.path.steps:
        if s.segment == seg:
            for i, st in enumerate(s.status):
                if st in (NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS):
                    out.setdefault(i, set()).add(st)
    return out


@pytest.mark.slow
def test_mesh_sizes_and_paper_interface():
    assert "layer" in SCENES
    for r in (1, 2, 3):
        sc = layer(refine=r)
        assert sc.problem.k == 38 * r + 1  # 39 contact nodes at refine 1, as the paper
        assert sc.quads[0] == 38 * r * 2 * r  # 38r columns, 2r rows through the layer
        assert sc.problem.m == 3  # the layer's rigid x, y, rotation
        # nested refinement: the coarse interface nodes are a subset of the finer ones
        assert np.isin(np.round(layer().x, 12), np.round(sc.x, 12)).all()
    sc = layer()
    assert np.allclose(np.sort(sc.x), -np.sort(sc.x)[::-1], atol=1e-12)  # mirror symmetric
    assert 0.0 in np.round(sc.x, 12)  # a node under the load
    assert np.allclose(sc.measure.sum(), 2 * sc.params["half_length"] * sc.a, rtol=1e-12)


def test_preload_is_the_infinite_layer_state(paper):
    """At λ = 0 the infinite layer has p = P₀ and no shear; the far-field tractions on the
    cut boundaries make the truncated model reproduce it exactly (to round-off)."""
    sc, res = paper
    st = res.path.steps[0]
    p, q = st.P / sc.measure, st.S_T / sc.measure
    # round-off: the flexibility B has condition number ≈ 2e6, so forces carry ≈ 2e6·ε ≈
    # 5e-10 relative error per solve step; 1e-7 leaves margin and is 10⁶ below the pressure
    # changes that Q produces (order P₀)
    assert np.abs(p / sc.P0 - 1).max() < 1e-7
    assert np.abs(q).max() < 1e-7 * sc.P0
    assert all(s is NodeStatus.STICK for s in st.status)


def test_equilibrium_of_the_layer_at_A(paper):
    """The layer is held only by the interface: ΣS_T = −Q, ΣP = P₀·(length) (its top)."""
    sc, res = paper
    A = [s for s in res.path.steps if s.segment == 0][-1]
    lam = res.path.history.knots[1]
    assert A.load == pytest.approx(lam, abs=1e-12)
    # round-off of the LCP solution (its certificate is 1e-10 relative)
    assert abs(A.S_T.sum() + lam * sc.P0 * sc.a) < 1e-8 * sc.P0 * sc.a
    assert abs(A.P.sum() - 2 * sc.params["half_length"] * sc.a * sc.P0) < 1e-8 * A.P.sum()
    # Coulomb's law: slipping nodes on the cone, the rest inside it
    slip = np.array([s in (NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS) for s in A.status])
    assert slip.any()
    assert np.allclose(np.abs(A.S_T[slip]), sc.mu * A.P[slip], rtol=1e-9)  # round-off
    assert np.all(np.abs(A.S_T) <= sc.mu * A.P * (1 + 1e-9))


def test_fields_of_the_state_at_A(paper):
    """The FE model behind the scene recovers the fields of a state: the interface
    tractions are the state's forces over the tributary lengths, and the two bodies'
    recovered displacements reproduce the state's gaps and accumulated slips (the same
    linear system solved two ways: round-off only)."""
    sc, res = paper
    A = [s for s in res.path.steps if s.segment == 0][-1]
    fields = sc.built.recover(A)
    assert sc.built.problem is sc.problem and fields.load == A.load
    tr = fields.regions[0]
    assert tr.name == "interface"
    assert np.array_equal(tr.pressure, A.P / sc.measure)
    assert np.array_equal(tr.shear, A.S_T / sc.measure)
    r = sc.built.model.regions[0]
    ua, ub = fields.bodies["layer"].u[r.a], fields.bodies["half-plane"].u[r.b]
    # round-off is relative to the terms that cancel in D_n (B_nn P ≈ 13 against u ≈ 3e-4:
    # the layer's deformation is measured from its carrier); measured 6e-12 of it
    scale = np.abs(sc.problem.B_nn @ A.P).max()
    gap = r.beta + np.einsum("ij,ij->i", r.n, ub - ua)
    slip = np.einsum("ij,ij->i", r.t, ua - ub)
    assert np.allclose(gap, A.D_n, rtol=0, atol=1e-9 * scale)
    assert np.allclose(slip, A.slip, rtol=0, atol=1e-9 * scale)
    assert set(fields.bodies["layer"].stress) == {"xx", "yy", "xy", "zz"}
    assert fields.bodies["layer"].stress["yy"].size == sc.quads[0]


def test_event_sequence_has_the_papers_character(refined):
    sc, res = refined
    assert res.path.complete
    # stick at first: nothing slips before the first-slip load, which is well after 0
    assert res.first_slip > 0.5 * res.path.history.knots[1]
    # forward slip (the layer moving along +Q) on x < 0 only, during loading
    fwd = _slip_nodes(res, 0)
    assert fwd and all(sc.x[i] < 0 for i in fwd)
    assert all(v == {NodeStatus.SLIP_PLUS} for v in fwd.values())
    # unloading: stick until λ ≈ −2.05, then back slip on x > 0 only
    back = _slip_nodes(res, 1)
    assert back and all(sc.x[i] > 0 for i in back)
    assert all(v == {NodeStatus.SLIP_MINUS} for v in back.values())
    assert -2.15 < res.back_slip < -1.95  # paper −2.057 (mesh-dependent; see the next test)
    # "back slip occurs at a higher load than the first forward slip" (residual friction)
    assert abs(res.back_slip) > res.first_slip
    # no slip on reloading to λ₁
    assert res.reload_slip is None and not _slip_nodes(res, 2)
    # slip zones at A and B within a spacing (a/4 at refine 1) of C&B's
    h = 0.25 / sc.params["refine"]
    (zone_A,), (zone_B,) = res.zones_A, res.zones_B  # one slip zone at each
    assert np.allclose(zone_A, COMNINOU_BARBER["zone_A"], atol=h)
    assert np.allclose(zone_B, COMNINOU_BARBER["zone_B"], atol=h)
    assert res.zones_C == ()


def test_paper_mesh_matches_the_papers_event_loads(paper):
    """On 39 contact nodes, first slip and back-slip onset against the paper's 2.054 and
    −2.057. The meshes differ (tensor grid here, the paper's is unknown), and halving the
    spacing moves these loads by 0.6 % (studies/results/layer_convergence.md), so two
    different 39-node meshes can be expected to agree to about that: 1 %."""
    _, res = paper
    assert res.first_slip == pytest.approx(PAPER["first_slip"], rel=0.01)
    assert res.back_slip == pytest.approx(PAPER["back_slip"], rel=0.01)
    assert res.steps[2] <= 2  # reloading: the paper took 2 steps, no event inside


def test_reload_threshold_near_comninou_barber(paper):
    sc, _ = paper
    thr, trials = reload_threshold(sc, rtol=1e-3)
    # the goal, 2 % of C&B's 3.1 (the paper's own value is 1.6 % below it)
    assert thr == pytest.approx(COMNINOU_BARBER["reload_threshold"], rel=0.02)
    slips = dict(trials)
    below = max(v for v, s in slips.items() if not s)
    above = min(v for v, s in slips.items() if s)
    assert below < thr <= above and above - below <= 1e-3 * above  # a real bracket
    assert run(sc, lambda1=1.01 * thr).reload_slip is not None  # slips just above


def test_tables(paper):
    sc, res = paper
    rows = event_rows(res)
    onsets = [r for r in rows if r["event"].startswith("stick →")]
    assert onsets[0]["λ"] == pytest.approx(res.first_slip) and onsets[0]["x/a"] < 0
    comp = {r["quantity"]: r for r in comparison_rows(res, threshold=3.0)}
    assert comp["first slip λ (loading)"]["paper"] == 2.054
    assert comp["reload threshold λ₁"]["Comninou & Barber"] == 3.1


def test_references_apply_only_where_they_hold():
    # the slip zones and the back-slip onset are for λ₁ = 2.353 only
    assert reference(COMNINOU_BARBER, "zone_A", LAMBDA1) == COMNINOU_BARBER["zone_A"]
    assert reference(COMNINOU_BARBER, "zone_A", 3.5) is None
    assert reference(PAPER, "back_slip", 3.5) is None
    assert reference(COMNINOU_BARBER, "back_slip", LAMBDA1) is None  # C&B give none
    # the first slip wherever loading reaches it; the threshold always
    assert reference(PAPER, "first_slip", 3.5) == PAPER["first_slip"]
    assert reference(PAPER, "first_slip", 1.5) is None
    assert reference(PAPER, "reload_threshold", 1.5) == PAPER["reload_threshold"]
    # slip on reloading: none below each source's own threshold
    assert reference(PAPER, "reload_slip", 3.0) == "none"
    assert reference(PAPER, "reload_slip", 3.06) == "slips"
    assert reference(COMNINOU_BARBER, "reload_slip", 3.06) == "none"


def _groups(x, status):
    """Runs of neighbouring nodes (in x) with the same slip status, as node-x lists."""
    order = np.argsort(x)
    out, prev = [], None
    for i in order:
        st = status[i]
        slipping = st in (NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS)
        if slipping and st is prev:
            out[-1].append(x[i])
        elif slipping:
            out.append([x[i]])
        prev = st if slipping else None
    return out


def test_disjoint_slip_zones_are_listed_separately_and_not_compared():
    """At λ₁ = 3.5 unloading ends with two separate slip zones (one each side of the load):
    the table lists each (each end within half a spacing of its outermost slipping node) and
    compares none with the references for λ₁ = 2.353."""
    sc = layer(lambda1=3.5)
    res = run(sc, lambda1=3.5)
    last_B = [s for s in res.path.steps if s.segment == 1][-1]
    groups = _groups(sc.x, last_B.status)
    assert len(groups) == 2 and max(groups[0]) < 0 < min(groups[1])
    assert len(res.zones_B) == len(groups)
    spacing = np.diff(np.sort(sc.x))
    for (lo, hi), g in zip(res.zones_B, groups, strict=True):
        assert 0 < min(g) - lo <= 0.5 * spacing.max() + 1e-12 or lo == sc.x.min()
        assert 0 < hi - max(g) <= 0.5 * spacing.max() + 1e-12 or hi == sc.x.max()
    rows = {r["quantity"]: r for r in comparison_rows(res)}
    zone_row = rows["back-slip zones x/a at B"]
    assert zone_row["this run"] == res.zones_B
    assert str(zone_row["paper"]).startswith("—") and str(zone_row["Comninou & Barber"]
                                                         ).startswith("—")
    assert rows["first slip λ (loading)"]["paper"] == PAPER["first_slip"]  # reached at 3.5
    printed = event_rows(res)
    assert printed  # the events the zones come from are in the table
    assert slip_zones(sc.x, last_B.status) == res.zones_B


def test_committed_converged_tractions_are_reproduced_and_of_the_right_scene(tmp_path):
    """The committed tractions at A, B, C: of the paper's scene only, and equal to a fresh
    run of the mesh they name. That run (305 nodes) takes several seconds, so the fresh one
    here is refine 2, written by the same function and read back: the reader gives the
    writer's numbers (to the 10 digits written) and recognises whose scene they are."""
    sc = layer()
    mine = converged(sc.params)
    assert mine is not None and mine.refine == 8 and mine.nodes == 38 * 8 + 1
    assert mine.loads == (LAMBDA1, -LAMBDA1, LAMBDA1)
    assert converged(dict(sc.params, lambda1=3.5)) is None
    assert converged(dict(sc.params, mu=0.3)) is None
    fn = write_converged(str(tmp_path / "c.csv"), refine=2)
    back = converged(sc.params, path=fn)
    fresh = tractions(run(layer(refine=2)))
    assert back.refine == 2
    assert np.allclose(back.x, fresh.x, rtol=1e-9, atol=1e-12)
    assert np.allclose(back.p, fresh.p, rtol=1e-9, atol=1e-12)
    assert np.allclose(back.q, fresh.q, rtol=1e-9, atol=1e-12)
    # the committed tractions equilibrate the load: the layer is held by the interface only,
    # so ∫ q dx = λ P₀ a and ∫ p dx = P₀ · 2 · half_length · a at each of A, B, C (with the
    # lumped recovery the trapezoidal rule over the nodes is exactly Σ force); 1e-9: the
    # 10 digits written
    L = 2 * sc.params["half_length"]
    for j, lam in enumerate(mine.loads):
        assert np.trapezoid(mine.q[j], mine.x) == pytest.approx(lam, rel=1e-9)
        assert np.trapezoid(mine.p[j], mine.x) == pytest.approx(L, rel=1e-9)
    # and are near the refine-2 ones where both are smooth (2a ≤ |x| ≤ 8a, away from the
    # load and from the layer's ends): 0.01 P₀ (measured 0.002)
    mid = (np.abs(fresh.x) >= 2) & (np.abs(fresh.x) <= 8)
    for j in range(3):
        assert np.allclose(np.interp(fresh.x[mid], mine.x, mine.q[j]), fresh.q[j][mid],
                           atol=0.01)


@pytest.mark.slow
def test_committed_converged_tractions_match_a_fresh_run(tmp_path):
    """The committed file is what :func:`write_converged` writes now (10 digits written).
    Lemke's answers are exact to round-off, but the round-off of the condensation reaches
    the tractions: CHOLMOD's factorization (which wrote the file) and SuperLU's (used when
    cvxopt is not installed) were measured 9.2e-8 P₀ apart at most; 3e-7 P₀ covers both, far
    below anything the report draws."""
    fn = write_converged(str(tmp_path / "c.csv"))
    sc = layer()
    for how in ("lumped", "consistent"):
        a, b = converged(sc.params, how), converged(sc.params, how, path=fn)
        for f in ("x", "p", "q"):
            assert np.abs(getattr(a, f) - getattr(b, f)).max() < 3e-7, (how, f)


# ------------------------------------------------------------------------------ backends
# QP backends at high accuracy, certified at the tolerances of tests/tolerances.py; the
# accepted distance of the event loads from Lemke's (tolerance.dlambda) and the measured
# failures (tolerance.known_failures["layer"]) are in that table, with their reasons.
def test_qp_backends_reproduce_lemkes_events(paper, qp_backend, request, tolerance):
    if "layer" in tolerance.known_failures:
        request.applymarker(pytest.mark.xfail(strict=True, raises=lcpfric.SolveFailed,
                                              reason=tolerance.known_failures["layer"]))
    if "layer" in tolerance.fragile:
        request.applymarker(pytest.mark.xfail(strict=False, raises=lcpfric.SolveFailed,
                                              reason=tolerance.fragile["layer"]))
    sc, ref = paper
    # the slowest backend took 0.6 s (cvxpy, to fail; pytest --durations=0): 30 s is 50×
    with time_limit(30):
        res = run(sc, qp_backend, tol=tolerance.solve, **tolerance.options())
    row = backend_rows(ref, {qp_backend: res})[1]  # row 0 is Lemke's, the reference
    assert row["same_sequence"] == "yes"
    assert row["max_dlambda"] < tolerance.dlambda


# ---------------------------------------------------------------------------- command line
def test_cli_writes_the_report(tmp_path, capsys):
    out = tmp_path / "layer"
    assert main(["run", "layer", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "first slip λ (loading)" in printed and "stick → slip+" in printed
    for fn in ("report.md", "pressure.png", "shear.png", "slip_zones.png"):
        assert (out / fn).stat().st_size > 0
    text = (out / "report.md").read_text(encoding="utf-8")
    for fn in ("pressure.png", "shear.png", "slip_zones.png"):
        assert f"({fn})" in text
    first = text.split("## Comparison")[0]  # the symbols are defined before any result
    for symbol in ("**a**", "**P₀**", "**λ**", "Q = λ P₀ a"):
        assert symbol in first, symbol
    assert "305 contact nodes" in text  # the committed converged tractions are drawn
    assert "for λ₁ = 2.353, drawn and compared" in first
    assert "## Periodic response" not in text and not (out / "cycles.png").exists()


def test_cli_report_of_another_amplitude_compares_only_what_applies(tmp_path, capsys):
    out = tmp_path / "layer"
    argv = ["run", "layer", "--lambda1", "3.5", "--converged", "2", "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    zones = next(ln for ln in printed.splitlines() if ln.startswith("| back-slip zones"))
    assert zones.count("…") == 2 and zones.count("; ") == 1  # two zones, no reference
    assert "— (for λ₁ = 2.353)" in zones
    text = (out / "report.md").read_text(encoding="utf-8")
    assert "is not the paper's 2.353" in text
    assert "77 contact nodes" in text  # the overlay of --converged 2, run for this history


def test_cli_report_of_a_periodic_history(tmp_path, capsys):
    """``--cycles steady`` at λ₁ = 3.2: the report classifies the response (cyclic slip,
    steady from the second cycle), tabulates each cycle and draws cycles.png; the paper's
    single history (the default) has no such section."""
    out = tmp_path / "layer"
    argv = ["run", "layer", "--lambda1", "3.2", "--cycles", "steady", "--converged", "0",
            "--out", str(out)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "**cyclic slip**, from cycle 2 on" in printed
    text = (out / "report.md").read_text(encoding="utf-8")
    assert "## Periodic response" in text and "(cycles.png)" in text
    assert (out / "cycles.png").stat().st_size > 0
    rows = [ln for ln in text.splitlines() if ln.startswith("| 1 |") or ln.startswith("| 2 |")]
    assert len(rows) == 2 and all(r.count("|") == 6 for r in rows)  # 5 columns each


def test_figures_draw_the_published_zones_only_at_their_amplitude():
    from matplotlib.figure import Figure

    from lcpfric.scenes.layer_figures import _published_onsets, _published_zones

    def drawn(fn, *args):
        ax = Figure().subplots()
        out = fn(ax, *args)
        return len(ax.patches) + len(ax.lines), out

    assert drawn(_published_zones, 0, LAMBDA1)[0] == 3  # C&B band + the paper's two ends
    assert drawn(_published_zones, 1, LAMBDA1)[0] == 3
    assert drawn(_published_zones, 2, LAMBDA1)[0] == 0  # no published zone at C
    assert drawn(_published_zones, 0, 3.5)[0] == 0
    n, labels = drawn(_published_onsets, 0, 3.5)  # the first slip applies at any λ₁ > 2.054
    assert n == 2 and len(labels) == 2
    assert drawn(_published_onsets, 1, 3.5)[0] == 0  # the back-slip onset only at 2.353


@pytest.mark.parametrize("argv, words", [
    (["run", "layer", "--refine", "-1"], "--refine"),
    (["run", "layer", "--refine", "0"], "--refine"),
    (["run", "layer", "--backend", "nonesuch"], "nonesuch"),
    (["run", "layer", "--lambda1", "-1"], "--lambda1"),
    (["run", "nonesuch"], "unknown"),
    (["run", "layer", "--cycles", "0"], "--cycles"),
    (["run", "layer", "--cycles", "often"], "--cycles"),
])
def test_cli_bad_arguments_exit_2(argv, words, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1  # one clear line


def test_cli_unwritable_out_exits_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["run", "layer", "--out", os.path.join(blocker, "sub")]) == 2
    assert "--out" in capsys.readouterr().err


def test_bad_scene_parameters():
    with pytest.raises(InputError, match="refine"):
        layer(refine=0)
    with pytest.raises(InputError, match="half_length"):
        layer(half_length=1.5)
    with pytest.raises(InputError, match="half_length"):
        layer(half_length=20.0, block=10.0)
    with pytest.raises(InputError, match="mu"):
        layer(mu=-0.1)
    with pytest.raises(InputError, match="lambda1"):
        run(layer(), lambda1=-1.0)


@pytest.mark.slow
def test_trial_solves_and_predicted_bases_agree_on_a_fine_mesh_with_low_friction():
    """μ = 0.2, λ₁ = 3.5, 153 nodes: 345 steps. Here a warm-started Lemke run once ended on a
    basis infeasible by 1.6e-8 in the original units (within the scaled tolerance); the
    backend now checks the certificate before it stops trying starts, and both ways of
    finding the basis give the same path."""
    sc = layer(refine=4, mu=0.2, lambda1=3.5)
    hist = [0.0, 3.5, -3.5, 3.5]
    fast = lcpfric.follow(sc.problem, hist)
    slow = lcpfric.follow(sc.problem, hist, predict=False, on_failure="record")
    assert slow.complete, slow.failure
    assert len(fast.steps) == len(slow.steps) > 300
    assert [s.status for s in fast.steps] == [s.status for s in slow.steps]
    assert np.max(np.abs(fast.loads - slow.loads)) <= 1e-8  # exact breakpoints, both


def test_a_history_that_opens_and_closes_goes_through_simultaneous_status_changes():
    """λ₁ = 6 at refine 4 (153 nodes): the interface opens on loading (near λ = 4.5), closes
    on unloading, opens at B and closes again on reloading. The stepper once stalled here on
    unloading at λ = −1.93351, in steps of 7.6e-9: node 96 starts to slip and, through it,
    the slip rate of node 82 turns, both at that one λ. With 42 nodes slipping the rate
    problem is not enumerated, the predicted basis (96 slipping, 82 still slipping) has a
    zero blocking value, and a trial solve at any smaller increment returned that same basis
    (its infeasibility ``h·|x'|`` shrinks with ``h``). The event's pivot at zero increment
    (segment._pivot_at_start) gives the basis on which the path goes on."""
    sc = layer(refine=4, lambda1=6.0)
    with time_limit(60):
        path = lcpfric.follow(sc.problem, sc.history, first_increment=0.06, time_limit=30,
                              on_failure="record")
    assert path.complete, path.failure
    assert not [s.index for s in path.steps if s.breakdown is not None]  # no jump reported
    assert len(path.steps) < 500  # 353 (each status change a step, a few at once)
    # both changes at λ = −1.93351 in one step, the second one named by no ratio test
    (st,) = [s for s in path.steps if s.segment == 1 and abs(s.load + 1.9335092) < 1e-6]
    S, P, M = NodeStatus.STICK, NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS
    assert {(c.node, c.before, c.after) for c in st.event.changes} == {(82, P, S), (96, S, M)}
    # open, closed, open, closed, open: runs of steps with and without open nodes
    runs = []
    for s in path.steps:
        is_open = any(x is NodeStatus.OPEN for x in s.status)
        if not runs or runs[-1][1] != is_open:
            runs.append((s.segment, is_open))
    assert runs == [(-1, False), (0, True), (1, False), (1, True), (2, False), (2, True)]
    # at C the open nodes have a gap and the closed ones none
    end = path.steps[-1]
    gap = np.array([x is NodeStatus.OPEN for x in end.status])
    assert np.all(end.D_n[gap] > 0) and np.all(end.D_n[~gap] <= 1e-9 * np.abs(end.D_n).max())


@pytest.fixture(scope="module")
def fine():
    return layer(refine=8)


@pytest.mark.slow
@pytest.mark.parametrize("lambda1", [0.5, 1.0, 2.0, 3.0, 4.0, 4.5, 5.0, 5.5, 6.0])
def test_every_amplitude_completes_on_the_fine_mesh(fine, lambda1):
    """Refine 8 (305 nodes): every λ₁ from 0.5 to 6 (measured 0.2–3.8 s each on 2 cores,
    705 steps at λ₁ = 6). Each λ₁ ≥ 4 once stalled, as in the test above, where a slipping
    node's slip rate turns at the λ of another node's status change (λ₁ = 4.5: at 2.79626
    on reloading, the others on unloading)."""
    path = lcpfric.follow(fine.problem, [0.0, lambda1, -lambda1, lambda1],
                          first_increment=0.01 * lambda1, time_limit=30, on_failure="record")
    assert path.complete, path.failure
    assert not [s.index for s in path.steps if s.breakdown is not None]


def test_a_stepper_that_cannot_resolve_a_degenerate_point_says_so(monkeypatch):
    """Without the degenerate pivots (segment._pivot_at_start) the history above creeps in
    steps of the smallest increment, each changing nothing (it once ran for more than 8
    minutes); the path must end instead with a failure that names the point, after
    Tolerances.stalled_jumps such steps."""
    from lcpfric.stepping import segment

    monkeypatch.setattr(segment, "_pivot_at_start", lambda *a, **k: None)
    sc = layer(refine=4, lambda1=6.0)
    with time_limit(120):
        path = lcpfric.follow(sc.problem, sc.history, first_increment=0.06, time_limit=90,
                              on_failure="record")
    assert path.failure is not None and "no progress" in path.failure.message
    assert "λ = -1.9335" in path.failure.message  # the point where it stalled (above)
    tl = lcpfric.stepping.Tolerances()
    tail = path.steps[-tl.stalled_jumps:]
    assert all(s.status == tail[0].status for s in tail)

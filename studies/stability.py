"""A map of outcomes: every backend and formulation on problems varied along one axis at a
time (friction, mesh, stiffness contrast, units, degenerate and non-unique problems).

Base problem: Example 1 (``lcpfric.scenes.layer.layer()``: the layer on a half-plane, paper
mesh, 39 contact nodes, μ = 0.5, E = 200000 in both bodies), the LCP of its first loading
step taken as one increment, from the unloaded bodies to A (``problem.lcp(None, λ₁)``,
λ₁ = 2.353: the preload and Q at once, so that stick, slip and the rigid-body equilibrium all
enter; n = 123). Each axis varies one thing and holds the others at the base:

* ``μ`` ∈ {0.05, 0.1, 0.3, 0.5, 1, 2, 5, 20}. At μ = 0.05 the LCP has no solution: Q =
  2.353 P₀a exceeds what friction can hold on the whole interface, μ ΣP = μ · 32 P₀a = 1.6
  P₀a (the layer is free to slide), so the right outcome there is a failure said so;
* ``mesh``: ``layer(refine=r)``, r ∈ {1, 2, 4} (39, 77, 153 nodes, n = 123, 237, 465; the
  flexibility's conditioning grows with r);
* ``E ratio`` = E_half-plane / E_layer ∈ {1, 10, 100, 1e3, 1e4}: the same two-body FE
  model as ``layer()`` (built here with :mod:`lcpfric.fem` as layer.py does, the
  half-plane at E = 200000, the layer at 200000 / ratio); dissimilar materials couple normal
  and tangential displacements (``B_nt ≠ 0``);
* ``force unit × s`` and ``data × s``, s ∈ {1e-8, 1e-4, 1, 1e4, 1e8}: the base problem with
  every force multiplied by s (``B / s``; ``P``, ``S_T``, ``HF`` × s; lengths unchanged: a
  change of force unit as in ``tests/test_units.py``, which leaves M with blocks of unequal
  size), or with every load and gap multiplied by s (``r × s``, M unchanged; the answer is s
  times the base one);
* ``kind``: problems of other structure (:data:`stability_report.KINDS`): rigid-body
  unknowns (``random_friction_problem(20, 0.5, m=2)``, ``springs.block(9)`` at λ = 1),
  degenerate starts (``r = 0``; exact zeros in ``r``; one and every closed node exactly at
  the slip limit), grazing nodes (gap exactly 0 and no normal load: the solution has
  ``P = D_n = 0`` there), and a coupled two-node spring system below and above its
  critical friction coefficient, where the solution stops being unique (:func:`critical_mu`
  computes μ_c from the data; :func:`lcpfric.testing.enumerate_lcp` counts the solutions).

Backends: every installed one (``lcpfric.available_backends()``); the QP backends with each
formulation ``"tresca"``, ``"saxce"`` and ``"direct"`` (``lcpfric.backends.qp``), Lemke as
it is (formulation ``"pivoting"``). Tolerances: the tests' table (``tests/tolerances.py``,
``tol_of(name).solve`` and its options, accuracy "high"; Lemke 1e-10). Each solve gets
``time_limit=SOLVE_SECONDS`` and runs under the alarm ``lcpfric.testing.time_limit
(CASE_SECONDS)``.

Outcome of a case (:func:`classify`): "solved" (``Solution.found``); "claimed solved,
rejected" (the backend's own status was SOLVED, ``extras["backend_status"]``, and the
library's certificate refused it: ``Status.CERTIFICATE_FAILED``); "time or work limit"
(``Status.TIME_LIMIT``, ``Status.ITERATION_LIMIT`` or the alarm); "failed, said so" (any
other status); "exception" (the call raised: its type and message are recorded). Every
answer is also judged by an independent check written here (:func:`violation`), not the
library's certificate: the largest violation of ``w ≥ 0``, ``z = M w + r ≥ 0`` and
``min(w, z) = 0`` (``z`` recomputed from ``w``), relative to ``‖M‖∞‖w‖∞ + ‖r‖∞``, taken
both as posed and after the study's own equilibration of M (:func:`ruiz`, so that a block
of small entries, the flexibility next to the unit blocks, is not judged against the large
ones); the larger of the two is ``indep``. That measure alone passes points far away: as
‖w‖ → ∞ along a ray its scale grows with ‖w‖ (on the LCP of μ = 0.05, which has no
solution, Clarabel's direct QP stops at ‖w‖∞ ≈ 9e22 with ``indep`` ≈ 7e-23). So the same
violation is also taken relative to ``‖r‖∞`` alone (``indep_data``, as posed and
equilibrated; none when r = 0). A found answer with either above :data:`INDEPENDENT` is
"found but wrong", a class that must stay empty.

Threshold :data:`INDEPENDENT` = 1e-6. A correct answer's violation is round-off: the basic
values solve a linear system to about n·u·(‖M‖‖w‖ + ‖r‖), 465 × 1.1e-16 ≈ 5e-14 here, and a
certified answer is within its certificate tolerance (≤ 1e-7, HiGHS') of each row's own
terms ``Σ|M_ij||w_j| + |r_i|`` ≤ ‖M‖∞‖w‖∞ + ‖r‖∞ or of the problem's scale of that row. In
the committed run the found answers reach 1.6e-10 (Clarabel, saxce, E ratio 1e3) on the
first measure and 1.5e-9 on the second; every other backend stays ≤ 3.2e-16. A violation
of 1e-6 of the problem's whole scale is no round-off and no tolerance of any backend: an
answer that far off is wrong.

The two-node system (``SPRING``): μ_c = 2 (:func:`critical_mu`: node 0's own
``B_nn / |B_nt|``; the coupled statuses give no smaller root). At this load node 0's gap
closes exactly with no force on it: at μ = 0.75 μ_c the one solution has node 0 grazing
(P₀ = 0, D_n = 0 to round-off, sliding by D_T = −0.2); at μ = 1.5 μ_c a second appears,
node 0 sticking in contact (P₀ = 0.3, S_T = 0.7 < μP₀ = 0.9). Both kinds are therefore
degenerate as well.

Run: ``lcpfric study stability`` (980 cases with the ten backends installed here; 13 min
56 s wall serially on a 2-core machine shared with other jobs, load 3 to 5, measured with
``time``; 11 min 52 s in an earlier run of the same grid; the direct rows, which the
library now refuses at once as nonconvex, and the two kinds with r ≥ 0 run again in 9 s), or
``python studies/stability.py [--quick]`` (--quick: μ = 5, refine 1, E ratio 1e4,
s ∈ {1e-8, 1e8}, the two spring kinds, no "direct": 171 of the same cases, journaled
alike; 19 s). A solve that outlives its ``time_limit`` (``SOLVE_SECONDS``) or the alarm
(``CASE_SECONDS``, for solvers with no time limit of their own) is "time or work limit".
Results: ``studies/results/stability.{jsonl,csv,md}`` and ``stability.png``.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import itertools
import os
import sys
import time
import warnings

import numpy as np

import lcpfric
from lcpfric import springs
from lcpfric.study import Study, run_study
from lcpfric.testing import enumerate_lcp, random_friction_problem, time_limit

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "tests"))
from stability_report import (  # noqa: E402
    AXES,
    FORMULATIONS,
    INDEPENDENT,
    QUICK,
    report,
)
from tolerances import tol_of  # noqa: E402  (the tests' one tolerance table)

OUT = os.path.join(HERE, "results")
SOLVE_SECONDS = 10
CASE_SECONDS = 20
LAMBDA1 = 2.353  # Example 1's λ₁ (lcpfric.scenes.layer.LAMBDA1)
E_HALF = 200000.0
RUIZ_SWEEPS = 30
#: The two-node spring system of the μ_c kinds: ``springs.two_nodes`` with an inclined
#: spring k_s = 3 at node 0 (B_nt ≠ 0), node 0 open by 0.2, at λ = −1 (node 0 pushed in
#: −t). μ = factor × μ_c.
SPRING = dict(k_s=3.0, gaps=(0.2, 0.0))
SPRING_LOAD = -1.0
MU_FACTORS = {"two nodes, μ = 0.75 μ_c": 0.75, "two nodes, μ = 1.5 μ_c": 1.5}


# ------------------------------------------------------------------------ problems
def _layer_two(refine: int = 1, mu: float = 0.5, E_layer: float = E_HALF,
               E_half: float = E_HALF):
    """Example 1 with its own E per body: the layer at ``E_layer``, the half-plane at
    ``E_half`` (the same mesh, supports and loads)."""
    from lcpfric.scenes.layer import layer

    return layer(refine=refine, mu=mu, E=E_layer, E_half=E_half).problem


def in_units(p, c: float = 1.0):
    """``p`` with every force multiplied by ``c`` (lengths unchanged): ``B / c``, ``HF`` and
    ``dHF`` × c (a moment row too: force × length, and the length unit is kept)."""
    kw = dict(B_nn=p.B_nn / c, B_nt=p.B_nt / c, B_tn=p.B_tn / c, B_tt=p.B_tt / c, mu=p.mu,
              beta=p.beta, F_n=p.F_n, F_t=p.F_t, dF_n=p.dF_n, dF_t=p.dF_t, name=p.name)
    if p.m:
        kw.update(A_n=p.A_n, A_t=p.A_t, HF=p.HF * c, dHF=p.dHF * c)
    return lcpfric.ContactProblem(**kw)


def critical_mu(p) -> float:
    """The smallest μ > 0 (the same at every node) at which the equations of some closed
    contact status stop being uniquely solvable: over every set C of closed nodes, every
    subset J ⊆ C of them slipping and every slip direction σ ∈ {±1}^J, the matrix of the
    unknowns (P_C, S_T of the sticking nodes C∖J) with ``S_T,J = −σ μ P_J`` substituted,

        [ B_nn[C, C] − μ B_nt[C, J] σ (into the columns J),  B_nt[C, S] ]
        [ B_tn[S, C] − μ B_tt[S, J] σ (into the columns J),  B_tt[S, S] ]

    has a determinant that vanishes (positive at μ = 0, B being definite). For one node this
    is ``B_nn / |B_nt|``, the single-node value of :mod:`lcpfric.springs`. Above it a
    status whose normal flexibility is negative can coexist with another for the same load,
    so the LCP's solution need not be unique. The determinant is a polynomial of degree |J|
    in μ: its roots are found from |J| + 1 exact evaluations."""
    k = p.k
    best = np.inf
    for size in range(1, k + 1):
        for C in itertools.combinations(range(k), size):
            for js in range(1, size + 1):
                for J in itertools.combinations(C, js):
                    for sig in itertools.product((-1.0, 1.0), repeat=js):
                        xs = np.arange(js + 1, dtype=float)
                        dets = [_status_det(p, C, J, sig, x) for x in xs]
                        for root in np.roots(np.polyfit(xs, dets, js)):
                            if abs(root.imag) < 1e-9 * max(1.0, abs(root)) and root.real > 0:
                                best = min(best, float(root.real))
    return best


def _status_det(p, C, J, sig, mu: float) -> float:
    """The determinant of :func:`critical_mu` for the closed set C, the slipping J ⊆ C with
    directions ``sig``, at friction ``mu``."""
    S = [i for i in C if i not in J]
    A = np.vstack([np.hstack([p.B_nn[np.ix_(C, C)], p.B_nt[np.ix_(C, S)]]),
                   np.hstack([p.B_tn[np.ix_(S, C)], p.B_tt[np.ix_(S, S)]])])
    for j, s in zip(J, sig, strict=True):  # S_T,j = −σ μ P_j into P_j's column
        col = C.index(j)
        A[:len(C), col] -= s * mu * p.B_nt[list(C), j]
        A[len(C):, col] -= s * mu * p.B_tt[S, j]
    return float(np.linalg.det(A))


def _spring(factor: float):
    base = springs.two_nodes(**SPRING)
    mu_c = critical_mu(base)
    p = springs.two_nodes(mu=factor * mu_c, **SPRING)
    return p.lcp(None, SPRING_LOAD), dict(mu_c=mu_c, mu=factor * mu_c)


def _at_slip_limit(every: bool):
    """A random problem (12 nodes, μ = 0.5 to start) whose closed nodes are given
    μ_i = |S_T,i| / P_i of its sticking solution (computed with μ = 50, at which they all
    stick): the same forces solve the new problem, now exactly at the cone's edge (to
    round-off) at every closed node (``every``) or at the one with the largest ratio, the
    others at twice their ratio."""
    p = random_friction_problem(12, 50.0, seed=4)
    f = p.forces(lcpfric.solve(p.lcp()))
    closed = f.P > 0
    ratio = np.where(closed, np.abs(f.S_T) / np.where(closed, f.P, 1.0), 0.5)
    mu = ratio.copy() if every else np.where(closed, 2.0 * ratio, 0.5)
    if not every:
        j = int(np.argmax(np.where(closed, ratio, -1.0)))
        mu[j] = ratio[j]
    q = dataclasses.replace(p, mu=mu)
    return q.lcp(), dict(at_limit=int(closed.sum()) if every else 1)


def _exact_zeros():
    """A random problem (12 nodes, μ = 0.5) with r exactly 0 at 4 normal rows (gap and
    normal load zero) and at every other tangential row."""
    p = random_friction_problem(12, 0.5, seed=3)
    beta, F_n, F_t = p.beta.copy(), p.F_n.copy(), p.F_t.copy()
    beta[::3] = F_n[::3] = 0.0
    F_t[::2] = 0.0
    q = dataclasses.replace(p, beta=beta, F_n=F_n, F_t=F_t)
    lcp = q.lcp()
    return lcp, dict(zeros_in_r=int(np.sum(lcp.r == 0)))


def _grazing():
    """Two uncoupled groups of 6 nodes (B block-diagonal, each block a random definite
    flexibility): the first pressed as ``random_friction_problem`` presses it, the second
    at gap exactly 0 with no normal load, three of them pulled tangentially. The second
    group's solution is P = S_T = 0 and D_n = 0 at every node (grazing), with free slip
    at the pulled ones."""
    a = random_friction_problem(6, 0.5, seed=6, open_fraction=0.0)
    b = random_friction_problem(6, 0.5, seed=7, open_fraction=0.0)
    Z = np.zeros((6, 6))

    def blk(x, y):
        return np.block([[x, Z], [Z, y]])

    F_t_b = np.array([0.1, 0.0, -0.2, 0.0, 0.15, 0.0])
    q = lcpfric.ContactProblem(
        B_nn=blk(a.B_nn, b.B_nn), B_nt=blk(a.B_nt, b.B_nt), B_tn=blk(a.B_tn, b.B_tn),
        B_tt=blk(a.B_tt, b.B_tt), mu=0.5, beta=np.r_[a.beta, np.zeros(6)],
        F_n=np.r_[a.F_n, np.zeros(6)], F_t=np.r_[a.F_t, F_t_b], name="grazing")
    return q.lcp(), dict(grazing=6)


def _kind(name: str):
    if name == "random k = 20, m = 2":
        return random_friction_problem(20, 0.5, m=2).lcp(), {}
    if name == "block(9), λ = 1":
        return springs.block(9).lcp(None, 1.0), {}
    if name == "r = 0":
        lcp = _base().lcp(None, LAMBDA1)
        return lcp.with_rhs(np.zeros(lcp.n)), {}
    if name == "exact zeros in r":
        return _exact_zeros()
    if name == "one node at the slip limit":
        return _at_slip_limit(every=False)
    if name == "every closed node at the slip limit":
        return _at_slip_limit(every=True)
    if name == "grazing nodes":
        return _grazing()
    if name in MU_FACTORS:
        return _spring(MU_FACTORS[name])
    raise KeyError(f"unknown kind {name!r}")


@functools.lru_cache(maxsize=1)
def _base():
    return _layer_two()


@functools.cache
def problem(axis: str, value: str):
    """(the LCP of the case, facts about it) for one axis value (labels as in
    :data:`stability_report.AXES`); built once per process."""
    if axis == "kind":
        lcp, facts = _kind(value)
    elif axis == "μ":
        lcp, facts = _layer_two(mu=float(value)).lcp(None, LAMBDA1), {}
    elif axis == "mesh":
        lcp, facts = _layer_two(refine=int(value)).lcp(None, LAMBDA1), {}
    elif axis == "E ratio":
        lcp = _layer_two(E_layer=E_HALF / float(value)).lcp(None, LAMBDA1)
        facts = {}
    elif axis == "force unit × s":
        lcp, facts = in_units(_base(), float(value)).lcp(None, LAMBDA1), {}
    elif axis == "data × s":
        lcp = _base().lcp(None, LAMBDA1)
        lcp, facts = lcp.with_rhs(float(value) * lcp.r), {}
    else:
        raise KeyError(f"unknown axis {axis!r}")
    if lcp.n <= 14:  # brute force: every solution (independent of every backend)
        facts = dict(facts, solutions=_distinct(lcp, enumerate_lcp(lcp)))
    return lcp, facts


def _distinct(lcp, sols) -> int:
    F = {tuple(np.round(lcp.layout.forces(w, z).P / max(1e-300, np.abs(w).max()), 8))
         + tuple(np.round(lcp.layout.forces(w, z).S_T / max(1e-300, np.abs(w).max()), 8))
         for w, z in sols}
    return len(F)


# ------------------------------------------------------------------- independent check
def ruiz(M: np.ndarray, sweeps: int = RUIZ_SWEEPS) -> tuple[np.ndarray, np.ndarray]:
    """Row and column scales ``d_r``, ``d_c`` with every row and column of
    ``diag(d_r) M diag(d_c)`` of largest entry ≈ 1 (Ruiz's iteration; an all-zero row or
    column keeps scale 1)."""
    d_r, d_c = np.ones(M.shape[0]), np.ones(M.shape[1])
    A = np.abs(M)
    for _ in range(sweeps):
        S = d_r[:, None] * A * d_c[None, :]
        rm, cm = S.max(axis=1), S.max(axis=0)
        d_r /= np.sqrt(np.where(rm > 0, rm, 1.0))
        d_c /= np.sqrt(np.where(cm > 0, cm, 1.0))
    return d_r, d_c


def _normwise(M, r, w) -> dict:
    z = M @ w + r
    r_inf = float(np.abs(r).max())
    scale = float(np.abs(M).sum(axis=1).max() * np.abs(w).max() + r_inf)
    parts = dict(w_negative=float(max(0.0, -w.min())), z_negative=float(max(0.0, -z.min())),
                 complementary=float(np.max(np.minimum(np.maximum(w, 0), np.maximum(z, 0)))))
    worst = max(parts.values())
    rel = 0.0 if worst == 0 else (worst / scale if scale > 0 else np.inf)
    data = 0.0 if worst == 0 else (worst / r_inf if r_inf > 0 else np.nan)
    return dict(relative=rel, data=data, scale=scale, **parts)


@functools.cache
def _ruiz_of(axis, value):
    return ruiz(problem(axis, value)[0].M)


def violation(M, r, w, scales=None) -> dict:
    """The independent check of ``w`` (module docstring): the largest violation of w ≥ 0,
    z = M w + r ≥ 0, min(w, z) = 0 over ‖M‖∞‖w‖∞ + ‖r‖∞ as posed (``raw``) and in the
    equilibrated units ``diag(d_r) M diag(d_c)``, ``w / d_c`` (``eq``), ``worst`` the larger;
    ``data``: the larger of the same violations over ‖r‖∞ alone (NaN when r = 0);
    ``which``: the condition that is violated most."""
    w = np.asarray(w, dtype=float)
    d_r, d_c = ruiz(M) if scales is None else scales
    raw = _normwise(M, r, w)
    eq = _normwise(d_r[:, None] * M * d_c[None, :], d_r * r, w / d_c)
    data = np.nan if np.isnan(raw["data"]) else max(raw["data"], eq["data"])
    return dict(raw=raw["relative"], eq=eq["relative"],
                worst=max(raw["relative"], eq["relative"]), data=data,
                which=max(("w_negative", "z_negative", "complementary"),
                          key=lambda k: max(raw[k] / raw["scale"] if raw["scale"] else 0,
                                            eq[k] / eq["scale"] if eq["scale"] else 0)))


def wrong(v: dict) -> bool:
    """Whether the independent check refuses a point (either measure above the
    threshold)."""
    return not (v["worst"] <= INDEPENDENT and (np.isnan(v["data"]) or
                                               v["data"] <= INDEPENDENT))


# --------------------------------------------------------------------------- a case
def cases(quick: bool = False) -> list[dict]:
    axes = QUICK if quick else AXES
    out = []
    for axis, values in axes.items():
        for v in values:
            for b in lcpfric.available_backends():
                forms = FORMULATIONS[:2] if quick else FORMULATIONS  # direct: the slow part
                for f in (("pivoting",) if b == "lemke" else forms):
                    out.append(dict(axis=axis, value=v, backend=b, formulation=f))
    return out


def classify(sol, is_wrong: bool) -> str:
    """The outcome class of a Solution (module docstring)."""
    S = lcpfric.Status
    if sol.found:
        return "found but wrong" if is_wrong else "solved"
    if sol.status is S.CERTIFICATE_FAILED:
        return "claimed solved, rejected"
    if sol.status in (S.TIME_LIMIT, S.ITERATION_LIMIT):
        return "time or work limit"
    return "failed, said so"


def _nearest(lcp, w) -> float | None:
    """How far the answer's forces are from the nearest enumerated solution (small LCPs),
    relative to the largest force."""
    if lcp.n > 14:
        return None
    f = lcp.layout.forces(w, lcp.M @ w + lcp.r)
    F = np.r_[f.P, f.S_T]
    best = np.inf
    for ws, zs in enumerate_lcp(lcp):
        g = lcp.layout.forces(ws, zs)
        G = np.r_[g.P, g.S_T]
        best = min(best, float(np.abs(F - G).max()) / max(1e-300, np.abs(G).max()))
    return best


def _one_line(msg) -> str:
    return " ".join(str(msg or "").split())


def run_case(case: dict) -> dict:
    """One backend with one formulation on one problem; every failure is the row's outcome."""
    lcp, facts = problem(case["axis"], case["value"])
    name, form = case["backend"], case["formulation"]
    t = tol_of(name)
    opts = t.options() if name == "lemke" else t.options(formulation=form)
    row = dict(n=lcp.n, tol=t.solve, **facts)
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings(), time_limit(CASE_SECONDS):
            warnings.simplefilter("ignore")
            sol = lcpfric.solve(lcp, name, tol=t.solve, time_limit=SOLVE_SECONDS, **opts)
            cert = float(sol.residuals.relative)
    except TimeoutError as exc:
        return row | dict(outcome="time or work limit", solve_status="alarm", error_type="",
                          message=str(exc), wall_s=time.perf_counter() - t0)
    except Exception as exc:  # recorded: the class "exception"
        return row | dict(outcome="exception", solve_status="", error_type=type(exc).__name__,
                          message=_one_line(exc)[:300], wall_s=time.perf_counter() - t0)
    wall = time.perf_counter() - t0
    v = violation(lcp.M, lcp.r, sol.w, _ruiz_of(case["axis"], case["value"]))
    bad = wrong(v)
    its = sol.iterations
    extra = {}
    if lcp.n <= 14 and lcp.layout is not None:  # which solution (the spring kinds)
        extra["P_node0"] = float(lcp.layout.forces(sol.w, sol.z).P[0])
    return row | dict(
        outcome=classify(sol, bad), solve_status=sol.status.value,
        backend_status=str(sol.extras.get("backend_status", "")), found=bool(sol.found),
        error_type="", message=_one_line(sol.message)[:300], certificate=cert,
        indep_raw=v["raw"], indep_eq=v["eq"], indep=v["worst"], indep_data=v["data"],
        indep_which=v["which"], independent_ok=not bad, w_inf=float(np.abs(sol.w).max()),
        r_inf=float(np.abs(lcp.r).max()),
        iterations=its if isinstance(its, int) else str(its), wall_s=wall,
        nearest=_nearest(lcp, sol.w) if sol.found else None, **extra)


STUDY = Study("stability", cases, run_case, report,
              description="Every backend and formulation on problems varied along one axis "
                          "at a time: the outcome class and an independent check.")


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--executor", default="serial")
    args = ap.parse_args(argv)
    study = Study("stability", cases(args.quick), run_case, report,
                  description=STUDY.description)
    print(run_study(study, OUT, executor=args.executor).report.read_text())


if __name__ == "__main__":
    main()

"""No silent wrong answer at any scale: thousands of seeded problems through every backend,
each answer judged by the independent checker of ``tests/adversarial.py`` (never by the
library's ``found`` or ``residuals``; ``found`` only says whether there is a claim to judge).

Failures print the failing cases by name with the checker's numbers (relative violations on
the unit problem: ``w_neg``, ``z_neg``, ``comp``, ``eq``) so that each can be rerun alone:
``adversarial.run(case)`` for the case of that name in ``adversarial.lemke_cases(group)``.
"""

from __future__ import annotations

import adversarial as A
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import lcpfric
from lcpfric.layout import Layout


def _report(verdicts, title: str, limit: int = 25) -> str:
    s = A.summarize(verdicts)
    bad = [v for v in verdicts if v.verdict in ("wrong", "error", "not-run")
           or v.guaranteed_miss or v.note.startswith("INCONSISTENT")]
    bad.sort(key=lambda v: v.verdict != "wrong")  # the wrong answers first
    lines = [f"{title}: tried {s['tried']}, right {s['right']}, WRONG {s['wrong']}, missed "
             f"{s['missed']} {s['miss_status']} (of which guaranteed {s['guaranteed']}), "
             f"time-limited {s['limited']}, errors {s['error']} (hangs {s['hang']}), "
             f"not run {s['not_run']}"]
    lines += ["  " + v.line() for v in bad[:limit]]
    if len(bad) > limit:
        lines.append(f"  … and {len(bad) - limit} more")
    return "\n".join(lines)


def _assert_clean(verdicts, title):
    print("\n" + _report(verdicts, title, limit=0))
    wrong = [v for v in verdicts if v.verdict == "wrong" or v.note.startswith("INCONSISTENT")]
    guaranteed = [v for v in verdicts if v.guaranteed_miss]
    # exceptions and hangs are bugs by the backend contract (items 4, 5)
    errors = [v for v in verdicts if v.verdict in ("error", "not-run")]
    assert not (wrong or guaranteed or errors), _report(verdicts, title)


# --------------------------------------------------------------------------- the suite itself
def test_suite_size():
    """The generators keep their promise (so that the batches below cannot shrink to
    nothing unnoticed): ≥ 1200 Lemke cases, a few hundred ContactProblem cases per QP
    backend, and every kind present."""
    n = {g: len(A.lemke_cases(g)) for g in A.LEMKE_GROUPS}
    print(n, sum(n.values()))
    assert sum(n.values()) >= 1200
    assert all(n[g] > 0 for g in A.LEMKE_GROUPS if g != "siconos")
    assert len(A.qp_cases()) >= 200
    kinds = {c.kind for g in A.LEMKE_GROUPS for c in A.base_cases(g)}
    assert {"friction", "contact", "enum-general", "enum-psd", "enum-nonneg", "enum-pmatrix",
            "enum-rankdef", "enum-integer", "degenerate", "murty", "trap", "ray"} <= kinds
    # theory guarantees something on a good share of the small cases (else the second
    # assertion of the Lemke batches could not fail)
    assert sum(c.guaranteed for c in A.base_cases("enum")) >= 200


def test_checker_can_fail_and_is_scale_invariant():
    """The checker rejects known wrong answers, accepts known right ones, and gives the
    same numbers on every scaled copy (it maps the answer back exactly)."""
    trap = next(c for c in A.base_cases("trap") if c.name == "trap/0")
    assert A.check(trap, [1.0, 0.0]).verdict == "right"
    assert A.check(trap, [0.0, 0.0]).verdict == "wrong"  # z = (−2, −1)
    tiny = next(c for c in A.base_cases("ray") if c.name == "ray/neg1-1e-11")
    v = A.check(tiny, [0.0])  # z = −1e-11 < 0: what a false "found" reports
    assert v.verdict == "wrong" and v.z_neg == pytest.approx(1.0)
    wrong = tried = 0
    for case in A.base_cases("enum")[:200]:
        if not case.solutions:
            continue
        w = case.solutions[0]
        ref = A.check(case, w)
        assert ref.verdict == "right", ref.line()
        # a wrong point: the solution with its positive entries moved by 1e-3 of their size
        # and every zero entry raised to 1e-3 of the largest (breaks complementarity)
        w_bad = w * (1 + 1e-3 * np.arange(1, case.n + 1)) + 1e-3 * max(np.max(w), 1.0)
        bad = A.check(case, w_bad)
        tried += 1
        wrong += bad.verdict == "wrong"
        for copy in A.lcp_copies(case):
            sc = copy.scaling
            z = case.M0 @ w + case.r0
            v = A.check(copy, w / sc.cols(case.n), sc.s * sc.rows(case.n) * z)
            assert v.verdict == "right" and v.worst <= max(1e-12, 10 * ref.worst), v.line()
            vb = A.check(copy, w_bad / sc.cols(case.n))
            assert vb.verdict == bad.verdict, f"{vb.line()}\n{bad.line()}"
            assert vb.worst == pytest.approx(bad.worst, rel=1e-6, abs=1e-12)
    assert tried >= 100 and wrong >= 0.9 * tried, (tried, wrong)


# --------------------------------------------------------------------------- Lemke
LEMKE_BATCHES = [(g, v) for g in A.LEMKE_GROUPS for v in A.VARIANT_CLASSES
                 if A.lemke_batch(g, v) or g == "siconos"]


@pytest.mark.parametrize(("group", "vclass"), LEMKE_BATCHES,
                         ids=[f"{g}-{v}" for g, v in LEMKE_BATCHES])
def test_lemke(group, vclass):
    """Zero found-but-wrong answers, zero misses where theory guarantees Lemke a solution
    (P-matrix, or copositive-plus and feasible), zero exceptions."""
    cases = A.lemke_batch(group, vclass)
    if group == "siconos" and not cases:
        pytest.skip(f"Siconos test data not found at {A.siconos_dir()}")
    assert cases
    _assert_clean(A.run_all(cases, "lemke"), f"lemke {group} {vclass}")


@pytest.mark.slow
@pytest.mark.parametrize("name", A.large_files() or ["(no data)"])
def test_lemke_siconos_large(name):
    """Siconos fc2d problems with n > 300 (slow: seconds to a minute per solve)."""
    if not A.large_files():
        pytest.skip(f"Siconos test data not found at {A.siconos_dir()}")
    cases = A.large_cases(only=name)
    assert cases
    _assert_clean(A.run_all(cases, "lemke", workers=1), f"lemke {name}")


# --------------------------------------------------------------------------- QP backends
QP_CLASSES = ("unit", "units")


@pytest.mark.parametrize("vclass", QP_CLASSES)
def test_qp_backend(qp_backend, vclass):
    """ContactProblems (k ≤ 8, m ∈ {0, 1, 2}) at unit scale and in other force and length
    units, at accuracy="high" and the table's solve tolerance, with a 10 s time limit: zero
    found-but-wrong answers and zero exceptions (a not-found answer is honest)."""
    backend = qp_backend
    cases = [c for c in A.qp_cases() if A.variant_class(c) == vclass]
    assert cases
    vs = A.run_all(cases, backend, time_limit=10)
    print("\n" + _report(vs, f"{backend} {vclass}", limit=0))
    # found-but-wrong, exceptions and hangs past the time limit (contract items 4, 5)
    bad = [v for v in vs if v.verdict in ("wrong", "error", "not-run")]
    assert not bad, _report(vs, f"{backend} {vclass}")


# --------------------------------------------------------------------------- properties
def _exponents(n):
    return st.lists(st.floats(-6.0, 6.0, allow_nan=False), min_size=n, max_size=n)


@st.composite
def scalings(draw, n, blocks=None):
    """An overall factor 10**(−8 … 8) and row and column factors 10**(−6 … 6) (shrinking
    towards no scaling); with a block layout, tied so that (43)'s structure survives."""
    s = 10.0 ** draw(st.floats(-8.0, 8.0, allow_nan=False))
    R = 10.0 ** np.array(draw(_exponents(n)))
    C = 10.0 ** np.array(draw(_exponents(n)))
    if blocks is not None and blocks.m:
        R, C = A._tied(blocks, R, C)
    return s, R, C


def skeel_bound(case, w):
    """Forward-error bound for a basic answer judged right at ``LEMKE_TOL``: with C the
    basis matrix of ``w``'s support and a componentwise backward error ε (the checker's
    measure), ``|δx| ≤ ε |C⁻¹| (|C| W + |r|)`` with W the checker's variable scales, hence
    ``max|δx| / max W ≤ 2 ε ‖ |C⁻¹| |C| ‖∞`` up to the |r| term, bounded the same way."""
    M, r = case.M0, case.r0
    basis = w > 0
    C = np.where(basis[None, :], -M, np.eye(case.n))
    Ci = np.abs(np.linalg.inv(C))
    kappa = float(np.max(Ci @ np.abs(C) @ np.ones(case.n)))
    kr = float(np.max(Ci @ np.abs(r))) / max(float(np.max(np.abs(w))), A.TINY)
    return 2 * A.LEMKE_TOL * (kappa + kr)


@settings(max_examples=80, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 6), seed=st.integers(0, 2**31 - 1), data=st.data())
def test_pmatrix_lcp_is_scale_invariant(n, seed, data):
    """A P-matrix LCP has exactly one solution and Lemke must find it; on a scaled copy it
    must find the same one, mapped back (within the forward-error bound of the checker's
    tolerance, :func:`skeel_bound`)."""
    rng = np.random.default_rng(seed)
    M = A._pmatrix(n, rng, seed)
    r = rng.standard_normal(n)
    unit = A._case("prop", f"prop/pmatrix-n{n}-s{seed}", M, r)
    assert unit.theory == "P-matrix" and unit.unique, unit.name
    (w_star,) = unit.solutions
    s, R, C = data.draw(scalings(n))
    copy = A.scaled(unit, "prop", s, R, C)
    bound = skeel_bound(unit, w_star)
    scale = float(np.max(np.maximum(np.abs(w_star), unit.omega()))) or 1.0
    for case in (unit, copy):
        v = A.run(case, "lemke")
        assert v.verdict == "right", v.line()
        err = float(np.max(np.abs(v.w0 - w_star))) / scale
        assert err <= bound, f"{v.line()} forward error {err:.2e} > bound {bound:.2e}"


def _physical(case, w0):
    """(forces, displacements) of a unit-scale answer of eq. (43): (P, S_T) and
    (D_n, D_T, q), from w0 and z = M0 w0 + r0 (recomputed)."""
    b, mu = case.blocks, case.problem0.mu
    z0 = case.M0 @ w0 + case.r0
    P, Tp, DTm = w0[b.P], w0[b.T_plus], w0[b.D_T_minus]
    q = w0[b.q_plus] - w0[b.q_minus]
    F = np.r_[P, Tp - mu * P]
    D = np.r_[z0[b.P], z0[b.T_plus] - DTm, q]
    return F, D


@settings(max_examples=60, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(k=st.integers(1, 6), m=st.integers(0, 1), seed=st.integers(0, 10**6),
       mu=st.floats(0.05, 1.0), data=st.data())
def test_decoupled_friction_is_scale_invariant(k, m, seed, mu, data):
    """Without normal–tangential coupling (B_nt = 0) and m ≤ 1, the contact problem has one
    solution in forces and displacements for any μ (the normal problem is a strictly convex
    QP in P, then the tangential one in S_T with the bound μP), so Lemke on a scaled copy
    must give the same found and, mapped back, the same P, S_T, D_n, D_T, q. Tolerance:
    the checker's 1e-8 times 1e3, the amplification measured from residuals to forces on
    these problems (tests/tolerances.py: force = 1000 × solve)."""
    mus = np.full(k, mu) * np.random.default_rng(seed).uniform(0.5, 1.0, k)
    p = lcpfric.testing.random_friction_problem(k, mus, m=m, seed=seed)
    p = lcpfric.ContactProblem(B_nn=p.B_nn, B_nt=0 * p.B_nt, B_tn=0 * p.B_tn, B_tt=p.B_tt,
                               mu=p.mu, beta=p.beta, F_n=p.F_n, F_t=p.F_t,
                               A_n=p.A_n if m else None, A_t=p.A_t if m else None,
                               HF=p.HF if m else None)
    unit = A._problem_case("prop", f"prop/decoupled-k{k}-m{m}-s{seed}", p, theory="")
    plain = data.draw(st.booleans())
    s, R, C = data.draw(scalings(unit.n, None if plain else unit.blocks))
    copy = A.scaled(unit, "prop", s, R, C, plain=plain)
    a, b = A.run(unit, "lemke"), A.run(copy, "lemke")
    assert a.verdict == "right", a.line()  # Lemke finds these (a regression otherwise)
    assert b.verdict == "right", b.line()
    (Fa, Da), (Fb, Db) = _physical(unit, a.w0), _physical(unit, b.w0)
    tol = 1e3 * A.LEMKE_TOL
    # relative to the answer's size or, where it has none (a closed, sticking node moves
    # by 0, computed as 1e-17), to the data's: the gaps and loads in r, the forces' ω
    bl = unit.blocks
    F_scale = max(np.max(np.abs(Fa)), np.max(unit.omega()[: 2 * k]))
    D_scale = max(np.max(np.abs(Da)), np.max(np.abs(unit.r0[: 2 * k])))
    assert np.max(np.abs(Fa - Fb)) <= tol * F_scale, f"{b.line()}\n{Fa}\n{Fb}"
    assert np.max(np.abs(Da - Db)) <= tol * D_scale, f"{b.line()}\n{Da}\n{Db}"
    assert bl.k == k


@settings(max_examples=80, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(k=st.integers(1, 8), m=st.integers(0, 2), seed=st.integers(0, 10**6),
       mu=st.lists(st.floats(0.05, 1.0), min_size=8, max_size=8), data=st.data())
def test_friction_lcp_scaled_copy_same_found(k, m, seed, mu, data):
    """A friction LCP of eq. (43) (coupled, unequal μ, rigid-body rows) and a scaled copy:
    Lemke reports the same found on both, and every found answer is right by the checker
    (the solution need not be unique, so the answers themselves are not compared)."""
    p = lcpfric.testing.random_friction_problem(k, np.array(mu[:k]), m=m, seed=seed)
    unit = A._problem_case("prop", f"prop/friction-k{k}-m{m}-s{seed}", p, theory="")
    plain = data.draw(st.booleans())
    s, R, C = data.draw(scalings(unit.n, None if plain else unit.blocks))
    copy = A.scaled(unit, "prop", s, R, C, plain=plain)
    a, b = A.run(unit, "lemke"), A.run(copy, "lemke")
    for v in (a, b):
        assert v.verdict in ("right", "missed"), v.line()
    assert a.verdict == b.verdict, f"{a.line()}\n{b.line()}"


def test_blocks_of_scaled_friction_copies_keep_the_structure():
    """The tied scalings keep (43)'s structure (q− = −q+ columns, V− = −V+ rows), so that
    a copy with a block layout is a valid input for a backend that relies on it."""
    case = next(c for c in A.base_cases("friction") if c.blocks.m == 2)
    rc = next(c for c in A.lcp_copies(case) if c.scaling.label == "rc")
    lcp = rc.lcp()
    b: Layout = lcp.layout
    np.testing.assert_array_equal(lcp.M[:, b.q_minus], -lcp.M[:, b.q_plus])
    np.testing.assert_array_equal(lcp.M[b.q_minus], -lcp.M[b.q_plus])
    np.testing.assert_array_equal(lcp.r[b.q_minus], -lcp.r[b.q_plus])

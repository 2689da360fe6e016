"""Cold solves in one compiled call (``lemke._quick``) and the certificate's compiled
clear-pass test (``certificate.clear_bound``): each is a shortcut that must reach exactly
what the general path reaches, and hand every case it does not settle to that path.

Each test compares the shortcut with the general path run in the same process (the shortcut
switched off), and checks the answers against the LCP's definition with code written here."""

from __future__ import annotations

import numpy as np
import pytest
from adversarial import GENERATORS, base_cases

from lcpfric import LCP, Status, certificate, solve
from lcpfric.backends import _kernel, lemke
from lcpfric.testing import random_friction_problem

pytest.importorskip("numba")


@pytest.fixture(autouse=True, scope="module")
def _compiled():
    assert _kernel.compiled() is not None  # the shortcut is taken only with the compiled loop


def _general(monkeypatch):
    """Switch the one-call path off (the general path of ``_attempts`` then runs)."""
    monkeypatch.setattr(lemke, "_quick", lambda *args: None)


class _Calls:
    """Counts the calls of a function (``_kernel.cold`` by default) and those that answered
    (did not return None)."""

    def __init__(self, monkeypatch, name="cold", module=_kernel):
        self.inner, self.count, self.answered = getattr(module, name), 0, 0
        monkeypatch.setattr(module, name, self)

    def __call__(self, *args):
        self.count += 1
        out = self.inner(*args)
        self.answered += out is not None
        return out


def _random_pd(rng, n):
    """A positive definite, non-symmetric ``M`` (a unique solution for every ``r``)."""
    A, S = rng.standard_normal((n, n)), rng.standard_normal((n, n))
    return A @ A.T / n + 0.1 * np.eye(n) + 0.3 * (S - S.T)


def _problems():
    # no rigid bodies (the mixed LCP of one starts from a basis, not cold); one chunk of
    # pivots (n ≤ 39) and several (n up to 240), and a matrix of two independent blocks
    out = []
    for k in (1, 2, 4, 7, 10, 13, 30, 80):
        for seed in range(3 if k < 30 else 1):
            prob = random_friction_problem(k, 0.2 + 0.1 * seed, seed=seed)
            out.append(prob.lcp())
    rng = np.random.default_rng(5)
    for n in (3, 8, 20, 40, 120):
        out.append(LCP(_random_pd(rng, n), rng.standard_normal(n), name=f"random n={n}"))
    M = np.zeros((60, 60))
    M[:25, :25], M[25:, 25:] = _random_pd(rng, 25), _random_pd(rng, 35)
    r = rng.standard_normal(60) * np.where(np.arange(60) < 25, 1e-6, 1.0)  # far apart
    out.append(LCP(M, r, name="two blocks"))
    return out


def _scaled(lcp, s):
    """The LCP in other units: every row of ``z`` and the data times ``s``."""
    return LCP(s * lcp.M, s * lcp.r, layout=None, name=lcp.name)


def _satisfies(lcp, w, tol):
    """``w`` against the definition, relative to the problem's own sizes: w ≥ 0, z ≥ 0 and
    min(w, z) = 0 within ``tol`` times the size of each row (the larger of its terms
    ``Σ|M_ij||w_j| + |r_i|`` and of its largest entry times ``max |w|``: a row with no data
    whose only term is a round-off of w is judged against the size w gives it) and of w."""
    M, r = lcp.M, lcp.r
    z = M @ w + r
    wsize = np.abs(w).max()
    rows = np.maximum(np.abs(M) @ np.abs(w) + np.abs(r), np.abs(M).max(axis=1) * wsize)
    if not (np.all(w >= 0) and np.all(z >= -tol * rows)):
        return False
    if wsize == 0:
        return True  # w = 0: complementary whatever z is
    zrel = np.divide(z, rows, out=np.zeros_like(z), where=rows > 0)  # (rows = 0: z = 0)
    return bool(np.all(np.minimum(w / wsize, zrel) <= tol))


@pytest.mark.parametrize("scale", [1e-8, 1.0, 1e8])
def test_the_one_call_path_reaches_the_general_paths_answer(monkeypatch, scale):
    lcps = [_scaled(p, scale) for p in _problems()]
    calls = _Calls(monkeypatch)
    quick = [solve(p) for p in lcps]
    assert calls.count == len(lcps)  # every one of these took it
    _general(monkeypatch)
    general = [solve(p) for p in lcps]
    assert calls.count == len(lcps)  # and the general path does not
    for p, a, b in zip(lcps, quick, general, strict=True):
        assert a.found and b.found, p.name
        # the same pivots from the same state: the same point, to the bit
        assert np.array_equal(a.w, b.w), p.name
        assert np.array_equal(a.basis, b.basis) and a.iterations == b.iterations
        assert a.extras["attempts"] == b.extras["attempts"]
        fa, fb = a.factor, b.factor
        assert np.array_equal(fa.xs, fb.xs) and np.array_equal(fa.rs, fb.rs)
        assert np.array_equal(fa.Kinv, fb.Kinv)
        for name in ("M", "r", "dw", "dz"):
            assert np.array_equal(getattr(fa.scaled, name), getattr(fb.scaled, name))
        # 1e-10: the certificate's tolerance, the answer checked here by the definition
        assert _satisfies(p, np.asarray(a.w), 1e-10), p.name


def test_a_warm_start_from_its_factor_is_the_general_paths(monkeypatch):
    prob = random_friction_problem(9, 0.3, seed=4)
    lcp = prob.lcp()
    first = solve(lcp)
    assert first.extras["attempts"][0]["start"] == "cold"
    # data with a solution by construction, (w*, z*) complementary on a random active set
    rng = np.random.default_rng(11)
    active = rng.random(lcp.n) < 0.5
    w_star = np.where(active, rng.uniform(0.5, 1.5, lcp.n) * np.abs(first.w).max(), 0.0)
    z_star = np.where(active, 0.0, rng.uniform(0.5, 1.5, lcp.n) * np.abs(lcp.r).max())
    nxt = lcp.with_rhs(z_star - lcp.M @ w_star)
    a = solve(nxt, warm_start=first)
    _general(monkeypatch)
    b = solve(nxt, warm_start=solve(lcp))
    assert a.found and a.iterations > 0  # it pivoted from the factor
    assert np.array_equal(a.w, b.w) and a.iterations == b.iterations
    assert a.extras["reused_factor"] and b.extras["reused_factor"]
    assert a.extras["attempts"] == b.extras["attempts"]


def test_what_it_cannot_settle_goes_the_general_way(monkeypatch):
    # each case ends the call without an answer, and the general path, starting over, must
    # end as it does alone: a ray (an infeasible LCP with a copositive-plus M); a run that
    # spends its budget (max_iter 12, where at least n = 30 pivots are needed); a drift check
    # that asks for a refactorization at the first check (refactor_tol 0: the Python loop
    # refactors there, from the same draw of the generator); the time up at once, and a time
    # limit too short for a run of several chunks in one call
    rng = np.random.default_rng(2)
    n = 30
    long = LCP(np.eye(n) + 0.01 * rng.standard_normal((n, n)), -rng.uniform(1, 2, n))
    infeasible = LCP([[1.0, -1.0], [-1.0, 1.0]], [-1.0, -1.0])
    cases = [(infeasible, {}), (long, dict(max_iter=12)), (long, dict(refactor_tol=0.0)),
             (long, dict(time_limit=1e-9)), (long, dict(time_limit=0.5))]
    calls = _Calls(monkeypatch)
    quick = [solve(p, **o) for p, o in cases]
    assert calls.count == 3  # the last two: the time is checked before the call
    _general(monkeypatch)
    general = [solve(p, **o) for p, o in cases]
    assert quick[0].status is Status.RAY_TERMINATION and not quick[0].found
    assert quick[1].extras["attempts"][0] == dict(start="cold", mixed=False,
                                                  status="iteration limit", pivots=12)
    assert quick[2].found and quick[2].iterations >= n
    assert quick[3].status is Status.TIME_LIMIT and quick[4].found
    for a, b in zip(quick, general, strict=True):
        assert a.status is b.status and np.array_equal(a.w, b.w)
        assert a.iterations == b.iterations
        assert a.extras["attempts"] == b.extras["attempts"]
    assert _satisfies(long, np.asarray(quick[2].w), 1e-10)


@pytest.mark.parametrize("group", sorted(GENERATORS))
def test_the_adversarial_cases_end_alike_either_way(monkeypatch, group):
    # ties, degenerate and enumerated LCPs, rays, traps, Murty's, the Siconos ones: each
    # with its own options, by the one-call path where it applies and by the general path
    cases = [c for c in base_cases(group) if c.M0.shape[0] < 600]
    calls = _Calls(monkeypatch)
    quick = [solve(c.lcp(), **c.options) for c in cases]
    taken = calls.count
    _general(monkeypatch)
    general = [solve(c.lcp(), **c.options) for c in cases]
    assert calls.count == taken
    for c, a, b in zip(cases, quick, general, strict=True):
        assert a.status is b.status and a.found == b.found, c.name
        assert np.array_equal(a.w, b.w) and a.iterations == b.iterations, c.name
        assert a.extras["attempts"] == b.extras["attempts"], c.name
    if group in ("enum", "degenerate", "ray", "trap", "murty"):
        assert taken > 0  # (plain LCPs: the one-call path serves these groups)


@pytest.mark.parametrize("scale", [1e-8, 1.0, 1e8])
def test_a_warm_start_with_no_pivot_is_the_general_paths(monkeypatch, scale):
    # from each first answer: the same data (its basis is the answer), the data times 1.7
    # (the same basis, scaled values), and data the basis does not solve (it pivots)
    rng = np.random.default_rng(3)
    lcps = [_scaled(p, scale) for p in _problems()]
    firsts = [solve(p) for p in lcps]
    cases = []
    for p, first in zip(lcps, firsts, strict=True):
        other = p.r + np.abs(p.r).max() * rng.standard_normal(p.n)
        cases += [(p.with_rhs(p.r), first), (p.with_rhs(1.7 * p.r), first),
                  (p.with_rhs(other), first)]
    at_once = _Calls(monkeypatch, "_at_once", lemke)
    fast = [solve(q, warm_start=f) for q, f in cases]
    answered = at_once.answered
    monkeypatch.setattr(lemke, "_at_once", lambda *args: None)
    slow = [solve(q, warm_start=f) for q, f in cases]
    assert answered >= 2 * len(lcps)  # the first two of each
    for (q, _), a, b in zip(cases, fast, slow, strict=True):
        assert a.status is b.status and np.array_equal(a.w, b.w), q.name
        assert a.iterations == b.iterations and a.extras == {**b.extras,
                                                             "wall_time": a.extras["wall_time"]}
        if a.found:
            assert a.iterations > 0 or np.array_equal(a.factor.Kinv, b.factor.Kinv)
            assert _satisfies(q, np.asarray(a.w), 1e-10), q.name


def _points(lcp, rng):
    """Lemke's answer and perturbations of it: near misses, a negative entry, far points."""
    w = np.asarray(solve(lcp).w)
    size = np.abs(w).max() + 1e-300
    return [w, w + 1e-7 * size * rng.standard_normal(w.size),
            np.where(np.arange(w.size) == rng.integers(w.size), -1e-6 * size, w),
            np.abs(w + size * rng.standard_normal(w.size)), np.zeros(w.size)]


def _decides_as_numpy(monkeypatch, lcp, w, tols):
    """``lcp.passes(w)`` with the compiled clear pass, without it and by the full residuals
    agree at each of ``tols`` and just below and above the point's own measure (each on a
    fresh copy of the LCP: nothing remembered); returns the residuals."""
    exact = lcp.residuals(w)
    compiled = certificate._COMPILED_BOUND[0]
    for tol in (*tols, exact.relative * (1 - 1e-3), exact.relative * (1 + 1e-3)):
        if not tol > 0:
            continue
        with_it = lcp.with_rhs(lcp.r).passes(w, None, tol)
        monkeypatch.setattr(certificate, "_COMPILED_BOUND", [None])
        without = lcp.with_rhs(lcp.r).passes(w, None, tol)
        monkeypatch.setattr(certificate, "_COMPILED_BOUND", [compiled])
        assert with_it == without == exact.passes(tol), tol
    return exact


@pytest.mark.parametrize("seed", range(12))
def test_the_compiled_clear_pass_decides_as_numpy(monkeypatch, seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 9))
    base = random_friction_problem(k, rng.uniform(0.05, 1.0, k), m=int(rng.integers(0, 3)),
                                   seed=seed).lcp()
    compiled = certificate._COMPILED_BOUND[0]
    assert compiled is not None
    for s in (1e-8, 1.0, 1e8):
        lcp = LCP(s * base.M, s * base.r, layout=base.layout)
        for w in _points(lcp, rng):
            exact = _decides_as_numpy(monkeypatch, lcp, w, (1e-16, 1e-12, 1e-10, 1e-6, 1e-2))
            # the bound bounds the certificate's measure (it is the clear pass's, which
            # takes a smaller row scale and leaves out the effect of w)
            zc = lcp.M @ w + lcp.r
            bound, plain = (f(zc, lcp.r, *_labels(lcp), w)
                            for f in (compiled, certificate.clear_bound))
            assert bound == plain  # the same arithmetic compiled and not
            assert bound >= exact.relative * (1 - 1e-12)


def _labels(lcp):
    """``(dz, dw, row_comp, col_comp, level)`` of ``lcp`` for ``clear_bound``, the level to
    be computed there."""
    u = lcp.units
    return u.dz, u.dw, u.row_comp, u.col_comp, np.full(u.n_comp, -1.0)


def test_the_compiled_clear_pass_leaves_what_it_cannot_decide():
    lcp = LCP(np.eye(2), [0.0, 0.0])  # no scale anywhere: only exact zeros pass
    compiled = certificate._COMPILED_BOUND[0]
    zero = np.zeros(2)
    assert compiled(lcp.r.copy(), lcp.r, *_labels(lcp), zero) == np.inf
    assert lcp.passes(zero) and not lcp.with_rhs(lcp.r).passes(np.array([1e-300, 0.0]))
    nan = np.array([np.nan, 0.0])
    other = LCP(np.eye(2), [0.0, 1.0])
    assert compiled(np.array([np.nan, 1.0]), other.r, *_labels(other), nan) == np.inf
    assert not other.passes(nan)


@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_clear_pass_decides_as_numpy_on_several_components(monkeypatch, seed):
    # independent blocks whose data differ by orders of magnitude: each judged on its own
    rng = np.random.default_rng(seed)
    sizes = rng.integers(1, 9, 3)
    n = int(sizes.sum())
    M = np.zeros((n, n))
    at = np.cumsum(np.concatenate([[0], sizes]))
    for a, b in zip(at[:-1], at[1:], strict=True):
        M[a:b, a:b] = _random_pd(rng, b - a)
    r = rng.standard_normal(n) * 10.0 ** rng.uniform(-8, 8, n).round()
    for s in (1e-8, 1.0, 1e8):
        lcp = LCP(s * M, s * r)
        assert lcp.units.n_comp >= 3
        for w in _points(lcp, rng):
            _decides_as_numpy(monkeypatch, lcp, w, (1e-12, 1e-6))


_NO_COMPILE = r"""
import json
import numpy as np
import lcpfric
from lcpfric.backends import _kernel
from lcpfric.testing import random_friction_problem
_kernel.compiled()
names = ("_loop", "cold", "values", "drift")
count = lambda: [len(getattr(_kernel, n).signatures) for n in names]
before = count()
mixed = random_friction_problem(6, 0.3, m=1, seed=2)  # rigid bodies: the general path
plain = random_friction_problem(30, 0.3, seed=2)  # the one-call path, several chunks
for prob in (mixed, plain):
    lcp = prob.lcp()
    first = lcpfric.solve(lcp)
    lcpfric.solve(lcp.with_rhs(lcp.r + 0.1 * np.abs(lcp.r).max()), warm_start=first)
lcpfric.solve(lcpfric.LCP([[2.0]], [-1.0]), engine="numba")  # a 1 x 1 LCP
print(json.dumps(dict(before=before, after=count())))
"""


def test_a_solve_compiles_nothing_the_warm_up_did_not():
    # numba compiles a function anew for each new combination of argument types (read-only
    # or not, C or F order): one a solve met first would compile there, for seconds, on a
    # machine whose cache does not have it; a fresh interpreter, so earlier tests hide none
    import json
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", _NO_COMPILE], check=True, capture_output=True,
                         text=True, timeout=600)
    counts = json.loads(out.stdout.strip().splitlines()[-1])
    assert counts["after"] == counts["before"] == [1, 1, 1, 1]


def test_records_made_without_init_have_every_field():
    """``solution.made`` sets a frozen record's fields without its ``__init__``: the records
    of the shortcuts and of the general path (a solution, its backend result, its factor)
    hold every field of their class, and ``dataclasses.replace`` rebuilds them equal."""
    import dataclasses

    from lcpfric.backends._factor import LemkeFactor
    from lcpfric.solution import BackendResult, Solution

    lcp = random_friction_problem(4, 0.3, seed=1).lcp()
    cold = solve(lcp)
    assert cold.extras["attempts"][0]["start"] == "cold"  # the one-call path
    warm = solve(lcp.with_rhs(lcp.r), warm_start=cold)
    assert warm.extras["reused_factor"] and warm.iterations == 0  # the warm shortcut
    general = solve(lcp, crash_start=False)  # no shortcut
    for sol, how in ((cold, {}), (warm, dict(warm_start=cold)), (general, dict(crash_start=False))):
        result = lemke.solve(lcp, **how)
        for rec, cls in ((sol, Solution), (result, BackendResult),
                         (sol.factor, LemkeFactor), (result.factor, LemkeFactor)):
            names = {f.name for f in dataclasses.fields(cls)}
            assert type(rec) is cls and names <= set(vars(rec)), (cls, names - set(vars(rec)))
            again = dataclasses.replace(rec)
            for f in names:
                a, b = getattr(rec, f), getattr(again, f)
                assert a is b or (isinstance(a, np.ndarray) and np.array_equal(a, b)), f
        with pytest.raises(dataclasses.FrozenInstanceError):
            sol.found = False

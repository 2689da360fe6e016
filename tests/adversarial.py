"""Adversarial LCPs and an independent checker: "no silent wrong answer at any scale".

Every case is generated at *unit scale* (``M0``, ``r0``; for friction problems the
:class:`~lcpfric.ContactProblem` too) and then possibly scaled: the LCP actually solved is

    M = s · R M0 C,   r = s · R r0          (s > 0, R, C positive diagonal)

so that its solutions are exactly ``w = C⁻¹ w0``, ``z = s R z0`` of the unit problem's. A
physically scaled contact problem (force unit c, length unit l) is such a scaling too:
``P, T+ ↦ c``, ``D_T−, q± ↦ l`` in ``w``, ``D_n, D_T+ ↦ l``, ``T−, V± ↦ c`` in ``z``; it is
built as a new ``ContactProblem`` and solved as such.

The checker (:func:`check`) never looks at the library's certificate: it maps a claimed
``(w, z)`` back to the unit problem and judges it there, each row against its own terms
``(|M0| |w0|)_i + |r0_i|`` (the size of what is added up in that row: rounding in a correct
solution is a few ulps of it, whatever the scale) and each ``w_j`` against the size of the
answer's own variables of its kind. Because the map back is exact, the verdict on a point is
the same for every scaled copy of a problem, which is the point of the suite.

Nothing here comes from the library except the data types (``LCP``, ``ContactProblem``,
``Layout``), the generator ``lcpfric.testing.random_friction_problem`` (data, not
judgement), the Siconos reader and ``lcpfric.solve`` itself. The enumeration of
complementary bases and the feasibility LP are written here (numpy, scipy.optimize).

Used by ``tests/test_adversarial.py`` (``import adversarial``) and ``studies/adversarial.py``.
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

import lcpfric
from lcpfric import LCP, ContactProblem
from lcpfric.layout import Layout
from lcpfric.testing import random_friction_problem

SEED = 20240611  # one root seed; every case derives its generator from it and its index

# --------------------------------------------------------------------------- tolerances
# Lemke answers: the backend certifies at tol = 1e-10 (natural residual over max(1, ‖r‖₂)),
# and a basic solution from a backward-stable solve of its basis has residuals of a few ulps
# of each row's terms (1e-16 … 1e-13 measured at unit scale, see studies/adversarial.py), so
# a correct answer, mapped back to the unit problem, is right to ~1e-12 relative per row. 1e-8
# leaves four orders of margin for the drift of the updated inverse (the backend refactors
# above 1e-9) and for ill-conditioned bases, and is still 1e8 times below an O(1) violation,
# which is what a wrong basis or a false "found" on scaled data produces.
LEMKE_TOL = 1e-8
# QP backends: certified at tol_of(backend).solve (1e-9 … 1e-7, tests/tolerances.py), an
# absolute natural residual on a problem whose ‖r‖₂ is O(1) … O(√n); rows whose own terms
# are small (T− rows of nodes near the cone's tip, open gaps of a few 1e-2) see that as up to
# ~1e3 times more relative to themselves: the same factor 1000 that the table's force
# tolerance takes over the solve tolerance. An unpolished interior-point answer then still
# passes; a wrong scaled answer (relative errors O(1)) does not.
QP_FACTOR = 1e3
# Enumerated basic points are accepted as solutions at 1e-10: dense LU solves of bases with
# cond ≤ 1e10 have residuals of a few ulps of the row terms; the clipping of basic values
# at −0 is then visible only at that level.
ENUM_TOL = 1e-10
ENUM_COND = 1e10  # bases above this condition number are treated as singular
EPS = np.finfo(float).eps
TINY = np.finfo(float).tiny


def qp_tol(backend: str) -> float:
    """The checker's tolerance for a QP backend (see ``QP_FACTOR``) and the solve tolerance
    of the suite's single tolerance table (tests/tolerances.py)."""
    from tolerances import tol_of

    return QP_FACTOR * tol_of(backend).solve


def solve_tol(backend: str) -> float:
    if backend == "lemke":
        return 1e-10
    from tolerances import tol_of

    return tol_of(backend).solve


def check_tol(backend: str) -> float:
    return LEMKE_TOL if backend == "lemke" else qp_tol(backend)


# --------------------------------------------------------------------------- cases
@dataclass(frozen=True, eq=False)
class Scaling:
    """``M = s · diag(R) M0 diag(C)``, ``r = s · diag(R) r0``; ``w0 = C w``, ``z0 = z / (sR)``."""

    s: float = 1.0
    R: np.ndarray | None = None
    C: np.ndarray | None = None
    label: str = "unit"

    def rows(self, n):
        return np.ones(n) if self.R is None else self.R

    def cols(self, n):
        return np.ones(n) if self.C is None else self.C

    def apply(self, M0, r0):
        n = len(r0)
        R, C = self.rows(n), self.cols(n)
        return self.s * (R[:, None] * M0 * C[None, :]), self.s * R * r0

    def back(self, w, z):
        n = len(w)
        w0 = self.cols(n) * w
        z0 = None if z is None else z / (self.s * self.rows(n))
        return w0, z0


_OMEGA: dict = {}  # (id(M0), id(r0)) -> (M0, r0 kept alive, ω)


@dataclass(frozen=True, eq=False)
class Case:
    """One problem: unit data, the scaling applied, and what is known about it.

    known : ``"enumerated"`` (every complementary basis tried and M nondegenerate: the list
        of solutions is complete, possibly empty), ``"exists"`` (some solution found by
        enumeration, or by construction), ``"none"`` (no solution: complete enumeration, an
        infeasible LP, or a Farkas certificate by construction), ``"unknown"``.
    theory : why Lemke's method must find a solution (``""``: no such guarantee). P-matrix
        (Lemke processes every LCP with M ∈ P: a secondary ray would give a nonzero x ≥ 0
        with x_i (Mx)_i ≤ 0 for all i, which a P-matrix excludes, CPS Thm 3.3.4), or M
        copositive-plus and the LCP feasible (CPS Thm 4.4.13). Eq. (43) with μ > 0 is not
        copositive-plus: a ray proves nothing there. The guarantee carries over to every
        scaled copy: Lemke with covering vector d on ``s R M C`` is Lemke on ``M`` with the
        covering vector ``R⁻¹ d / s > 0``, and both theorems hold for every d > 0.
    """

    name: str
    kind: str
    M0: np.ndarray
    r0: np.ndarray
    scaling: Scaling = field(default_factory=Scaling)
    blocks: Layout | None = None
    problem0: ContactProblem | None = None  # unit-scale contact problem
    problem: object | None = None  # a callable building the (physically scaled) problem solved
    known: str = "unknown"
    solutions: tuple = ()  # unit-scale w of the basic solutions enumeration found
    theory: str = ""
    unique: bool = False
    slow: bool = False
    options: dict = field(default_factory=dict)  # Lemke native options
    plain: bool = False  # solved as a plain LCP (no block layout, no problem)
    note: str = ""

    @property
    def n(self) -> int:
        return len(self.r0)

    @property
    def guaranteed(self) -> bool:
        return bool(self.theory)

    @property
    def variant(self) -> str:
        return self.scaling.label

    def lcp(self) -> LCP:
        """The LCP actually solved."""
        if self.problem is not None:
            return self.problem().lcp()
        if self.scaling.label == "unit" and self.problem0 is not None and not self.plain:
            return self.problem0.lcp()
        M, r = self.scaling.apply(self.M0, self.r0)
        return LCP(M, r, layout=None if self.plain else self.blocks, name=self.name)

    def omega(self) -> np.ndarray:
        """:func:`data_scale` of the unit problem (computed once per unit problem)."""
        key = (id(self.M0), id(self.r0))
        if key not in _OMEGA:
            _OMEGA[key] = (self.M0, self.r0, data_scale(self.M0, self.r0))
        return _OMEGA[key][2]

    def groups(self):
        """Index groups of like variables in w and in z (per physical kind with blocks)."""
        n = self.n
        if self.blocks is None:
            return [np.arange(n)], [np.arange(n)]
        b = self.blocks
        idx = np.arange(n)
        gw = [np.r_[idx[b.P], idx[b.T_plus]],  # forces: P, T+
              np.r_[idx[b.D_T_minus], idx[b.q_plus], idx[b.q_minus]]]  # D_T−, q±
        gz = [np.r_[idx[b.P], idx[b.T_plus]],  # displacements: D_n, D_T+
              np.r_[idx[b.D_T_minus], idx[b.q_plus], idx[b.q_minus]]]  # forces: T−, V±
        return [g for g in gw if g.size], [g for g in gz if g.size]


# --------------------------------------------------------------------------- the checker
@dataclass
class Verdict:
    """``verdict``: right / wrong (found, fails the check) / missed (not found) /
    time-limited / error (the backend raised, or hung past its time limit: a bug by the
    backend contract) / not-run (left after repeated hangs)."""

    case: str
    backend: str
    verdict: str
    status: str = ""
    w_neg: float = 0.0  # max over j of −w_j / (scale of w_j's kind), at unit scale
    z_neg: float = 0.0  # max over i of −z_i / (row i's terms)
    comp: float = 0.0  # max over i of min(|w_i| / scale, |z_i| / row terms)
    eq: float = 0.0  # max |z_claimed − (M w + r)| / row terms
    tol: float = 0.0
    dist: float | None = None  # to the nearest enumerated solution, relative to max|w|
    guaranteed_miss: bool = False
    seconds: float = 0.0
    note: str = ""
    w0: np.ndarray | None = field(default=None, repr=False)  # the answer, at unit scale

    @property
    def worst(self) -> float:
        return max(self.w_neg, self.z_neg, self.comp, self.eq)

    def line(self) -> str:
        d = "" if self.dist is None else f" dist={self.dist:.2e}"
        return (f"{self.case} [{self.backend}] {self.verdict} ({self.status}): "
                f"w_neg={self.w_neg:.2e} z_neg={self.z_neg:.2e} comp={self.comp:.2e} "
                f"eq={self.eq:.2e} tol={self.tol:.0e}{d}"
                + (" GUARANTEED" if self.guaranteed_miss else "")
                + (f" {self.note}" if self.note else ""))


def data_scale(M0, r0) -> np.ndarray:
    """``ω_j = min |r0_i| / |M0_ij|`` over the rows i where both are nonzero (0 if none):
    the size of ``w_j`` at which one of its terms equals the right-hand side of a row it
    enters. Data only (no answer), and it maps like ``w`` under every row and column
    scaling, so it gives each variable a scale of its own where the answer has none."""
    n = len(r0)
    out = np.full(n, np.inf)
    ar = np.abs(r0)
    for i0 in range(0, n, 512):  # in row blocks: the large Siconos problems have n = 6060
        A = np.abs(M0[i0:i0 + 512])
        with np.errstate(divide="ignore", invalid="ignore"):
            q = ar[i0:i0 + 512, None] / A
        q[(A == 0) | (ar[i0:i0 + 512, None] == 0)] = np.inf
        out = np.minimum(out, q.min(axis=0))
    out[~np.isfinite(out)] = 0.0
    return out


def _row_max(A, W):
    """``max_j A_ij W_j`` per row, in row blocks."""
    return np.concatenate([(A[i:i + 512] * W[None, :]).max(axis=1, initial=0.0)
                           for i in range(0, A.shape[0], 512)])


def measures(M0, r0, w0, z0=None, groups=None, omega=None):
    """Relative violations of ``(w0, z0)`` on the unit problem ``z = M0 w + r0``:
    ``(w_neg, z_neg, comp, eq)``, with z recomputed here from M0, w0, r0 and the claimed
    ``z0`` (if any) compared with it.

    ``w_j`` is measured against ``W_j = max(W_g, ω_j)``: ``W_g`` the largest |w| of its kind
    in the answer (forces or displacements with a block layout, all of w otherwise), ``ω_j``
    the data's own scale of that variable (:func:`data_scale`; it matters where the answer
    has no size of that kind, e.g. all forces zero and one of them 3e-36 by rounding).
    Row i is measured against ``T_i = max(t_i, ρ_i)``: its terms
    ``t_i = (|M0||w0|)_i + |r0_i|`` (rounding in a correct answer is a few ulps of them;
    with cancellation the row's value can be far smaller) and ``ρ_i = max_j |M0_ij| W_j``,
    the largest term the row has at the answer's (or the data's) size of each variable.
    ρ keeps a row fed only by rounding-sized basic values from being judged against that
    rounding itself, while ``z = −w − 1e-11`` (answer w = 0, data scale 1e-11) is judged
    against 1e-11 and fails. Everything is computed on the unit problem, so the measure is
    the same for every scaled copy."""
    n = len(r0)
    w0 = np.asarray(w0, dtype=float)
    if w0.shape != (n,) or not np.all(np.isfinite(w0)) or (
            z0 is not None and (np.shape(z0) != (n,) or not np.all(np.isfinite(z0)))):
        inf = float("inf")
        return inf, inf, inf, inf
    gw = groups[0] if groups is not None else [np.arange(n)]
    omega = data_scale(M0, r0) if omega is None else omega
    z = M0 @ w0 + r0
    W = np.zeros(n)
    for g in gw:
        W[g] = float(np.abs(w0[g]).max(initial=0.0))
    W = np.maximum(W, omega)
    A = np.abs(M0)
    t = A @ np.abs(w0) + np.abs(r0)
    T = np.maximum(np.maximum(t, _row_max(A, W)), TINY)
    W = np.maximum(W, TINY)
    w_neg = float(np.max(np.maximum(-w0, 0.0) / W))
    z_neg = float(np.max(np.maximum(-z, 0.0) / T))
    comp = float(np.max(np.minimum(np.abs(w0) / W, np.abs(z) / T)))
    eq = 0.0 if z0 is None else float(np.max(np.abs(np.asarray(z0, float) - z) / T))
    return w_neg, z_neg, comp, eq


def check(case: Case, w, z=None, tol: float = LEMKE_TOL, backend: str = "") -> Verdict:
    """Judge a claimed solution of ``case.lcp()``: right iff w ≥ 0, z ≥ 0, w∘z = 0 and
    z = M w + r (z recomputed; a given z must agree), each relative to its own row's terms
    and its own variables' size, on the unit problem (see :func:`measures`)."""
    w = np.asarray(w, dtype=float)
    z = None if z is None else np.asarray(z, dtype=float)
    w0, z0 = case.scaling.back(w, z)
    m = measures(case.M0, case.r0, w0, z0, case.groups(), case.omega())
    v = Verdict(case.name, backend, "right" if max(m) <= tol else "wrong", "", *m, tol=tol,
                w0=w0)
    if case.solutions:
        v.dist = min(float(np.max(np.abs(w0 - s))) / max(float(np.max(np.abs(s))),
                                                          float(np.max(np.abs(w0))), TINY)
                     for s in case.solutions)
    return v


def run(case: Case, backend: str = "lemke", *, tol: float | None = None,
        check_with: float | None = None, time_limit: float | None = 10.0, **options) -> Verdict:
    """Solve ``case`` with ``backend`` (QP backends at ``accuracy="high"``) and judge the
    answer with :func:`check`; ``found`` is only used to decide whether there is a claim."""
    tol = solve_tol(backend) if tol is None else tol
    ctol = check_tol(backend) if check_with is None else check_with
    opts = dict(case.options) if backend == "lemke" else {"accuracy": "high"}
    opts.update(options)
    if case.slow:
        time_limit = None  # the library's default by size
    t0 = time.perf_counter()
    try:
        lcp = case.lcp()  # inside: a problem the library refuses to build is its error
        sol = lcpfric.solve(lcp, backend, tol=tol, time_limit=time_limit, **opts)
    except Exception as exc:  # a bug by the backend contract (item 4): recorded, not hidden
        return Verdict(case.name, backend, "error", f"{type(exc).__name__}: {exc}"[:200],
                       tol=ctol, guaranteed_miss=case.guaranteed,
                       seconds=time.perf_counter() - t0)
    dt = time.perf_counter() - t0
    status = sol.status.value
    if sol.found:
        v = check(case, sol.w, sol.z, ctol, backend)
        v.status = status
    else:
        w0, z0 = case.scaling.back(np.asarray(sol.w, float), np.asarray(sol.z, float))
        m = measures(case.M0, case.r0, w0, z0, case.groups(), case.omega())
        limited = status == "time limit"
        v = Verdict(case.name, backend, "time-limited" if limited else "missed", status, *m,
                    tol=ctol, guaranteed_miss=case.guaranteed and not limited, w0=w0)
    v.seconds = dt
    if not sol.found and case.known == "none":
        v.note = "no solution exists"
    if v.verdict == "right" and case.known == "none":
        # the checker accepts a point of a problem proven to have no solution: either the
        # checker's tolerance or the proof is wrong; the tests treat it as a failure
        v.note = "INCONSISTENT: accepted on a problem with no solution"
    return v


def hard_limit(case: Case, time_limit: float | None = 10.0) -> float:
    """Wall-clock seconds after which a solve is declared hung: three times the time limit
    the backend was given (the library's default by size for slow cases), plus 5 s."""
    from lcpfric.backends import default_time_limit

    t = default_time_limit(case.n) if case.slow or time_limit is None else time_limit
    return 3.0 * t + 5.0


def run_all(cases, backend: str = "lemke", *, workers: int = 2, max_hangs: int = 2,
            time_limit: float | None = 10.0, **options) -> list[Verdict]:
    """:func:`run` on every case, in ``workers`` forked worker processes, each solve under a
    hard wall-clock limit (:func:`hard_limit`): a backend that ignores its time limit (a
    native solver stuck in C code cannot be interrupted in-process) is killed and the case
    recorded as an error ("hang"); after ``max_hangs`` hangs the remaining cases are recorded
    as not run, so a batch always ends. ``workers=0`` runs in this process, unguarded."""
    cases = list(cases)
    if workers <= 0:
        return [run(c, backend, time_limit=time_limit, **options) for c in cases]
    import multiprocessing as mp
    from multiprocessing.connection import wait

    ctx = mp.get_context("fork")  # the children inherit the generated cases: no pickling

    def serve(conn):
        while True:
            i = conn.recv()
            if i is None:
                return
            try:
                v = run(cases[i], backend, time_limit=time_limit, **options)
            except BaseException as exc:  # noqa: BLE001 - reported, never raised
                v = Verdict(cases[i].name, backend, "error", f"{type(exc).__name__}: {exc}")
            conn.send((i, v))

    def spawn():
        parent, child = ctx.Pipe()
        p = ctx.Process(target=serve, args=(child,), daemon=True)
        p.start()
        child.close()
        return [p, parent, None, 0.0]  # process, connection, current case, deadline

    results: list[Verdict | None] = [None] * len(cases)
    todo = list(range(len(cases)))[::-1]
    pool = [spawn() for _ in range(min(workers, len(cases)))]
    hangs = 0
    try:
        while True:
            for wk in pool:
                if wk[2] is None and todo and hangs < max_hangs:
                    i = todo.pop()
                    wk[2], wk[3] = i, time.monotonic() + hard_limit(cases[i], time_limit)
                    wk[1].send(i)
            busy = [wk for wk in pool if wk[2] is not None]
            if not busy:
                break
            ready = wait([wk[1] for wk in busy], timeout=0.25)
            now = time.monotonic()
            for k, wk in enumerate(pool):
                if wk[2] is None:
                    continue
                i = wk[2]
                if wk[1] in ready:
                    try:
                        j, v = wk[1].recv()
                        results[j] = v
                        wk[2] = None
                        continue
                    except (EOFError, OSError):
                        msg = "worker died"
                elif now > wk[3]:
                    msg = (f"hang: no answer in {hard_limit(cases[i], time_limit):.0f} s "
                           f"(time_limit={time_limit})")
                    hangs += 1
                else:
                    continue
                results[i] = Verdict(cases[i].name, backend, "error", msg,
                                     guaranteed_miss=cases[i].guaranteed)
                wk[0].kill()
                wk[0].join()
                pool[k] = spawn()
    finally:
        for wk in pool:
            try:
                wk[1].send(None)
            except (BrokenPipeError, OSError):
                pass
        for wk in pool:
            wk[0].join(timeout=5)
            if wk[0].is_alive():
                wk[0].kill()
    for i in todo:
        results[i] = Verdict(cases[i].name, backend, "not-run",
                             f"not run: the backend hung {hangs} times in this batch")
    return results


# --------------------------------------------------------------------------- enumeration
def _complementary(M, masks):
    n = M.shape[0]
    return np.where(masks[:, None, :], -M[None, :, :], np.eye(n)[None, :, :])


def enumerate_solutions(M, r, groups=None):
    """Every basic solution of ``z = M w + r`` over the 2ⁿ complementary bases (n ≤ 12):
    ``(list of w, complete)``. ``complete`` when every basis is nonsingular (cond ≤
    ENUM_COND): then every solution is the basic solution of the basis holding its support,
    so the list is the whole solution set."""
    M = np.asarray(M, float)
    r = np.asarray(r, float)
    n = len(r)
    assert n <= 12, n
    masks = ((np.arange(2**n)[:, None] >> np.arange(n)[None, :]) & 1).astype(bool)
    C = _complementary(M, masks)
    sv = np.linalg.svd(C, compute_uv=False)
    ok = sv[:, -1] > sv[:, 0] / ENUM_COND
    complete = bool(ok.all())
    sols = []
    if ok.any():
        x = np.linalg.solve(C[ok], np.broadcast_to(r, (int(ok.sum()), n))[..., None])[..., 0]
        for mask, xb in zip(masks[ok], x, strict=True):
            if xb.min() < -1e-6 * max(1.0, np.abs(xb).max()):
                continue
            w = np.where(mask, np.maximum(xb, 0.0), 0.0)
            if max(measures(M, r, w, None, groups)) <= ENUM_TOL:
                if not any(np.allclose(w, s, rtol=1e-9, atol=1e-12) for s in sols):
                    sols.append(w)
    return sols, complete


def principal_minors_positive(M) -> bool:
    """M ∈ P: every principal minor > 0 (n ≤ 12), with a relative margin."""
    n = M.shape[0]
    scale = max(1.0, float(np.abs(M).max()))
    for mask in range(1, 2**n):
        idx = [j for j in range(n) if mask >> j & 1]
        if np.linalg.det(M[np.ix_(idx, idx)]) <= 1e-10 * scale ** len(idx):
            return False
    return True


def is_psd(M) -> bool:
    S = 0.5 * (M + M.T)
    return bool(np.linalg.eigvalsh(S)[0] >= -1e-12 * max(1.0, float(np.abs(S).max())))


def feasible_point(M, r):
    """A verified point of ``{w ≥ 0, M w + r ≥ 0}`` from an LP (scipy's HiGHS), or None.
    The point is checked here against each row's terms (1e-10), not taken on trust."""
    from scipy.optimize import linprog

    n = len(r)
    res = linprog(np.ones(n), A_ub=-M, b_ub=r, bounds=[(0, None)] * n, method="highs")
    if res.status != 0 or res.x is None:
        return None
    w = np.maximum(res.x, 0.0)
    z = M @ w + r
    t = np.abs(M) @ w + np.abs(r)
    return w if np.all(z >= -1e-10 * np.maximum(t, TINY)) else None


def theory_of(M, r, sols, feasible=None) -> str:
    """Why Lemke must find a solution (see :class:`Case`), or ""."""
    n = M.shape[0]
    if n <= 10 and principal_minors_positive(M):
        return "P-matrix"
    cp = ""
    if is_psd(M):
        cp = "PSD (copositive-plus)"
    elif np.all(M >= 0) and np.all(np.diag(M) > 0):
        cp = "nonnegative, positive diagonal (strictly copositive)"
    if not cp:
        return ""
    if feasible is None:
        feasible = bool(sols) or feasible_point(M, r) is not None
    return f"{cp} and feasible" if feasible else ""


def _known(sols, complete, M=None, r=None):
    if complete:
        return "enumerated"
    if sols:
        return "exists"
    if M is not None and feasible_point(M, r) is None:
        return "none"  # not even feasible
    return "unknown"


def _case(kind, name, M0, r0, *, enumerate_=True, blocks=None, problem0=None, **kw):
    M0 = np.array(M0, dtype=float)
    r0 = np.array(r0, dtype=float)
    M0.setflags(write=False)
    r0.setflags(write=False)
    sols, complete = [], False
    tmp = Case(name, kind, M0, r0, blocks=blocks)
    if enumerate_ and len(r0) <= 12:
        sols, complete = enumerate_solutions(M0, r0, tmp.groups())
    known = kw.pop("known", None) or (_known(sols, complete, M0, r0) if enumerate_ and
                                      len(r0) <= 12 else "unknown")
    theory = kw.pop("theory", None)
    if theory is None:
        theory = theory_of(M0, r0, sols) if len(r0) <= 300 else ""
    if known == "none":
        theory = ""  # nothing to find
    unique = kw.pop("unique", None)
    if unique is None:
        unique = known == "enumerated" and len(sols) == 1
    return Case(name, kind, M0, r0, blocks=blocks, problem0=problem0, known=known,
                solutions=tuple(sols), theory=theory, unique=unique, **kw)


def _problem_case(kind, name, prob: ContactProblem, **kw):
    lcp = prob.lcp()
    return _case(kind, name, lcp.M, lcp.r, blocks=lcp.layout.sizes_only(), problem0=prob,
                 enumerate_=lcp.n <= 8, **kw)


# --------------------------------------------------------------------------- generators
def _rng(*key):
    return np.random.default_rng([SEED, *key])


def _size(rng, lo=1, hi=8):
    # mostly small: n = lo … hi, weighted towards the middle
    return int(rng.integers(lo, hi + 1))


def gen_friction(count=240):
    """Random friction LCPs of eq. (43), unequal μ ∈ U[0.05, 1] per node, m ∈ {0, 1, 2},
    k = 1 … 12 (five in six) or 13 … 30."""
    out = []
    for i in range(count):
        rng = _rng(1, i)
        k = int(rng.integers(1, 13)) if i % 6 else int(rng.integers(13, 31))
        m = i % 3
        mu = rng.uniform(0.05, 1.0, k)
        p = random_friction_problem(k, mu, m=m, seed=1000 + i)
        out.append(_problem_case("friction", f"friction/k{k}-m{m}-s{i}", p, theory=""))
    return out


def own_contact_problem(k, m, seed, *, coupled=True) -> ContactProblem:
    """A second family of small contact problems (independent of lcpfric.testing): a random
    SPD flexibility, gaps in [−1, 0.3], unequal μ, rigid-body rows with a balanceable load."""
    rng = _rng(2, seed)
    L = rng.standard_normal((2 * k, 2 * k))
    B = L @ L.T / (2 * k) + 0.1 * np.eye(2 * k)
    if not coupled:
        B[:k, k:] = 0.0
        B[k:, :k] = 0.0
    mu = rng.uniform(0.05, 1.0, k)
    kw = dict(B_nn=B[:k, :k], B_nt=B[:k, k:], B_tn=B[k:, :k], B_tt=B[k:, k:], mu=mu,
              beta=rng.uniform(-1.0, 0.3, k), F_t=rng.standard_normal(k),
              name=f"own k={k} m={m} seed={seed}")
    if m:
        A_n = rng.uniform(0.5, 1.5, (k, m))
        A_t = 0.3 * rng.standard_normal((k, m))
        P, S = rng.uniform(0, 1, k), rng.uniform(-1, 1, k) * mu * rng.uniform(0, 1, k)
        kw.update(A_n=A_n, A_t=A_t, HF=-(A_n.T @ P + A_t.T @ S) * rng.uniform(0.5, 1.5))
    return ContactProblem(**kw)


def gen_contact(count=48):
    """Small ContactProblems for every backend (the QP backends need the structure):
    k = 1 … 8, m ∈ {0, 1, 2}, half from lcpfric.testing, half from own_contact_problem."""
    out = []
    for i in range(count):
        k, m = 1 + i % 8, (i // 8) % 3
        if i % 2:
            mu = _rng(3, i).uniform(0.05, 1.0, k)
            p = random_friction_problem(k, mu, m=m, seed=2000 + i)
            tag = "rfp"
        else:
            p = own_contact_problem(k, m, i)
            tag = "own"
        out.append(_problem_case("contact", f"contact/{tag}-k{k}-m{m}-s{i}", p, theory=""))
    # the one known failure of the QP backends on scaled data: two nodes, B × 1e8
    p = own_contact_problem(2, 0, 999)
    out.append(_problem_case("contact", "contact/own-k2-m0-s999", p, theory=""))
    return out


def _spd(n, rng):
    A = rng.standard_normal((n, n))
    return A @ A.T / n + 0.1 * np.eye(n)


def _skew(n, rng, a=0.5):
    K = a * rng.standard_normal((n, n))
    return K - K.T


def gen_enum(count=80):
    """Small LCPs (n ≤ 8) whose solution sets are enumerated, six families."""
    out = []
    fams = ["general", "psd", "nonneg", "pmatrix", "rankdef", "integer"]
    for fi, fam in enumerate(fams):
        for i in range(count):
            rng = _rng(4, fi, i)
            n = _size(rng)
            r = rng.standard_normal(n)
            if fam == "general":
                M = rng.standard_normal((n, n))
            elif fam == "psd":
                M = _spd(n, rng) + (_skew(n, rng) if i % 2 else 0.0)
                if i % 4 == 3:  # semidefinite: a null direction of the symmetric part
                    v = rng.standard_normal((n, 1))
                    P = np.eye(n) - v @ v.T / float(np.sum(v * v))
                    M = P @ M @ P
            elif fam == "nonneg":
                M = np.abs(rng.standard_normal((n, n))) * (rng.uniform(size=(n, n)) < 0.6)
                np.fill_diagonal(M, rng.uniform(0.1, 2.0, n))
            elif fam == "pmatrix":
                M = _pmatrix(n, rng, i)
            elif fam == "rankdef":
                k = int(rng.integers(0, n)) if n > 1 else 0
                M = rng.standard_normal((n, k)) @ rng.standard_normal((k, n))
                if i % 3 == 0:  # PSD of low rank: copositive-plus
                    U = rng.standard_normal((n, k))
                    M = U @ U.T
            else:  # integer: entries −2 … 2, r with zeros
                n = int(rng.integers(2, 7))
                M = rng.integers(-2, 3, (n, n)).astype(float)
                r = rng.integers(-2, 3, n).astype(float)
            out.append(_case(f"enum-{fam}", f"enum-{fam}/n{n}-s{i}", M, r))
    return out


def _pmatrix(n, rng, i):
    """P-matrices that are not all positive definite: diagonally dominant with random signs,
    triangular-ish (permuted similar to lower triangular with positive diagonal), or PD."""
    kind = i % 3
    if kind == 0:
        M = rng.standard_normal((n, n))
        d = np.abs(M).sum(axis=1) - np.abs(np.diag(M)) + rng.uniform(0.05, 1.0, n)
        np.fill_diagonal(M, d)
    elif kind == 1:
        L = np.tril(3 * rng.standard_normal((n, n)), -1) + np.diag(rng.uniform(0.2, 2.0, n))
        p = rng.permutation(n)
        M = L[np.ix_(p, p)]
    else:
        M = _spd(n, rng) + _skew(n, rng, 1.0)
    assert principal_minors_positive(M)
    return M


def gen_degenerate(count=30):
    """Degenerate LCPs: r with many zeros, repeated columns, r = 0, and eq. (43) with zero
    loads (grazing contact)."""
    out = []
    for i in range(count):
        rng = _rng(5, i)
        n = _size(rng, 2, 8)
        # r with many zeros, positive definite M (unique solution, degenerate vertex)
        M = _spd(n, rng) + _skew(n, rng)
        r = rng.standard_normal(n) * (rng.uniform(size=n) < 0.3)
        out.append(_case("degenerate", f"degenerate/rzeros-pd-n{n}-s{i}", M, r))
        # r with zeros, general M
        M = rng.standard_normal((n, n))
        r = rng.standard_normal(n) * (rng.uniform(size=n) < 0.4)
        out.append(_case("degenerate", f"degenerate/rzeros-gen-n{n}-s{i}", M, r))
        # repeated columns (general) and repeated rows and columns (PSD)
        M = rng.standard_normal((n, n))
        j1, j2 = rng.choice(n, 2, replace=False)
        M[:, j2] = M[:, j1]
        out.append(_case("degenerate", f"degenerate/repcol-gen-n{n}-s{i}", M,
                         rng.standard_normal(n)))
        U = rng.standard_normal((n, n))
        U[j2] = U[j1]
        out.append(_case("degenerate", f"degenerate/repcol-psd-n{n}-s{i}", U @ U.T,
                         rng.standard_normal(n) * (rng.uniform(size=n) < 0.7)))
        # r = 0: w = 0 is a solution
        out.append(_case("degenerate", f"degenerate/r0-n{n}-s{i}", rng.standard_normal((n, n)),
                         np.zeros(n), known="exists"))
        # eq. (43) with zero loads: all zero; grazing (β = 0) with a tangential load;
        # half the nodes touching with the body pressed (m = 1)
        k, m = 1 + i % 6, i % 3
        base = random_friction_problem(k, _rng(6, i).uniform(0.05, 1.0, k), m=m, seed=3000 + i)
        f = {a: getattr(base, a) for a in ("B_nn", "B_nt", "B_tn", "B_tt", "mu")}
        rb = dict(A_n=base.A_n, A_t=base.A_t) if m else {}
        variants = {
            "zero": dict(beta=np.zeros(k), HF=np.zeros(m)) if m else dict(beta=np.zeros(k)),
            "graze": dict(beta=np.zeros(k), F_t=0.1 * rng.standard_normal(k),
                          **({"HF": np.zeros(m)} if m else {})),
        }
        if m:
            variants["pressed"] = dict(beta=np.where(np.arange(k) % 2, 0.0, 0.05), HF=base.HF)
        for tag, extra in variants.items():
            p = ContactProblem(**f, **rb, **extra)
            out.append(_problem_case("degenerate", f"degenerate/fric-{tag}-k{k}-m{m}-s{i}", p,
                                     theory=""))
    return out


def murty(n):
    return np.eye(n) + 2 * np.tril(np.ones((n, n)), -1), -np.ones(n)


def gen_murty():
    out = []
    for n in range(3, 9):
        M, r = murty(n)
        out.append(_case("murty", f"murty/n{n}", M, r))
        out.append(_case("murty", f"murty/n{n}-nocrash", M, r,
                         options=dict(crash_start=False)))
    return out


# Cycling / tie traps: z = M w + r with M = [[2, 2], [1, 0]], r = (−2, −1) (solution w = (1, 0));
# the others were found by a seeded search over integer LCPs (entries of M in −2 … 2, of r in
# −2 … 0, n = 2 and 3; `python studies/adversarial.py --search-traps`): a solution exists,
# Lemke from w = 0 finds it, and with artificial_leaves_on_tie=False it ends on a false ray.
TRAPS = [
    ([[2, 2], [1, 0]], [-2, -1]),
    ([[2, 1], [1, -1]], [-2, -1]),
    ([[1, 1], [1, -2]], [-1, -1]),
    ([[2, -1], [2, -2]], [-2, -2]),
    ([[2, 1, 1], [2, 0, 0], [-2, -2, 2]], [-2, -1, -1]),
    ([[2, -1, 2], [1, 0, 0], [1, -1, 0]], [-2, -1, -1]),
    ([[1, 1, 2], [0, 0, -1], [1, -2, 0]], [-2, 0, -2]),
]


def gen_traps():
    out = []
    for i, (M, r) in enumerate(TRAPS):
        out.append(_case("trap", f"trap/{i}", M, r))
        out.append(_case("trap", f"trap/{i}-nocrash", M, r, options=dict(crash_start=False)))
    # nonnegative with a zero diagonal (copositive, not strictly): every pair is a solution
    out.append(_case("trap", "trap/zero-diag", [[0, 1, 1], [1, 0, 1], [1, 1, 0]],
                     [-1, -1, -1]))
    return out


def gen_rays(count=40):
    """Rays and infeasible LCPs (and some with continua of solutions)."""
    out = [
        _case("ray", "ray/neg1-1e-11", [[-1.0]], [-1e-11], known="none"),
        _case("ray", "ray/neg1", [[-1.0]], [-1.0], known="none"),
        _case("ray", "ray/diag1m1", np.diag([1.0, -1.0]), [1.0, -1.0], known="none"),
        _case("ray", "ray/zero-neg", [[0.0]], [-1e-9], known="none"),
        _case("ray", "ray/ones2", [[1, 1], [1, 1]], [-1, -1], known="exists"),
        _case("ray", "ray/zeroM", np.zeros((3, 3)), [1.0, 0.0, 2.0], known="exists"),
    ]
    for i in range(count):
        rng = _rng(7, i)
        n = _size(rng, 2, 8)
        # copositive-plus made infeasible: M PSD with M y = Mᵀ y = 0 for a y ≥ 0, yᵀ r < 0,
        # so yᵀ z = yᵀ r < 0 for every w (Farkas): no feasible point
        y = rng.uniform(0.1, 1.0, n) * (rng.uniform(size=n) < 0.7)
        y[int(rng.integers(n))] = 1.0
        P = np.eye(n) - np.outer(y, y) / (y @ y)
        M = P @ (_spd(n, rng) + _skew(n, rng)) @ P
        r = rng.standard_normal(n)
        delta = (1.0, 1e-3, 1e-6)[i % 3]
        r = r - y * ((y @ r) + delta * np.linalg.norm(y) * np.linalg.norm(r)) / (y @ y)
        out.append(_case("ray", f"ray/copos-infeasible-n{n}-d{delta:.0e}-s{i}", M, r,
                         known="none"))
        # a row ≤ 0 with r_i < 0: row i is negative for every w ≥ 0
        M = rng.standard_normal((n, n))
        j = int(rng.integers(n))
        M[j] = -np.abs(M[j])
        r = rng.standard_normal(n)
        r[j] = -abs(r[j]) - 0.1
        out.append(_case("ray", f"ray/neg-row-n{n}-s{i}", M, r, known="none"))
        if i % 2 == 0:  # PSD rank-deficient with r = −M y0: continua of solutions
            k = int(rng.integers(1, n))
            U = rng.standard_normal((n, k))
            M = U @ U.T
            y0 = rng.uniform(0, 1, n) * (rng.uniform(size=n) < 0.6)
            out.append(_case("ray", f"ray/psd-continuum-n{n}-s{i}", M, -M @ y0 + 0.0,
                             known="exists"))
    return out


def siconos_dir() -> Path:
    """``$LCPFRIC_SICONOS_DATA``, else ``tests/data/siconos`` beside this file (the library's
    own default, computed from here so that the suite can judge another copy of the library
    on the same data)."""
    import os

    env = os.environ.get("LCPFRIC_SICONOS_DATA")
    if env:
        return Path(env).expanduser().resolve()
    return Path(__file__).resolve().parent / "data" / "siconos"


SICONOS_FAST_N = 300


def fc2d_size(path: Path) -> int:
    """n = 3 × (number of contacts) of a Siconos fc2d file, from its header alone (the
    dimension, then the number of contacts), without reading the matrix."""
    tokens: list[str] = []
    with open(path) as fh:
        for line in fh:
            tokens += line.split()
            if len(tokens) >= 2:
                break
    return 3 * int(float(tokens[1]))


def gen_siconos(large: bool = False, only: str | None = None):
    """The Siconos LCPs (all) and fc2d friction problems with n ≤ 300; ``large``: the fc2d
    problems with n > 300 instead (marked slow), or only the file ``only``."""
    from lcpfric.io import read_siconos

    d = siconos_dir()
    out = []
    if not d.is_dir():
        return out
    if not large:
        for f in sorted((d / "lcp").glob("*.dat")):
            lcp = read_siconos(f)
            out.append(_case("siconos-lcp", f"siconos-lcp/{f.stem}", lcp.M, lcp.r))
    for f in sorted((d / "fc2d").glob("*.dat")):
        if (fc2d_size(f) > SICONOS_FAST_N) != large or only not in (None, f.stem):
            continue
        p = read_siconos(f)
        out.append(_problem_case("siconos-fc2d", f"siconos-fc2d/{f.stem}", p, theory="",
                                 slow=large))
    return out


GENERATORS = {
    "friction": gen_friction,
    "contact": gen_contact,
    "enum": gen_enum,
    "degenerate": gen_degenerate,
    "murty": gen_murty,
    "trap": gen_traps,
    "ray": gen_rays,
    "siconos": gen_siconos,
}


@functools.cache
def base_cases(group: str) -> tuple[Case, ...]:
    """The unit-scale cases of one generator (cached: the scaled copies share them)."""
    return tuple(GENERATORS[group]())


# --------------------------------------------------------------------------- scaled copies
def _tied(blocks: Layout, v_rows, v_cols):
    """Row/column factors that keep the structure of (43) (q− = −q+ columns, V− = −V+
    rows): the q− and V− factors equal the q+ and V+ ones."""
    b = blocks
    R, C = v_rows.copy(), v_cols.copy()
    R[b.q_minus] = R[b.q_plus]
    C[b.q_minus] = C[b.q_plus]
    return R, C


def scaled(case: Case, label: str, s=1.0, R=None, C=None, plain=None) -> Case:
    sc = Scaling(s, R, C, label)
    return replace(case, name=f"{case.name}/{label}", scaling=sc, problem=None,
                   plain=case.plain if plain is None else plain)


def lcp_copies(case: Case, index: int = 0) -> list[Case]:
    """Scaled copies of an LCP: × 1e-8, × 1e8, random row and column factors
    10**U(−6, 6) (tied to keep (43)'s structure when there is a block layout), and for
    block-structured cases also untied factors on the plain LCP."""
    n = case.n
    rng = _rng(8, index, n, int(1e6 * abs(case.r0).sum()) % 1000003)
    out = [scaled(case, "x1e-08", 1e-8), scaled(case, "x1e+08", 1e8)]
    R = 10.0 ** rng.uniform(-6, 6, n)
    C = 10.0 ** rng.uniform(-6, 6, n)
    if case.blocks is not None and case.blocks.m:
        Rt, Ct = _tied(case.blocks, R, C)
        out.append(scaled(case, "rc", 1.0, Rt, Ct))
    else:
        out.append(scaled(case, "rc", 1.0, R, C))
    if case.blocks is not None:
        out.append(scaled(case, "rc-plain", 1.0, R, C, plain=True))
    return out


def physical_copy(case: Case, c: float, l: float, label: str) -> Case:
    """The contact problem in other units: forces × c, lengths × l (B ↦ B l / c, β, F ↦ l,
    HF ↦ c), built as a new ContactProblem; its LCP is the unit one scaled by
    ``w = diag(c, c, l, l, l)·w0``, ``z = diag(l, l, c, c, c)·z0``."""
    p = case.problem0
    k, m = p.k, p.m

    def make():
        return ContactProblem(
            B_nn=p.B_nn * (l / c), B_nt=p.B_nt * (l / c), B_tn=p.B_tn * (l / c),
            B_tt=p.B_tt * (l / c), mu=p.mu, beta=p.beta * l, F_n=p.F_n * l, F_t=p.F_t * l,
            A_n=p.A_n if m else None, A_t=p.A_t if m else None, HF=p.HF * c if m else None,
            dF_n=p.dF_n * l, dF_t=p.dF_t * l, dHF=p.dHF * c if m else None,
            name=f"{p.name} c={c:g} l={l:g}")

    R = np.r_[np.full(2 * k, l), np.full(k + 2 * m, c)]
    C = np.r_[np.full(2 * k, 1.0 / c), np.full(k + 2 * m, 1.0 / l)]
    return replace(case, name=f"{case.name}/{label}", scaling=Scaling(1.0, R, C, label),
                   problem=functools.lru_cache(maxsize=1)(make), plain=False)


PHYSICAL = [  # (label, c, l): force unit and length unit changes
    ("force1e-08", 1e-8, 1.0),  # B × 1e8
    ("force1e+08", 1e8, 1.0),  # B × 1e-8
    ("length1e-08", 1.0, 1e-8),
    ("length1e+08", 1.0, 1e8),  # B × 1e8
]


def physical_copies(case: Case, index: int = 0) -> list[Case]:
    rng = _rng(9, index)
    out = [physical_copy(case, c, l, lab) for lab, c, l in PHYSICAL]
    c, l = 10.0 ** rng.uniform(-6, 6, 2)
    out.append(physical_copy(case, c, l, "units-random"))
    return out


def with_copies(cases, physical=1) -> list[Case]:
    """Each case with its LCP-level copies, and its physical-unit copies for every
    ``physical``-th contact problem (0: none)."""
    out = []
    for i, c in enumerate(cases):
        out.append(c)
        out += lcp_copies(c, i)
        if physical and i % physical == 0 and c.problem0 is not None:
            out += physical_copies(c, i)
    return out


# --------------------------------------------------------------------------- the suites
LEMKE_GROUPS = ("friction", "enum", "degenerate", "murty", "trap", "ray", "siconos",
                "contact")


def lemke_cases(group: str, quick: bool = False) -> list[Case]:
    """Every case of ``group`` with its scaled copies (LCP-level for all, physical units
    too for contact problems)."""
    base = list(base_cases(group))
    if quick:
        base = base[::5] if len(base) > 20 else base
    # physical-unit copies: every contact and Siconos problem, every third random friction
    # problem (the contact group has them all; this keeps the suite inside its budget)
    return with_copies(base, physical={"contact": 1, "siconos": 1, "friction": 3}.get(group, 0))


VARIANT_CLASSES = ("unit", "x1e-08", "x1e+08", "rc", "units")


def variant_class(case: Case) -> str:
    lab = case.scaling.label
    if lab in ("unit", "x1e-08", "x1e+08"):
        return lab
    return "rc" if lab.startswith("rc") else "units"


@functools.cache
def _lemke_cases_cached(group: str) -> tuple[Case, ...]:
    return tuple(lemke_cases(group))


def lemke_batch(group: str, vclass: str) -> list[Case]:
    """The cases of one generator group and one class of scaling (a test batch)."""
    return [c for c in _lemke_cases_cached(group) if variant_class(c) == vclass]


def large_files() -> list[str]:
    """The Siconos fc2d files with n > 300 (from their headers)."""
    d = siconos_dir() / "fc2d"
    if not d.is_dir():
        return []
    return [f.stem for f in sorted(d.glob("*.dat")) if fc2d_size(f) > SICONOS_FAST_N]


def large_cases(only: str | None = None) -> list[Case]:
    """The Siconos fc2d problems with n > 300 (slow): unit, × 1e-8 and row/column scaled
    copies."""
    out = []
    for c in gen_siconos(large=True, only=only):
        out += [c, *(x for x in lcp_copies(c) if x.scaling.label in ("x1e-08", "rc"))]
    return out


def qp_cases(quick: bool = False) -> list[Case]:
    """ContactProblem cases for the QP backends: the contact family (k ≤ 8) at unit scale
    and in other physical units (the QP backends need the structured problem, so the
    copies are new ContactProblems, not scaled LCPs)."""
    base = list(base_cases("contact"))
    if quick:
        base = base[::4] + base[-1:]
    out = []
    for i, c in enumerate(base):
        out.append(c)
        out += physical_copies(c, i)
    return out


def summarize(verdicts) -> dict:
    from collections import Counter

    vs = list(verdicts)
    miss = Counter(v.status for v in vs if v.verdict == "missed")
    return dict(
        tried=len(vs),
        right=sum(v.verdict == "right" for v in vs),
        wrong=sum(v.verdict == "wrong" for v in vs),
        missed=sum(v.verdict == "missed" for v in vs),
        missed_none=sum(v.verdict == "missed" and v.note == "no solution exists" for v in vs),
        guaranteed=sum(v.guaranteed_miss for v in vs),
        limited=sum(v.verdict == "time-limited" for v in vs),
        error=sum(v.verdict == "error" for v in vs),
        hang=sum(v.verdict == "error" and v.status.startswith("hang") for v in vs),
        not_run=sum(v.verdict == "not-run" for v in vs),
        miss_status=dict(miss),
    )

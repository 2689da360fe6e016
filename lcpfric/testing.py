"""Random friction problems for tests and studies, and a brute-force LCP reference.

:func:`random_friction_problem` builds a :class:`~lcpfric.ContactProblem` with the structure
of a condensed elastic contact (docs/formulation.md §2): a symmetric positive definite
flexibility ``B`` whose entries decay with the distance between nodes, a normal–tangential
coupling ``B_nt = B_tnᵀ`` (the Dundurs-type coupling of dissimilar materials), some nodes
with a large initial gap (they stay open), loads that press the others together and a
tangential load, and optionally rigid-body unknowns (eq. (35)–(36)) with an external force
that equilibrium can balance.

:func:`enumerate_lcp` solves a small LCP by trying every complementary basis: slow
(2ⁿ bases) but independent of every backend, so tests can use it as a reference.
"""

from __future__ import annotations

import contextlib
import itertools
import signal

import numpy as np

from .errors import InputError
from .lcp import LCP
from .problem import ContactProblem

__all__ = ["random_friction_problem", "complementary_bases", "enumerate_lcp", "time_limit"]


def _flexibility(k: int, rng: np.random.Generator, coupling: float):
    """Node positions ``x`` in [0, 1] and an SPD flexibility ``[[B_nn, B_nt], [B_tn, B_tt]]``.

    ``B_nn`` and ``B_tt`` are exponential kernels ``exp(−|x_i − x_j| / ℓ)`` (positive
    definite in 1D) scaled per node by a random factor; ``B_nt`` is ``coupling`` times an
    antisymmetric-in-distance kernel; a random ``L Lᵀ / (2k)`` and ``0.05 I`` are added so
    that every instance is different and definite.
    """
    x = np.sort(rng.uniform(0.0, 1.0, k))
    d = x[:, None] - x[None, :]
    ell = 0.15
    K = np.exp(-np.abs(d) / ell)
    C = coupling * np.sign(d) * np.exp(-np.abs(d) / ell)
    B = np.block([[K, C], [C.T, 0.8 * K]])
    n = B.shape[0]
    s = rng.uniform(0.7, 1.3, n)
    B = s[:, None] * B * s[None, :]
    L = rng.standard_normal((n, n))
    B = B + 0.1 * (L @ L.T) / n + 0.05 * np.eye(n)
    B = 0.5 * (B + B.T)
    lam = np.linalg.eigvalsh(B)[0]
    if lam < 0.05:  # the coupling can eat the kernel's definiteness: restore a margin
        B = B + (0.05 - lam) * np.eye(n)
    return x, B


def random_friction_problem(
    k: int,
    mu,
    m: int = 0,
    seed: int = 0,
    open_fraction: float = 0.2,
    coupling: float = 0.3,
) -> ContactProblem:
    """A random contact problem with k pairs, friction ``mu`` and m ∈ {0, 1, 2} rigid bodies.

    Parameters
    ----------
    k : int
        Number of contact pairs (≥ 1).
    mu : float or (k,) array
        Friction coefficient(s).
    m : int
        0: the bodies are held (loads enter as ``F_n, F_t``). 1: one body free to move
        normally (``A_n = 1``), pressed by a total force ``−HF``. 2: also free to slide
        (``A_t[:, 1] = 1``, with the normal part of a rotation about the centre), loaded
        tangentially by half of what friction can hold, so that equilibrium is attainable.
    seed : int
        Seed of the generator; the same arguments give the same problem.
    open_fraction : float
        Fraction of nodes given a large initial gap (they stay open).
    coupling : float
        Strength of the normal–tangential coupling ``B_nt``.
    """
    if k < 1:
        raise InputError(f"k: need at least one contact pair, got {k}")
    if m not in (0, 1, 2):
        raise InputError(f"m: random problems have 0, 1 or 2 rigid-body unknowns, got {m}")
    if not 0.0 <= open_fraction < 1.0:
        raise InputError(f"open_fraction: must be in [0, 1), got {open_fraction}")
    rng = np.random.default_rng(seed)
    x, B = _flexibility(k, rng, coupling)
    mu = np.broadcast_to(np.asarray(mu, dtype=float), (k,)).copy()
    is_open = rng.uniform(size=k) < open_fraction
    fields = dict(B_nn=B[:k, :k], B_nt=B[:k, k:], B_tn=B[k:, :k], B_tt=B[k:, k:], mu=mu,
                  name=f"random k={k} m={m} seed={seed}")
    if m == 0:
        # gaps closed by an imposed approach of 0.1 … 0.3; open nodes keep a gap of 10
        beta = np.where(is_open, 10.0, rng.uniform(0.0, 0.02, k))
        F_n = -rng.uniform(0.1, 0.3, k)
        F_t = 0.2 * rng.standard_normal(k)
        return ContactProblem(beta=beta, F_n=F_n, F_t=F_t, **fields)
    beta = np.where(is_open, 1e3, rng.uniform(0.0, 0.02, k))
    A_n = np.ones((k, 1))
    A_t = np.zeros((k, 1))
    total = k * 0.2  # the normal force the body is pressed with
    HF = [-total]
    if m == 2:
        A_n = np.hstack([A_n, (x - x.mean())[:, None]])  # a small rotation about the centre
        A_t = np.hstack([A_t, np.ones((k, 1))])
        HF = [-total, 0.5 * float(mu.min()) * total]
    F_t = 0.05 * rng.standard_normal(k)
    return ContactProblem(beta=beta, F_t=F_t, A_n=A_n, A_t=A_t, HF=HF, **fields)


def complementary_bases(lcp: LCP, *, cond: float = 1e12):
    """Each nonsingular complementary basis of a small LCP and its basic values:
    ``(basis, x)`` with ``C x = r`` (:meth:`LCP.basis_matrix`), for the 2ⁿ bases whose
    ``C`` has a condition number ≤ ``cond``. Feasibility is left to the caller."""
    for bits in itertools.product((False, True), repeat=lcp.n):
        basis = np.array(bits)
        C = lcp.basis_matrix(basis)
        if np.linalg.cond(C) <= cond:
            yield basis, np.linalg.solve(C, lcp.r)


def enumerate_lcp(lcp: LCP, *, tol: float = 1e-9) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every complementary basic solution ``(w, z)`` of a small LCP (n ≤ 14): the bases
    of :func:`complementary_bases` whose basic values are ``≥ −tol`` times their largest, each
    in the LCP's equilibrated units (:mod:`lcpfric.scaling`: the same in any units)."""
    if lcp.n > 14:
        raise InputError(f"lcp: enumeration is for n ≤ 14, got n = {lcp.n}")
    out = []
    for basis, x in complementary_bases(lcp):  # each basic value against its own scale
        unit = np.where(basis, lcp.units.dw, lcp.units.dz)
        lvl = max(float(np.max(np.abs(x) / unit)), 1e-300)
        if np.min(x / unit) >= -tol * lvl:
            out.append(lcp.point_from_basis(basis, np.maximum(x, 0.0)))
    return out


@contextlib.contextmanager
def time_limit(seconds: int):
    """Raise ``TimeoutError`` in the block after ``seconds`` (SIGALRM, Unix, main thread):
    a backend whose path does not finish is then recorded or failed, not waited for."""
    def stop(signum, frame):
        raise TimeoutError(f"no result in {seconds} s")

    old = signal.signal(signal.SIGALRM, stop)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)

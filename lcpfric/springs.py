"""Small spring models built directly as a :class:`~lcpfric.ContactProblem`.

Each contact node carries a normal and a tangential degree of freedom (``u_n`` positive away
from a rigid obstacle, ``u_t`` along it), tied to ground and to each other by linear springs
of stiffness ``K`` (``2k × 2k``, ordered ``[u_n…, u_t…]``). The contact force ``(P, S_T)``
and an external force ``f`` act on the nodes, so ``u = K⁻¹ (F_c + f)`` and, in the notation of
eq. (18) and docs/formulation.md §2, ``B = K⁻¹``, ``[F_n; F_t] = B f₀`` (the preload) and
``[dF_n; dF_t] = B Δf`` (the load pattern per unit λ). An inclined spring couples ``u_n`` and
``u_t`` and so gives ``B_nt ≠ 0``: the source of the critical friction coefficient
``μ_c = B_nn / |B_nt|`` of a single node (above it the slip branch ``S_T = ∓μP`` has a
negative normal flexibility ``B_nn ∓ μ B_nt``, and the rate problem can lose existence or
uniqueness).
"""

from __future__ import annotations

import numpy as np

from .errors import InputError
from .problem import ContactProblem

__all__ = ["from_stiffness", "one_node", "two_nodes", "three_nodes", "chain", "block", "inclined"]


def inclined(k: int, node: int, stiffness: float, angle: float) -> np.ndarray:
    """Stiffness of one spring at ``node`` inclined by ``angle`` (radians) from the normal."""
    a = np.zeros((2, k))  # (normal, tangential) × nodes, the order of B
    a[:, node] = np.cos(angle), np.sin(angle)
    return stiffness * np.outer(a.ravel(), a.ravel())


def from_stiffness(K, *, mu, beta, f0=None, df=None, name: str = "", **meta) -> ContactProblem:
    """A :class:`~lcpfric.ContactProblem` from a nodal stiffness ``K`` (see module docstring).

    Parameters
    ----------
    K : (2k, 2k) array, symmetric positive definite
    mu, beta : friction coefficients and initial gaps (k)
    f0, df : (2k,) arrays, optional
        The preload and the load pattern as nodal forces ``[f_n…, f_t…]`` (``f_n < 0``
        presses a node onto the obstacle).
    """
    K = np.asarray(K, dtype=float)
    if K.ndim != 2 or K.shape[0] != K.shape[1] or K.shape[0] % 2:
        raise InputError(f"K: expected a square matrix of even size, got shape {K.shape}")
    if not np.allclose(K, K.T) or np.linalg.eigvalsh(K).min() <= 0:
        raise InputError("K: the spring stiffness must be symmetric positive definite")
    k = K.shape[0] // 2
    B = np.linalg.inv(K)
    B = 0.5 * (B + B.T)
    F0 = B @ (np.zeros(K.shape[0]) if f0 is None else np.asarray(f0, float))
    dF = B @ (np.zeros(K.shape[0]) if df is None else np.asarray(df, float))
    return ContactProblem(
        B_nn=B[:k, :k], B_nt=B[:k, k:], B_tn=B[k:, :k], B_tt=B[k:, k:], mu=mu, beta=beta,
        F_n=F0[:k], F_t=F0[k:], dF_n=dF[:k], dF_t=dF[k:], name=name, meta=dict(meta),
    )


def one_node(*, mu: float = 0.3, k_n: float = 1.0, k_t: float = 1.0, k_s: float = 0.0,
             angle: float = np.pi / 4, press: float = 1.0, pull=(0.0, 1.0),
             gap: float = 0.0) -> ContactProblem:
    """One node on a normal spring ``k_n``, a tangential spring ``k_t`` and an inclined
    spring ``k_s`` at ``angle``; pressed by ``press``, loaded by ``pull = (Δf_n, Δf_t)``."""
    K = np.diag([k_n, k_t]) + inclined(1, 0, k_s, angle)
    return from_stiffness(K, mu=mu, beta=[gap], f0=[-press, 0.0], df=list(pull),
                          name="one_node", k_s=k_s, angle=angle)


def two_nodes(*, mu: float = 0.3, k_c: float = 1.0, press=(1.0, 0.6),
              pull=(1.0, 0.3), push=(0.0, 0.0), gaps=(0.0, 0.0), k_s: float = 0.0,
              angle: float = np.pi / 4) -> ContactProblem:
    """Two nodes on unit ground springs, tied tangentially and normally by a spring ``k_c``;
    node 0 pulled tangentially by ``pull[0]``, node 1 by ``pull[1]``, pressed by ``press``
    and further by ``λ push``; an inclined spring ``k_s`` at node 0 couples its
    ``u_n, u_t``."""
    k = 2
    K = np.eye(4)  # u_n of both nodes, then u_t
    for a, b in ((0, 1), (2, 3)):
        K[np.ix_([a, b], [a, b])] += k_c * np.array([[1.0, -1.0], [-1.0, 1.0]])
    K += inclined(k, 0, k_s, angle)
    f0 = np.array([-press[0], -press[1], 0.0, 0.0])
    df = np.array([-push[0], -push[1], pull[0], pull[1]])
    return from_stiffness(K, mu=mu, beta=list(gaps), f0=f0, df=df, name="two_nodes")


def three_nodes(*, mu: float = 0.4, k_c: float = 2.0, press=(1.0, 1.5, 0.2),
                pull=(1.0, 0.2, -0.4), lift=(0.3, 0.0, -0.8),
                gaps=(0.0, 0.0, 0.1)) -> ContactProblem:
    """Three nodes in a row on ground springs of stiffness 1, neighbours tied by ``k_c``;
    node 2 starts with a gap and is pushed down (``lift < 0``) as λ grows, so that the history sees
    closing, opening and slip events of both signs."""
    k = 3
    K = np.diag([1.0, 1.2, 0.9, 1.0, 0.8, 1.1])  # u_n of the nodes, then u_t
    for off in (0, k):
        for a in range(k - 1):
            i, j = off + a, off + a + 1
            K[np.ix_([i, j], [i, j])] += k_c * np.array([[1.0, -1.0], [-1.0, 1.0]])
    K += inclined(k, 1, 0.5, 0.3)
    f0 = np.concatenate([-np.asarray(press, float), np.zeros(k)])
    df = np.concatenate([np.asarray(lift, float), np.asarray(pull, float)])
    return from_stiffness(K, mu=mu, beta=list(gaps), f0=f0, df=df, name="three_nodes")


def chain(k: int = 20, *, seed: int = 0, mu: float = 0.3, press: float = 1.0,
          coupling: float = 0.3, lift: float = 0.1, gaps: float = 0.2) -> ContactProblem:
    """A random chain of ``k`` nodes (stiffnesses and inclinations drawn from ``seed``):
    ground springs in ``[0.5, 1.5]``, neighbour springs ``[1, 3]`` tangentially and
    normally, an inclined spring of stiffness ``coupling`` at every node; a few nodes start
    with a small gap; pressed by about ``press`` per node and pulled tangentially with a
    node-dependent pattern and a normal part in ``[−lift, lift]``, so slip spreads node by
    node (and nodes open and close when ``lift`` is large)."""
    if k < 1:
        raise InputError(f"k: need at least one node, got {k}")
    rng = np.random.default_rng(seed)
    K = np.diag(rng.uniform(0.5, 1.5, (2, k)).ravel())  # u_n of the nodes, then u_t
    for off in (0, k):
        for a in range(k - 1):
            i, j = off + a, off + a + 1
            K[np.ix_([i, j], [i, j])] += rng.uniform(1.0, 3.0) * np.array([[1, -1], [-1, 1]])
    for i in range(k):
        K += inclined(k, i, coupling, rng.uniform(-0.6, 0.6))
    beta = np.where(rng.random(k) < gaps, rng.uniform(0.0, 0.3, k), 0.0)
    f0 = np.concatenate([-press * rng.uniform(0.5, 1.5, k), np.zeros(k)])
    df = np.concatenate([lift * rng.uniform(-1.0, 1.0, k), rng.uniform(0.2, 1.0, k)])
    return from_stiffness(K, mu=mu, beta=beta, f0=f0, df=df, name=f"chain{k}_s{seed}")


def block(k: int = 3, *, mu: float = 0.4, N: float = 3.0, Q: float = 0.9,
          k_c: float = 2.0) -> ContactProblem:
    """A rigid frame on ``k`` elastic feet, free to translate (``m = 2`` rigid-body
    unknowns: ``q = (q_n, q_t)``, ``q_n`` towards the floor), pressed by ``N`` and pushed
    tangentially by ``λ Q`` (keep ``|λ Q| < μ N``: beyond it the block slides away).

    The feet are springs from the frame (normally stiffer in the middle, tangentially
    uniform, tied by ``k_c``), so slip
    starts at the ends, as in the Cattaneo–Mindlin problem. Rigid-body maps and loads
    (docs/formulation.md §2): ``D_n = … − q_n`` so ``A_n = [1, 0]``; ``D_T = … + q_t`` so
    ``A_t = [0, −1]``; equilibrium ``AᵀF_c + HᵀF = 0`` gives ``HF = (−N, 0)`` and
    ``dHF = (0, −Q)`` (``ΣP = N``, ``ΣS_T = −λQ``).
    """
    if k < 2:
        raise InputError(f"k: a block needs at least two feet, got {k}")
    x = np.linspace(-1.0, 1.0, k)
    feet = 1.0 + 1.5 * (1.0 - x**2) + 0.3 * x  # asymmetric: one event at a time
    K = np.diag(np.concatenate([feet, np.full(k, 1.2)]))
    for off in (0, k):
        for a in range(k - 1):
            i, j = off + a, off + a + 1
            K[np.ix_([i, j], [i, j])] += k_c * np.array([[1.0, -1.0], [-1.0, 1.0]])
    B = np.linalg.inv(K)
    B = 0.5 * (B + B.T)
    return ContactProblem(
        B_nn=B[:k, :k], B_nt=B[:k, k:], B_tn=B[k:, :k], B_tt=B[k:, k:], mu=mu,
        beta=np.zeros(k), A_n=np.column_stack([np.ones(k), np.zeros(k)]),
        A_t=np.column_stack([np.zeros(k), -np.ones(k)]), HF=[-N, 0.0], dHF=[0.0, -Q],
        name=f"block{k}",
    )

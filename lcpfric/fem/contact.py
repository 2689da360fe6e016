"""Node-to-node contact pairing and the assembled :class:`~lcpfric.ContactProblem`.

Conventions (derived here; the paper's OCR'd eq. (25), (28), (35)–(36) are not consistent
in sign, so this is what the code follows). A contact pair joins node ``a`` of the
*contactor* (body 1) with node ``b`` of the *target* (body 2). At ``b``, ``n`` is the unit
normal of the target surface pointing **into** the target (from body 1 toward body 2; the
length-weighted mean of the adjacent facet normals) and ``t = (−n_y, n_x)`` (axisymmetric:
``(−n_z, n_r)``). The contact force on body 1 is ``−P n + S_T t`` and on body 2
``+P n − S_T t`` (``P ≥ 0`` compresses). With ``Λ = (P, S_T)`` that is ``F_c^k = J^k Λ``,
``J¹ = [−n, t]`` and ``J² = [n, −t]`` on the nodes' two components.

The relative displacements are the ones work-conjugate to ``Λ``:

    D_n = β + n·(u_b − u_a)          (the gap; β = n·(x_b − x_a) at the start)
    D_T = t·(u_a − u_b)              (body 1 relative to body 2)

so that ``(D_n − β, D_T) = Σ_k J^kᵀ u^k``. Friction on body 1 opposes its slip: ``D_T > 0 ⇒
S_T = −μP``, as :class:`~lcpfric.ContactProblem` requires. Each body's contact displacement
is ``u^k = B^k F_c^k + T^k F_ext + α^k q^k`` (eq. (18), (22); ``q^k`` its rigid motion), so

    D = β + B Λ + F − A q,   B = Σ_k J^kᵀ B^k J^k,   F = Σ_k J^kᵀ T^k F_ext,
    A = −[J^kᵀ α^k]  (one column block per body with rigid unknowns).

``B`` is symmetric positive semi-definite and ``B_tn = B_ntᵀ``. The equilibrium of body ``k``
with its carrier along its rigid modes (eq. (19)) is ``α^kᵀ (J^k Λ + F_ext) + g^k = 0``
(``g^k``: forces applied to the carrier), that is ``A_kᵀ Λ + HF_k = 0`` with

    HF_k = −(α^kᵀ F_ext + g^k),

the form of eq. (35)–(36) used by the LCP. Hence ``q`` is the rigid displacement itself and
``HF`` is *minus* the generalized external force on each rigid unknown.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from skfem import Functional, LinearForm, asm
from skfem.helpers import dot

from ..errors import InputError, ModelError
from .body import Body

__all__ = ["ContactPair", "PairGeometry", "pair_nodes"]


@dataclass(frozen=True)
class ContactPair:
    """A potential contact region: the contactor boundary of body 1 against the target
    boundary of body 2, with friction ``mu``. ``tol`` bounds the tangential offset of
    matched nodes (default: 1e-3 of the shortest target facet)."""

    contactor: str
    contactor_boundary: str
    target: str
    target_boundary: str
    mu: float = 0.0
    tol: float | None = None
    name: str = ""


@dataclass(frozen=True)
class PairGeometry:
    """The matched nodes of one region: contactor nodes ``a``, target nodes ``b``, normal
    ``n`` and tangent ``t`` per pair, initial gap ``beta``, contactor positions ``x`` and the
    tributary ``measure`` of each contactor node, ``∫ φ dΓ`` over the contact face (the
    law's ``ring`` form: half the adjacent facets' length; axisymmetric ``∫ 2πr φ ds``), and
    ``mass``, the contact face's mass matrix ``∫ φ_i φ_j dΓ`` on the contactor nodes (sparse,
    in the order of ``a``; its row sums are ``measure``)."""

    pair: ContactPair
    a: np.ndarray
    b: np.ndarray
    n: np.ndarray
    t: np.ndarray
    beta: np.ndarray
    x: np.ndarray
    measure: np.ndarray
    mass: object


@LinearForm
def _normal(v, w):
    """``∫ n·φ dΓ``: at a node, the length-weighted sum of its facets' outward normals."""
    return dot(w.n, v)


_length = Functional(lambda w: 1.0 + 0.0 * w.x[0])  # per facet, with ``elemental``


def _outward(body: Body, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The nodes of boundary ``name``, their unit outward normals ``(n, 2)`` (the
    length-weighted mean of the adjacent facets' normals) and the facet lengths."""
    nodes, fb = body.boundary_nodes(name), body.facet_basis(name)
    n = asm(_normal, fb)[body.dofs[nodes]]
    return nodes, n / np.linalg.norm(n, axis=1)[:, None], _length.elemental(fb)


def pair_nodes(body1: Body, body2: Body, pair: ContactPair) -> PairGeometry:
    """Match every contactor node to the target node with the smallest tangential offset.

    Raises
    ------
    ModelError
        Naming the contactor nodes with no target node within ``tol``, or target nodes
        claimed twice.
    """
    if pair.mu < 0:
        raise InputError(f"ContactPair.mu: must be ≥ 0, got {pair.mu}")
    a_nodes = body1.boundary_nodes(pair.contactor_boundary)
    b_nodes, out, L = _outward(body2, pair.target_boundary)
    n_b = -out.T  # into the target
    t_b = np.vstack([-n_b[1], n_b[0]])
    xa, xb = body1.mesh.p[:, a_nodes], body2.mesh.p[:, b_nodes]
    d = xa[:, :, None] - xb[:, None, :]  # (2, na, nb)
    off = np.abs(np.einsum("ijk,ik->jk", d, t_b))
    j = off.argmin(axis=1)
    tol = pair.tol if pair.tol is not None else 1e-3 * L.min()
    bad = np.flatnonzero(off[np.arange(a_nodes.size), j] > tol)
    where = f"{pair.contactor}.{pair.contactor_boundary} → {pair.target}.{pair.target_boundary}"
    if bad.size:
        raise ModelError(
            f"contact {where}: contactor nodes {a_nodes[bad][:20].tolist()} at "
            f"{np.round(xa[:, bad[:5]].T, 6).tolist()} have no target node within tol = "
            f"{tol:g} (tangential offset); node-to-node pairing needs matching meshes")
    u, cnt = np.unique(j, return_counts=True)
    if np.any(cnt > 1):
        raise ModelError(f"contact {where}: target nodes {b_nodes[u[cnt > 1]].tolist()} "
                         "are matched to several contactor nodes")
    n, t = n_b[:, j].T, t_b[:, j].T
    beta = np.einsum("ij,ij->i", n, (xb[:, j] - xa).T)
    measure = body1.boundary_integral(body1.law.ring(), pair.contactor_boundary)[a_nodes, 0]
    d = body1.dofs[a_nodes, 0]
    mass = asm(body1.law.ring_mass(), body1.facet_basis(pair.contactor_boundary)).tocsr()
    return PairGeometry(pair=pair, a=a_nodes, b=b_nodes[j], n=n, t=t, beta=beta, x=xa.T,
                        measure=measure, mass=mass[d][:, d].tocsc())

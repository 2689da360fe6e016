"""Static condensation of a body onto its potential contact nodes, eq. (16)–(18).

With the constrained components removed (supports and, for a body with rigid-body unknowns,
the statically determinate restraint of :meth:`Body.restraint`), the remaining dofs split
into the contact dofs ``c`` (both components of every potential contact node that are not
constrained) and the internal dofs ``i``. Then (eq. (16)–(18))

    K̂ = K_cc − K_ci K_ii⁻¹ K_ic,      B = K̂⁻¹,
    u_c = B F_c + T F_ext,            T F_ext = B (F_ext,c − K_ci K_ii⁻¹ F_ext,i),

``u_c`` being the displacement relative to the carrier (the total is ``u_c + α_c q``, eq.
(22)). Loads on constrained components go to the carrier; they enter only through the
generalized forces ``αᵀ F_ext`` (eq. (19)).

How ``K̂`` is computed: one sparse LU factorization (SuperLU, ``scipy.sparse.linalg.splu``)
of the free stiffness ordered with the internal dofs first (in a minimum-degree order of the
internal nodes' graph) and the contact dofs last, with diagonal pivoting (the matrix is
symmetric positive definite). Gaussian elimination of the internal dofs then leaves
exactly the Schur complement in the trailing block, ``K̂ = L_cc U_cc``. This avoids the
``2 n_c`` triangular solves of ``K_ii⁻¹ K_ic`` (slow in SuperLU's unblocked solve). ``B``
comes from the trailing block by a triangular inverse and a triangular product
(:func:`_flexibility`). The same factor gives ``T F_ext`` and the whole displacement field
by one solve each.
A constrained contact component has zero flexibility: its rows and columns of ``B`` are 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import lapack

from ..errors import ModelError
from .body import Body

__all__ = ["Condensed", "condense"]


@dataclass(frozen=True, eq=False)
class Condensed:
    """One body condensed on its contact nodes (eq. (17)–(18)).

    Attributes
    ----------
    body : Body
    nodes : (nc,) contact node indices (sorted)
    B : flexibility ``K̂⁻¹`` on the contact dofs: the components ``[u_x, u_y]`` of each
        node in turn (rows :attr:`local`)
    K_hat : the condensed stiffness on the free contact dofs
    alpha_c : (rows of ``B``, m) rigid field at the contact dofs; ``alpha`` : (ndof, m)
    constrained : dofs attached to the carrier
    """

    body: Body
    nodes: np.ndarray
    B: np.ndarray
    alpha: np.ndarray
    alpha_c: np.ndarray
    constrained: np.ndarray
    _order: np.ndarray  # free dofs, internal first, contact (free components) last
    _cmask: np.ndarray  # which of the contact components (rows of B) are free
    _lu: object

    @cached_property
    def K_hat(self) -> np.ndarray:
        """The condensed stiffness on the free contact dofs (the trailing block of the
        factorization, ``L_cc U_cc``)."""
        n, nc = self._order.size, int(np.count_nonzero(self._cmask))
        if not nc:
            return np.zeros((0, 0))
        L, U = self._lu.L[n - nc:, n - nc:], self._lu.U[n - nc:, n - nc:]
        K = (L @ U).toarray()
        return 0.5 * (K + K.T)

    @cached_property
    def local(self) -> np.ndarray:
        """``(nc, 2)``: the rows of ``B`` (and of ``alpha_c``) of each contact node's
        components."""
        return np.arange(self.B.shape[0]).reshape(self.nodes.size, -1)

    def rows(self, nodes) -> np.ndarray:
        """``(len(nodes), 2)``: :attr:`local` of the contact nodes ``nodes``."""
        return self.local[np.searchsorted(self.nodes, np.asarray(nodes, int))]

    def _solve(self, f: np.ndarray, f_contact: np.ndarray | None = None) -> np.ndarray:
        b = np.array(f[self._order], dtype=float)
        if f_contact is not None and self._cmask.any():
            b[b.size - np.count_nonzero(self._cmask):] += f_contact[self._cmask]
        return self._lu.solve(b) if b.size else b

    def response(self, f: np.ndarray) -> np.ndarray:
        """``T F_ext`` (eq. (18)): contact-node displacements (rows of ``B``) due to load
        ``f`` alone."""
        out = np.zeros(self._cmask.size)
        nc = np.count_nonzero(self._cmask)
        if nc:
            out[self._cmask] = self._solve(f)[-nc:]
        return out

    def generalized(self, f: np.ndarray, g: np.ndarray | None = None) -> np.ndarray:
        """``αᵀ F_ext + g``: the external work per unit rigid motion (eq. (19))."""
        out = self.alpha.T @ f
        return out if g is None else out + g

    def displacement(self, f: np.ndarray, f_contact: np.ndarray, q: np.ndarray) -> np.ndarray:
        """The whole displacement field under load ``f``, contact forces ``f_contact`` (rows
        of ``B``, on this body) and rigid motion ``q``: ``u_def + α q``."""
        u = np.zeros(self.body.ndof)
        u[self._order] = self._solve(f, f_contact)
        return u + self.alpha @ np.asarray(q, float)


def _node_order(body: Body, dofs: np.ndarray) -> np.ndarray:
    """``dofs`` reordered node by node in a minimum-degree order of their nodes' graph."""
    if dofs.size == 0:
        return dofs
    nd = body.dofs  # (nnodes, components)
    node_of = np.empty(body.ndof, int)
    comp_of = np.empty(body.ndof, int)
    node_of[nd] = np.arange(nd.shape[0])[:, None]
    comp_of[nd] = np.arange(nd.shape[1])
    nodes = np.unique(node_of[dofs])
    G = abs(body.K[nd[nodes, 0]][:, nd[nodes, 0]]).tocsr()
    G.data[:] = -1.0
    G.setdiag(0.0)
    G.eliminate_zeros()
    G = (G + sp.diags(1.0 - np.asarray(G.sum(axis=1)).ravel())).tocsc()  # SPD, same graph
    perm = spla.splu(G, permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True)).perm_c
    rank = np.empty(nd.shape[0], int)
    rank[nodes] = perm
    return dofs[np.lexsort((comp_of[dofs], rank[node_of[dofs]]))]


def _flexibility(lu, n: int, nc: int, name: str) -> np.ndarray:
    """``K̂⁻¹`` from the trailing block of the factorization ``K = L U`` (internal dofs
    first, no pivoting): ``K̂ = L_cc U_cc = L_cc D L_ccᵀ`` (the matrix is symmetric, so
    ``U = D Lᵀ``), hence ``K̂⁻¹ = Yᵀ Y`` with ``Y = D^(−1/2) L_cc⁻¹``: one triangular inverse
    (LAPACK ``dtrtri``) and one triangular product (``dlauum``), a third of the flops of
    forming ``K̂`` and inverting it by Cholesky."""
    L = lu.L[n - nc:, n - nc:].toarray()
    d = lu.U.diagonal()[n - nc:]
    if not np.all(d > 1e-12 * np.abs(d).max()):  # a zero pivot: K̂ is singular
        raise ModelError(f"body {name!r}: condensed stiffness is singular (a mechanism "
                         "through the contact nodes?)")
    X, info = lapack.dtrtri(L, lower=1, unitdiag=1, overwrite_c=1)
    if info:
        raise ModelError(f"body {name!r}: condensed stiffness is singular")
    X /= np.sqrt(d)[:, None]
    Bl, info = lapack.dlauum(X, lower=1, overwrite_c=1)  # lower triangle of Yᵀ Y
    Bl = np.tril(Bl)
    return Bl + np.tril(Bl, -1).T


def condense(body: Body, nodes) -> Condensed:
    """Condense ``body`` onto the contact ``nodes`` (one sparse LU factorization)."""
    nodes = np.unique(np.asarray(nodes, int))
    D, alpha = body.restraint(avoid=nodes)
    free = np.ones(body.ndof, bool)
    free[D] = False
    cd = body.node_dofs(nodes).ravel() if nodes.size else np.zeros(0, int)
    cmask = free[cd]
    c = cd[cmask]
    inner = free.copy()
    inner[cd] = False
    order = np.concatenate([_node_order(body, np.flatnonzero(inner)), c])
    K = body.K[order][:, order].tocsc()
    n, nc = order.size, c.size
    try:
        lu = spla.splu(K, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                       options=dict(SymmetricMode=True)) if n else None
    except RuntimeError as exc:
        raise ModelError(f"body {body.name!r}: singular stiffness ({exc}); a mechanism or a "
                         "body free to move?") from None
    if lu is not None and not np.array_equal(lu.perm_r, np.arange(n)):
        raise ModelError(f"body {body.name!r}: stiffness not positive definite (pivoting)")
    B_free = _flexibility(lu, n, nc, body.name) if nc else np.zeros((0, 0))
    B = np.zeros((cd.size, cd.size))
    B[np.ix_(cmask, cmask)] = B_free
    return Condensed(body=body, nodes=nodes, B=B, alpha=alpha,
                     alpha_c=alpha[cd], constrained=D, _order=order, _cmask=cmask, _lu=lu)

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

How ``K̂`` is computed: one sparse factorization of the free stiffness ordered with the
internal dofs first (in a minimum-degree order of the internal nodes' graph) and the contact
dofs last. Eliminating the internal dofs leaves exactly the Schur complement in the trailing
block, ``K̂ = L_cc L_ccᵀ``, which avoids the ``2 n_c`` triangular solves of ``K_ii⁻¹ K_ic``.
The factorization is CHOLMOD's supernodal Cholesky (through cvxopt, installed with the
``fast`` extra) when it can be imported: it factors the dense trailing block with BLAS-3,
and the condensation as a whole takes 2.3× less time than with SuperLU on Example 1's mesh
``refine=10`` (``studies/bench_condense.py``). Otherwise it is SuperLU
(``scipy.sparse.linalg.splu``) with diagonal pivoting, ``K = L D Lᵀ``. Either way ``B`` comes
from the trailing block by a triangular inverse and a triangular product
(:func:`_flexibility`), and the same factor gives ``T F_ext`` and the whole displacement field
by one solve each.
A constrained contact component has zero flexibility: its rows and columns of ``B`` are 0.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import lapack

from ..errors import InputError, ModelError
from ..optional import require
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
    alpha: np.ndarray
    alpha_c: np.ndarray
    constrained: np.ndarray
    _order: np.ndarray  # free dofs, internal first, contact (free components) last
    _cmask: np.ndarray  # which of the contact components (rows of B) are free
    _lu: object

    @cached_property
    def B(self) -> np.ndarray:
        """The flexibility ``K̂⁻¹`` on the contact dofs (rows :attr:`local`; zero rows and
        columns for the constrained components). Formed when first asked for, after the
        load responses of a build (which the factorization serves first)."""
        m, nc = self._cmask.size, int(np.count_nonzero(self._cmask))
        if nc == m:
            return _flexibility(self._lu.trailing(nc), self.body.name) if m else np.zeros((0, 0))
        B = np.zeros((m, m))
        if nc:
            B[np.ix_(self._cmask, self._cmask)] = _flexibility(self._lu.trailing(nc),
                                                                self.body.name)
        return B

    @cached_property
    def K_hat(self) -> np.ndarray:
        """The condensed stiffness on the free contact dofs (the trailing block of the
        factorization, ``L_cc L_ccᵀ``)."""
        nc = int(np.count_nonzero(self._cmask))
        if not nc:
            return np.zeros((0, 0))
        L = self._lu.trailing(nc)
        return L @ L.T

    @cached_property
    def local(self) -> np.ndarray:
        """``(nc, 2)``: the rows of ``B`` (and of ``alpha_c``) of each contact node's
        components."""
        return np.arange(self._cmask.size).reshape(self.nodes.size, -1)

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
    # SuperLU's minimum-degree order (it factors G too; diagonal pivots, which an SPD G
    # allows, save the pivot search: 0.069 s instead of 0.084 on the layer at refine 20)
    perm = spla.splu(G, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                     options=dict(SymmetricMode=True)).perm_c
    rank = np.empty(nd.shape[0], int)
    rank[nodes] = perm
    return dofs[np.lexsort((comp_of[dofs], rank[node_of[dofs]]))]


class _SuperLU:
    """``K = L D Lᵀ`` by SuperLU in the given order (diagonal pivots: ``K`` is SPD)."""

    def __init__(self, K: sp.csc_matrix, name: str):
        try:
            self._lu = spla.splu(K, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                                 options=dict(SymmetricMode=True))
        except RuntimeError as exc:
            raise ModelError(f"body {name!r}: singular stiffness ({exc}); a mechanism or a "
                             "body free to move?") from None
        if (not np.array_equal(self._lu.perm_r, np.arange(K.shape[0]))
                or not np.all(self._lu.U.diagonal() > 0)):
            raise ModelError(f"body {name!r}: stiffness not positive definite (a mechanism "
                             "or a body free to move?)")

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self._lu.solve(b)

    def pivots(self, nc: int) -> np.ndarray:
        """The diagonal of :meth:`trailing`."""
        return np.sqrt(np.maximum(self._lu.U.diagonal()[self._lu.shape[0] - nc:], 0.0))

    def trailing(self, nc: int) -> np.ndarray:
        """The Cholesky factor of the trailing ``nc × nc`` Schur complement (dense, lower):
        ``L_cc D_c^(1/2)``."""
        n = self._lu.shape[0]
        return self._lu.L[n - nc:, n - nc:].toarray() * self.pivots(nc)


_CHOLMOD_LOCK = threading.Lock()


class _Cholmod:
    """``K = L Lᵀ`` by CHOLMOD's supernodal Cholesky (cvxopt), in the given order: one
    ordering method (the given one) and no postordering, so the last ``nc`` columns of ``L``
    are the Schur complement's factor. Reading ``L`` out (``getfactor``) consumes the
    factorization, so a solve asked for after that factors once more."""

    def __init__(self, K: sp.csc_matrix, name: str, cvxopt, cholmod):
        n = K.shape[0]
        lower = sp.tril(K, format="csc")
        self._A = cvxopt.spmatrix(lower.data, lower.indices,
                                  np.repeat(np.arange(n), np.diff(lower.indptr)), (n, n))
        self._n, self._name, self._cvxopt, self._cholmod = n, name, cvxopt, cholmod
        self._own = threading.Lock()  # getfactor consumes _F: one user of it at a time
        self._F = self._factorize()  # solves, until trailing() reads it out
        self._G = None  # solves after that

    def _factorize(self):
        # CHOLMOD's options are one dict for the whole process: set for this call only, under
        # the lock (another thread's factorization must not run with them changed under it)
        cholmod = self._cholmod
        with _CHOLMOD_LOCK:
            saved = dict(cholmod.options)
            cholmod.options.clear()
            cholmod.options.update(supernodal=2, postorder=False, nmethods=1)
            try:
                F = cholmod.symbolic(self._A, p=self._cvxopt.matrix(np.arange(self._n)))
                cholmod.numeric(self._A, F)
            except ArithmeticError:
                raise ModelError(f"body {self._name!r}: stiffness not positive definite (a "
                                 "mechanism or a body free to move?)") from None
            finally:
                cholmod.options.clear()
                cholmod.options.update(saved)
        return F

    def solve(self, b: np.ndarray) -> np.ndarray:
        with self._own:
            if self._F is None and self._G is None:
                self._G = self._factorize()
            x = self._cvxopt.matrix(np.asarray(b, float))
            self._cholmod.solve(self._G if self._F is None else self._F, x)
        return np.array(x).ravel()

    def pivots(self, nc: int) -> np.ndarray:
        """The diagonal of :meth:`trailing` (the factorization's last ``nc`` pivots)."""
        with self._own:
            if self._F is None:
                self._F = self._factorize()
            return np.asarray(self._cholmod.diag(self._F)).ravel()[self._n - nc:]

    def trailing(self, nc: int) -> np.ndarray:
        with self._own:
            if self._F is None:
                self._F = self._factorize()
            L = self._cholmod.getfactor(self._F)
            self._F = None
        m = self._n - nc  # the trailing block, dense (column-major, as LAPACK takes it)
        return np.array(self._cvxopt.matrix(L[m:, m:]))


def _factor(K: sp.csc_matrix, name: str, factorization: str):
    """The Cholesky factorization of the ordered free stiffness: ``"cholmod"``,
    ``"superlu"``, or ``"auto"`` (CHOLMOD when cvxopt is installed, SuperLU otherwise)."""
    if factorization == "superlu":
        return _SuperLU(K, name)
    if factorization == "auto":
        try:
            import cvxopt
            from cvxopt import cholmod
        except ImportError:
            return _SuperLU(K, name)
    else:
        cvxopt = require("cvxopt", "fast", "the CHOLMOD factorization")
        cholmod = require("cvxopt.cholmod", "fast", "the CHOLMOD factorization")
    return _Cholmod(K, name, cvxopt, cholmod)


def _check_pivots(d: np.ndarray, name: str) -> None:
    """``d``: the diagonal of the trailing block's Cholesky factor. A pivot negligible
    against the largest (1e-6, the square root of 1e-12 on ``K̂``'s own pivots) makes ``K̂``
    singular to working accuracy."""
    if not np.all(d > 1e-6 * np.abs(d).max()):
        raise ModelError(f"body {name!r}: condensed stiffness is singular (a mechanism "
                         "through the contact nodes?)")


def _flexibility(L: np.ndarray, name: str) -> np.ndarray:
    """``K̂⁻¹`` from the Cholesky factor ``L`` of the trailing block, ``K̂ = L Lᵀ``:
    ``K̂⁻¹ = L⁻ᵀ L⁻¹``, one triangular inverse (LAPACK ``dtrtri``) and one triangular
    product (``dlauum``), a third of the flops of forming ``K̂`` and inverting it by
    Cholesky."""
    _check_pivots(np.diagonal(L), name)
    X, info = lapack.dtrtri(L, lower=1, overwrite_c=1)
    if info:
        raise ModelError(f"body {name!r}: condensed stiffness is singular")
    Bl, info = lapack.dlauum(X, lower=1, overwrite_c=1)  # lower triangle of L⁻ᵀ L⁻¹
    Bl = np.tril(Bl)
    return Bl + np.tril(Bl, -1).T


def condense(body: Body, nodes, *, factorization: str = "auto") -> Condensed:
    """Condense ``body`` onto the contact ``nodes`` (one sparse Cholesky factorization:
    ``factorization`` is ``"auto"``, ``"cholmod"`` or ``"superlu"``, module docstring)."""
    if factorization not in ("auto", "cholmod", "superlu"):
        raise InputError(f"factorization: {factorization!r} is not 'auto', 'cholmod' or "
                         "'superlu'")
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
    lu = _factor(K, body.name, factorization) if n else None
    if nc:
        _check_pivots(lu.pivots(nc), body.name)
    return Condensed(body=body, nodes=nodes, alpha=alpha,
                     alpha_c=alpha[cd], constrained=D, _order=order, _cmask=cmask, _lu=lu)

"""The units of an LCP: row and column scales of ``M`` that do not depend on them.

An LCP keeps its solutions under positive diagonal scalings: with ``M' = R M C`` and
``r' = R r`` (``R``, ``C`` positive diagonal), ``w' = C⁻¹ w`` and ``z' = R z`` solve it
exactly when ``w``, ``z`` solve the original. A change of units (force or length in eq. (43),
any row or column factor of a plain LCP) is such a scaling, so every tolerance that judges
an answer, and every tolerance of a pivoting method, must be expressed in scales that change
with it. This module computes them.

Method. :func:`equilibrate` returns ``d_z`` (row scales, in the units of ``z``) and ``d_w``
(column scales, in the units of ``w``) with ``M̃ = diag(d_z)⁻¹ M diag(d_w)`` of entries near
1, in two continuous steps:

1. **Curtis–Reid scaling** (Curtis & Reid, "On the automatic scaling of matrices for
   Gaussian elimination", J. Inst. Maths Applics 10, 1972): the least-squares fit of
   ``log₂|M_ij| ≈ ρ_i − γ_j`` over the non-zero entries, solved by preconditioned conjugate
   gradients on its normal equations. The fit of ``R M C`` is the fit of ``M`` shifted by
   ``log₂ R`` and ``−log₂ C``, so the scales are *covariant*: ``d_z(R M C) = R d_z(M)`` and
   ``d_w(R M C) = C⁻¹ d_w(M)``, up to the solver's tolerance (1e-12 relative) and one
   free constant per connected component of the non-zero pattern (the gauge: multiplying a
   component's ``d_z`` and ``d_w`` by one factor leaves ``M̃`` unchanged).
2. **One max-norm pass**: each row of the result divided by its largest entry, then each
   column, so that the largest entry of every row and column of ``M̃`` is 1 (what the
   pivot tolerances of the Lemke backend assume). A continuous function of a covariant
   matrix is covariant.

The scales are not rounded to powers of 2 (that would make them jump with the units); the
scaled matrix carries one rounding per entry.

:func:`rhs_level` measures the data in these units, ``max |r_i| / d_z,i`` over the rows of
a component, and :func:`solution_level` a solution, ``max |w_j| / d_w,j`` over its columns;
either fixes the gauge, so that ``σ d_z`` and ``σ d_w`` are scales of ``z`` and ``w`` *of this
problem*, the same for every choice of units and whatever gauge the fit took
(:mod:`lcpfric.certificate` says which ``σ`` it takes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

__all__ = ["Equilibration", "equilibrate", "Components", "pattern_components", "max_normalized",
           "rhs_level", "solution_level", "component_max", "lcp_components"]

_CG_RTOL = 1e-12  # relative residual of the Curtis–Reid normal equations
_CG_MAXITER = 200  # measured: 4–10 iterations on dense-pattern friction LCPs, n = 6 … 1204


@dataclass(frozen=True, eq=False)
class Equilibration:
    """Row scales ``dz`` and column scales ``dw`` of ``M`` (see the module docstring), and the
    connected components of its non-zero pattern: ``row_comp[i]``, ``col_comp[j]`` label
    row ``i`` and column ``j`` (a row and a column share a label when a path of non-zero
    entries joins them; a zero row or column is a component of its own)."""

    dz: np.ndarray
    dw: np.ndarray
    row_comp: np.ndarray
    col_comp: np.ndarray
    n_comp: int
    iterations: int = 0

    def restricted(self, index: np.ndarray) -> Equilibration:
        """The scales of the rows and columns ``index`` (of a square ``M``): those of the
        principal submatrix ``M[index, index]`` when ``index`` is a union of components."""
        lab, inv = np.unique(np.concatenate([self.row_comp[index], self.col_comp[index]]),
                             return_inverse=True)
        return Equilibration(self.dz[index], self.dw[index], inv[:index.size],
                             inv[index.size:], int(lab.size))

    def scaled(self, M: np.ndarray) -> np.ndarray:
        """``M̃ = diag(dz)⁻¹ M diag(dw)`` (Fortran order, for column access)."""
        return np.asfortranarray(M * (self.dw[None, :] / self.dz[:, None]))


_SPARSE_BELOW = 0.1  # density of the pattern below which it is handled as a sparse matrix
_MAX_SEARCHES = 8  # dense patterns: components found by search, beyond that by csgraph


def _bipartite(S) -> sp.csr_matrix:
    """The adjacency of the bipartite graph of the sparse pattern ``S`` (rows, then columns)."""
    return sp.bmat([[None, S], [S.T, None]], format="csr")


def _components(P: np.ndarray, Pf, nr: np.ndarray, nc: np.ndarray):
    """Connected components of the bipartite graph of the pattern (rows and columns as
    nodes): ``(row_comp, col_comp, count)``. A dense pattern is searched breadth-first with
    products of ``Pf`` (one or a few components, as in the LCPs of a finite-element model);
    a sparse one, or a dense one with many components, goes to ``scipy.sparse.csgraph``."""
    n_rows, n_cols = P.shape
    if n_rows + n_cols <= _CLOSURE_UP_TO:
        return _closure_components(np.asarray(P, dtype=bool),
                                   None if sp.issparse(Pf) else _MAX_SEARCHES)
    row_comp = np.full(n_rows, -1, dtype=np.int64)
    col_comp = np.full(n_cols, -1, dtype=np.int64)
    label = 0
    if not sp.issparse(Pf):
        for i in range(n_rows):  # each unlabelled non-empty row seeds a component
            if row_comp[i] >= 0 or nr[i] == 0:
                continue
            if label == _MAX_SEARCHES:
                break
            rows = np.zeros(n_rows, dtype=bool)
            rows[i] = True
            cols = np.zeros(n_cols, dtype=bool)
            while True:
                new_cols = (rows.astype(np.float64) @ Pf) > 0
                new_rows = (Pf @ new_cols.astype(np.float64)) > 0
                new_rows |= rows
                if np.array_equal(new_rows, rows) and np.array_equal(new_cols, cols):
                    break
                rows, cols = new_rows, new_cols
            row_comp[rows], col_comp[cols] = label, label
            label += 1
        else:
            label = _lonely(row_comp, col_comp, nr, nc, label)
            return row_comp, col_comp, label
    S = Pf if sp.issparse(Pf) else sp.csr_matrix(P)
    count, lab = csgraph.connected_components(_bipartite(S), directed=False)
    return lab[:n_rows].astype(np.int64), lab[n_rows:].astype(np.int64), int(count)


# up to this many rows and columns, components by the transitive closure of the rows' graph
# (log₂ n dense products: 30 µs at n = 33, where building the graph for csgraph costs 0.5 ms)
_CLOSURE_UP_TO = 256


def _closure_components(P: np.ndarray, searches: int | None = None):
    """The labels :func:`_components` gives, from the closure of the rows' graph ``P Pᵀ``.
    ``searches=None`` (a sparse pattern): those of ``csgraph.connected_components`` on the
    bipartite graph (rows, then columns; a component labelled by the order of its first
    node: its first row, a column with an entry joining a row, or an empty column itself).
    Otherwise (a dense one): those of the breadth-first search when there are at most
    ``searches`` components with entries (labelled by the order of their first row, then
    the empty rows, then the empty columns), else csgraph's."""
    n_rows, n_cols = P.shape
    Pf = P.astype(np.float64)
    R = Pf @ Pf.T > 0
    np.fill_diagonal(R, True)
    reach = np.count_nonzero(R)
    while True:  # reach doubles each step: at most log₂ n_rows + 1 products (R ⊆ R²)
        Rf = R.astype(np.float64)
        R = Rf @ Rf > 0
        now = np.count_nonzero(R)
        if now == reach:
            break
        reach = now
    first_row = R.argmax(axis=1)  # the first row each row reaches (itself at most)
    has = np.logical_or.reduce(P, axis=0)
    first_col = np.where(has, first_row[P.argmax(axis=0)], n_rows + np.arange(n_cols))
    first = np.concatenate([first_row, first_col])
    big = n_rows + n_cols
    if searches is not None:
        full_rows = np.logical_or.reduce(P, axis=1)
        present = np.zeros(n_rows, dtype=bool)
        present[first_row[full_rows]] = True
        if np.count_nonzero(present) <= searches:
            first[:n_rows][~full_rows] = big + np.flatnonzero(~full_rows)
            first[n_rows:][~has] = 2 * big + np.flatnonzero(~has)
    present = np.zeros(3 * big, dtype=bool)  # each first node's rank among them: the label
    present[first] = True
    rank = np.cumsum(present) - 1
    return rank[first[:n_rows]], rank[first[n_rows:]], int(rank[-1]) + 1


def _lonely(row_comp, col_comp, nr, nc, label):
    """Empty rows and columns: a component each."""
    for comp, counts in ((row_comp, nr), (col_comp, nc)):
        lonely = np.flatnonzero(counts == 0)
        comp[lonely] = label + np.arange(lonely.size)
        label += lonely.size
    return label


def _fit_dense(L: np.ndarray, Pf: np.ndarray, nr: np.ndarray, nc: np.ndarray):
    """The Curtis–Reid fit ``L_ij ≈ ρ_i − γ_j`` on a dense pattern ``Pf`` (least squares),
    by conjugate gradients on the normal equations with their diagonal as preconditioner
    (a dense pattern is a well-connected graph: 4–10 iterations measured)."""
    n_rows, n_cols = Pf.shape
    b = np.concatenate([L.sum(axis=1), -L.sum(axis=0)])
    diag = np.concatenate([nr, nc]).astype(np.float64)
    inv_diag = np.where(diag > 0, 1.0 / np.maximum(diag, 1.0), 0.0)

    def normal(x):
        rho, gam = x[:n_rows], x[n_rows:]
        return np.concatenate([nr * rho - Pf @ gam, nc * gam - rho @ Pf])

    count = [0]

    def step(_):
        count[0] += 1

    N = n_rows + n_cols
    A = spla.LinearOperator((N, N), matvec=normal, dtype=np.float64)
    Minv = spla.LinearOperator((N, N), matvec=lambda v: inv_diag * v, dtype=np.float64)
    x, _ = spla.cg(A, b, rtol=_CG_RTOL, atol=0.0, maxiter=min(_CG_MAXITER, N), M=Minv,
                   callback=step)
    return x[:n_rows], x[n_rows:], count[0]


def _fit_sparse(S: sp.csr_matrix, Lv: np.ndarray, row_comp, col_comp, n_comp):
    """The same fit on a sparse pattern, by a direct solve of the normal equations (the
    Laplacian of the bipartite graph) with one node of each component held at 0 (the
    gauge): exact to round-off whatever the graph's diameter, where CG would crawl."""
    n_rows, n_cols = S.shape
    Ls = sp.csr_matrix((Lv, S.indices, S.indptr), shape=S.shape)
    b = np.concatenate([np.asarray(Ls.sum(axis=1)).ravel(), -np.asarray(Ls.sum(axis=0)).ravel()])
    A = csgraph.laplacian(_bipartite(S).astype(np.float64)).tocsr()
    comp = np.concatenate([row_comp, col_comp])
    _, first = np.unique(comp, return_index=True)
    keep = np.setdiff1d(np.arange(n_rows + n_cols), first)
    x = np.zeros(n_rows + n_cols)
    if keep.size:
        x[keep] = spla.spsolve(A[keep][:, keep].tocsc(), b[keep])
    return x[:n_rows], x[n_rows:]


@dataclass(frozen=True, eq=False)
class Components:
    """The connected components of the non-zero pattern of ``M`` alone, as in
    :class:`Equilibration` (``row_comp``, ``col_comp``, ``n_comp``), without the scales."""

    row_comp: np.ndarray
    col_comp: np.ndarray
    n_comp: int


def pattern_components(M) -> Components:
    """The components of :func:`equilibrate` (the same labels), without the fit: what the
    LCP of a contact problem needs of it, its units being physical."""
    M = np.asarray(M, dtype=float)
    P = M != 0
    if not P.any():
        n_rows, n_cols = M.shape
        return Components(np.arange(n_rows), n_rows + np.arange(n_cols), n_rows + n_cols)
    if np.count_nonzero(P) < _SPARSE_BELOW * P.size:
        if sum(P.shape) <= _CLOSURE_UP_TO:  # what _components does with it, directly
            return Components(*_closure_components(P))
        S = sp.csr_matrix(P, dtype=np.float64)
        nr, nc = np.asarray(S.sum(axis=1)).ravel(), np.asarray(S.sum(axis=0)).ravel()
        return Components(*_components(P, S, nr, nc))
    if sum(P.shape) <= _CLOSURE_UP_TO:
        return Components(*_closure_components(P, _MAX_SEARCHES))
    Pf = P.astype(np.float64)
    nr, nc = Pf @ np.ones(Pf.shape[1]), np.ones(Pf.shape[0]) @ Pf
    return Components(*_components(P, Pf, nr, nc))


def equilibrate(M) -> Equilibration:
    """Covariant row and column scales of ``M`` (see the module docstring)."""
    M = np.asarray(M, dtype=float)
    P = M != 0
    if not P.any():
        n_rows, n_cols = M.shape
        comp_r, comp_c = np.arange(n_rows), n_rows + np.arange(n_cols)
        return Equilibration(np.ones(n_rows), np.ones(n_cols), comp_r, comp_c,
                             n_rows + n_cols)
    if np.count_nonzero(P) < _SPARSE_BELOW * P.size:
        S = sp.csr_matrix(P, dtype=np.float64)
        nr, nc = np.asarray(S.sum(axis=1)).ravel(), np.asarray(S.sum(axis=0)).ravel()
        row_comp, col_comp, n_comp = _components(P, S, nr, nc)
        i, j = np.nonzero(P)  # the order of S's entries (row-major)
        Lv = np.log2(np.abs(M[i, j]))
        rho, gam = _fit_sparse(S, Lv, row_comp, col_comp, n_comp)
        its = 0
        # max-norm pass over the entries: rows, then columns, of log2|M̃| = L − ρ + γ
        t = Lv + gam[j]
        rmax = np.full(M.shape[0], -np.inf)
        np.maximum.at(rmax, i, t)
        rho = np.where(np.isfinite(rmax), rmax, rho)
        t -= rho[i]
        cmax = np.full(M.shape[1], -np.inf)
        np.maximum.at(cmax, j, t)
    else:
        Pf = P.astype(np.float64)
        nr, nc = Pf @ np.ones(Pf.shape[1]), np.ones(Pf.shape[0]) @ Pf
        row_comp, col_comp, n_comp = _components(P, Pf, nr, nc)
        L = np.abs(M)
        np.log2(L, out=L, where=P)  # L = log2|M| on the pattern, 0 (= |M|) elsewhere
        rho, gam, its = _fit_dense(L, Pf, nr, nc)
        del Pf
        L += gam[None, :]  # the max-norm pass, in the log domain
        L[~P] = -np.inf
        rmax = L.max(axis=1)
        rho = np.where(np.isfinite(rmax), rmax, rho)
        L -= rho[:, None]
        cmax = L.max(axis=0)
    gam = np.where(np.isfinite(cmax), gam - cmax, gam)
    return Equilibration(np.exp2(rho), np.exp2(gam), row_comp, col_comp, n_comp, its)


def max_normalized(eq: Equilibration, M: np.ndarray) -> Equilibration:
    """``eq`` followed by one max-norm pass over ``M̃`` (rows, then columns: every row's and
    column's largest entry 1): a continuous function of the scaled matrix, so units that
    change with a change of units keep doing so."""
    A = np.abs(eq.scaled(M))
    rmax = A.max(axis=1)
    rmax[rmax == 0] = 1.0
    A /= rmax[:, None]
    cmax = A.max(axis=0)
    cmax[cmax == 0] = 1.0
    return Equilibration(eq.dz * rmax, eq.dw / cmax, eq.row_comp, eq.col_comp, eq.n_comp,
                         eq.iterations)


def component_max(values: np.ndarray, comp: np.ndarray, n_comp: int) -> np.ndarray:
    """The largest ``|values|`` per component (``comp``: each entry's label; 0 where a
    component has none)."""
    if n_comp == 1:
        return np.array([float(np.maximum.reduce(np.abs(values), axis=None, initial=0.0))])
    lvl = np.zeros(n_comp)
    np.maximum.at(lvl, comp, np.abs(values))
    return lvl


def solution_level(eq: Equilibration, w: np.ndarray) -> np.ndarray:
    """The size of ``w`` per component: the largest ``|w_j| / d_w,j`` over its columns."""
    return component_max(w / eq.dw, eq.col_comp, eq.n_comp)


def rhs_level(eq: Equilibration, r: np.ndarray) -> np.ndarray:
    """``σ`` per component: the largest ``|r_i| / d_z,i`` over its rows (0 where none)."""
    return component_max(r / eq.dz, eq.row_comp, eq.n_comp)


def lcp_components(eq: Equilibration | Components) -> tuple[int, np.ndarray]:
    """``(count, label)``: the independent sub-problems of a square LCP. Index ``i`` joins
    the component of row ``i`` to that of column ``i`` (``w_i ⊥ z_i``), so a label groups
    indices whose rows and columns touch only each other: ``z_I = M[I, I] w_I + r_I``."""
    n = eq.row_comp.shape[0]
    if eq.n_comp == 1:
        return 1, np.zeros(n, dtype=np.int64)
    link = sp.coo_matrix((np.ones(n), (eq.row_comp, eq.col_comp)),
                         shape=(eq.n_comp, eq.n_comp))
    count, lab = csgraph.connected_components(link, directed=False)
    return int(count), lab[eq.row_comp].astype(np.int64)

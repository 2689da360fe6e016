"""Readers for the Siconos numerics test problems (plain text, ``*_printInFile`` layout).

Siconos writes an LCP as ``w = M z + q, 0 ≤ z ⊥ w ≥ 0``: its ``z`` is our ``w``, its ``w``
our ``z`` and its ``q`` our ``r`` (eq. (40)–(42)), so the file gives ``LCP(M, q)`` as it
stands. A 2D friction problem ``u = W r + q`` becomes a :class:`~lcpfric.ContactProblem`
through :meth:`~lcpfric.ContactProblem.from_fc2d`.

File layout (``LinearComplementarityProblem.c``, ``FrictionContactProblem.c``,
``NumericsMatrix.c``): an LCP is ``n``, a matrix, then ``q``; a friction problem is the
dimension (2), the number of contacts ``nc``, a matrix, ``q`` (``2 nc``) and ``mu`` (``nc``).
A matrix is its storage type, ``size0``, ``size1``, then

- 0, dense: ``size0 size1`` again and the entries in column-major order;
- 1, sparse-block (``SparseBlockMatrix.c``): ``nbblocks``, the numbers of block rows and
  block columns, the cumulative block row and column sizes, ``filled1`` and ``filled2``, the
  block-row pointers and block-column indices, then each block as its number followed by its
  entries in column-major order;
- 2, sparse (``NumericsSparseMatrix.c``, ``CSparseMatrix.c``): the origin (1 triplet, 2 CSC),
  a ``CSparse Version`` line, a ``m-by-n, nzmax: … nnz: …`` line (``triplet: …`` for
  triplets), then one ``i j : x`` line per triplet entry, or per column a
  ``col j : locations a to b`` line followed by its ``i : x`` lines.

Whatever follows the data is a free-text comment; it is kept in :attr:`SiconosData.comment`
(and in ``ContactProblem.meta["comment"]``).

    >>> import lcpfric.io as sio
    >>> lcp = sio.read_siconos(sio.data_dir() / "lcp" / "lcp_deudeu.dat")
    >>> lcp.M.tolist(), lcp.r.tolist()
    ([[2.0, 1.0], [1.0, 2.0]], [-5.0, -6.0])
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError
from .lcp import LCP
from .problem import ContactProblem

__all__ = ["ENV_VAR", "SiconosData", "data_dir", "parse_siconos", "read_siconos"]

ENV_VAR = "LCPFRIC_SICONOS_DATA"
_MAX_DENSE = 10**8  # entries: 800 MB of float64, far above any Siconos test problem
_DIMS = re.compile(r"^\s*(triplet:)?\s*(\d+)-by-(\d+),\s*nzmax:\s*(\d+)\s+nnz:\s*(\d+)")
_TRIPLET, _CSC = 1, 2  # NumericsSparseOrigin: NSM_UNKNOWN, NSM_TRIPLET, NSM_CSC, NSM_CSR


def data_dir() -> Path:
    """The folder of Siconos test problems: ``$LCPFRIC_SICONOS_DATA``, else the copy in the
    repository holding this package, ``tests/data/siconos`` (absent from an installed wheel)."""
    env = os.environ.get(ENV_VAR)
    if env:
        return Path(env).expanduser().resolve()
    return Path(__file__).resolve().parents[1] / "tests" / "data" / "siconos"


@dataclass(frozen=True, eq=False)
class SiconosData:
    """The raw content of a Siconos problem file, the matrix made dense.

    kind : ``"lcp"`` or ``"fc2d"``; matrix : ``M`` or ``W``; q : ``q``; mu : per contact
    (``None`` for an LCP); storage : the file's matrix storage (0 dense, 1 sparse-block,
    2 sparse); comment : the text after the data.
    """

    kind: str
    matrix: np.ndarray
    q: np.ndarray
    mu: np.ndarray | None
    storage: int
    comment: str
    path: Path


class _Tokens:
    """A cursor over a file's text read as Siconos' ``fscanf`` calls do: by tokens, except
    for the CSparse lines, read by lines as ``fgets`` does."""

    def __init__(self, text: str, where: str):
        self.rest = text
        self.where = where

    def error(self, msg: str) -> InputError:
        return InputError(f"{self.where}: {msg}")

    def take(self, k: int, what: str) -> list[str]:
        parts = self.rest.split(None, k) if k else []
        if len(parts) < k:
            raise self.error(f"truncated: {what} needs {k} values, the file has {len(parts)}")
        self.rest = parts[k] if len(parts) > k else ""
        return parts[:k]

    def int(self, what: str, low: int = 0) -> int:
        (tok,) = self.take(1, what)
        try:
            value = int(tok)
        except ValueError:
            raise self.error(f"{what}: expected an integer, got {tok!r}") from None
        if value < low:
            raise self.error(f"{what}: expected an integer ≥ {low}, got {value}")
        return value

    def ints(self, k: int, what: str) -> np.ndarray:
        return self.array(self.take(k, what), np.int64, what)

    def floats(self, k: int, what: str) -> np.ndarray:
        return self.array(self.take(k, what), float, what)

    def array(self, toks, dtype, what: str) -> np.ndarray:
        try:
            return np.asarray(toks).astype(dtype)
        except ValueError as exc:
            raise self.error(f"{what}: unreadable number ({exc})") from None

    def lines(self, k: int, what: str) -> str:
        parts = self.rest.split("\n", k)
        if len(parts) < k or (len(parts) == k and not parts[-1].strip()):
            raise self.error(f"truncated: {what} needs {k} lines, the file has {len(parts)}")
        self.rest = parts[k] if len(parts) > k else ""
        return "\n".join(parts[:k])


# --------------------------------------------------------------------------- matrices
def _read_matrix(tk: _Tokens) -> tuple[int, np.ndarray]:
    storage = tk.int("matrix storage type")
    size0, size1 = tk.int("size0", 1), tk.int("size1", 1)
    if size0 * size1 > _MAX_DENSE:
        raise tk.error(f"matrix: {size0}×{size1} is too large to hold dense")
    if storage == 0:
        again = (tk.int("dense size0"), tk.int("dense size1"))
        if again != (size0, size1):
            raise tk.error(f"dense matrix: sizes {again} repeat {(size0, size1)} wrongly")
        flat = tk.floats(size0 * size1, "dense matrix entries")
        return storage, flat.reshape(size1, size0).T.copy()  # column-major in the file
    if storage == 1:
        return storage, _read_sbm(tk, size0, size1)
    if storage == 2:
        return storage, _read_sparse(tk, size0, size1)
    raise tk.error(f"matrix storage type: expected 0, 1 or 2, got {storage}")


def _cumulative(tk, sizes, total, what) -> tuple[np.ndarray, np.ndarray]:
    """Start and size of each block from Siconos' cumulative block sizes."""
    starts = np.concatenate([[0], sizes[:-1]])
    lens = sizes - starts
    if np.any(lens <= 0) or sizes[-1] != total:
        raise tk.error(f"{what}: cumulative sizes {sizes[:10].tolist()}… must increase to {total}")
    return starts, lens


def _read_sbm(tk: _Tokens, size0: int, size1: int) -> np.ndarray:
    """``SBM_new_from_file``: a sparse-block matrix, returned dense."""
    M = np.zeros((size0, size1))
    nb = tk.int("sparse-block: nbblocks")
    if nb == 0:
        return M
    bn0, bn1 = tk.int("sparse-block: blocknumber0", 1), tk.int("sparse-block: blocknumber1", 1)
    r0, nr = _cumulative(tk, tk.ints(bn0, "sparse-block: blocksize0"), size0, "blocksize0")
    c0, nc = _cumulative(tk, tk.ints(bn1, "sparse-block: blocksize1"), size1, "blocksize1")
    filled1, filled2 = tk.int("sparse-block: filled1"), tk.int("sparse-block: filled2")
    if filled1 != bn0 + 1 or filled2 != nb:
        raise tk.error(f"sparse-block: filled1 = {filled1}, filled2 = {filled2}; expected "
                       f"{bn0 + 1} (block rows + 1) and {nb} (nbblocks)")
    ptr = tk.ints(filled1, "sparse-block: index1_data")
    col = tk.ints(filled2, "sparse-block: index2_data")
    if ptr[0] != 0 or ptr[-1] != nb or np.any(np.diff(ptr) < 0):
        raise tk.error(f"sparse-block: row pointers {ptr[:10].tolist()}… must rise 0 → {nb}")
    if np.any((col < 0) | (col >= bn1)):
        raise tk.error(f"sparse-block: a block column index is outside 0 … {bn1 - 1}")
    row = np.repeat(np.arange(bn0), np.diff(ptr))
    if np.unique(row * bn1 + col).size != nb:
        raise tk.error("sparse-block: a block appears twice")
    sizes = nr[row] * nc[col]
    flat = tk.floats(int(np.sum(sizes + 1)), "sparse-block: blocks")
    heads = np.concatenate([[0], np.cumsum(sizes + 1)[:-1]])  # where each block number is
    if not np.array_equal(flat[heads], np.arange(nb)):
        bad = int(np.flatnonzero(flat[heads] != np.arange(nb))[0])
        raise tk.error(f"sparse-block: block {bad} is numbered {flat[heads][bad]:g}")
    vals = np.delete(flat, heads)
    b = np.repeat(np.arange(nb), sizes)  # the block of each value
    local = np.arange(vals.size) - np.repeat(heads - np.arange(nb), sizes)  # in its block
    rows_b = nr[row][b]
    M[r0[row][b] + local % rows_b, c0[col][b] + local // rows_b] = vals
    return M


def _read_sparse(tk: _Tokens, size0: int, size1: int) -> np.ndarray:
    """``NSM_new_from_file``: a CSparse triplet or CSC matrix, returned dense (duplicate
    entries are summed, as CSparse's compression does)."""
    origin = tk.int("sparse origin")
    version = tk.lines(1, "sparse: CSparse version line")
    head = tk.lines(1, "sparse: size line")
    dims = _DIMS.match(head)
    if not version.lstrip().startswith("CSparse") or dims is None:
        raise tk.error(f"sparse: expected the CSparse header lines, got {version[:40]!r}, "
                       f"{head[:40]!r}")
    triplet = dims.group(1) is not None
    m, n, nnz = int(dims.group(2)), int(dims.group(3)), int(dims.group(5))
    if (m, n) != (size0, size1):
        raise tk.error(f"sparse: CSparse size {m}×{n} differs from the matrix's {size0}×{size1}")
    if origin not in (_TRIPLET, _CSC) or triplet != (origin == _TRIPLET):
        raise tk.error(f"sparse: origin {origin} with a {'triplet' if triplet else 'compressed'}"
                       " header; only triplet (1) and CSC (2) are supported")
    what = "sparse entries"
    if triplet:
        toks = np.array(tk.lines(nnz, what).split())
        if toks.size != 4 * nnz or np.any(toks.reshape(-1, 4)[:, 2] != ":"):
            raise tk.error(f"{what}: expected {nnz} lines 'i j : x'")
        toks = toks.reshape(-1, 4)
        rows, cols = (tk.array(toks[:, c], np.int64, what) for c in (0, 1))
        vals = tk.array(toks[:, 3], float, what)
    else:
        toks = np.array(tk.lines(n + nnz, what).split())
        at = np.flatnonzero(toks == "col")
        if at.size != n or toks.size != 7 * n + 3 * nnz or at.max(initial=0) + 7 > toks.size:
            raise tk.error(f"{what}: expected {n} 'col' lines and {nnz} entry lines")
        a, b = (tk.array(toks[at + o], np.int64, what) for o in (4, 6))
        counts = b - a + 1
        ok = (np.array_equal(tk.array(toks[at + 1], np.int64, what), np.arange(n))
              and np.all(counts >= 0) and a[0] == 0 and np.array_equal(a[1:], b[:-1] + 1)
              and counts.sum() == nnz and np.array_equal(at, 7 * np.arange(n) + 3 * a))
        if not ok:
            raise tk.error(f"{what}: column pointers are inconsistent")
        keep = np.ones(toks.size, dtype=bool)
        keep[(at[:, None] + np.arange(7)).ravel()] = False
        ent = toks[keep].reshape(-1, 3)
        if np.any(ent[:, 1] != ":"):
            raise tk.error(f"{what}: expected lines 'i : x'")
        rows, vals = tk.array(ent[:, 0], np.int64, what), tk.array(ent[:, 2], float, what)
        cols = np.repeat(np.arange(n), counts)
    if np.any((rows < 0) | (rows >= m) | (cols < 0) | (cols >= n)):
        raise tk.error(f"{what}: an index is outside the {m}×{n} matrix")
    M = np.zeros((m, n))
    np.add.at(M, (rows, cols), vals)
    return M


# --------------------------------------------------------------------------- problems
def _guess_kind(text: str, path: Path) -> str:
    """``"lcp"`` or ``"fc2d"`` from the header, the file's name breaking a tie."""
    head = text.split(None, 5)[:5]
    t = []
    for x in head:
        if not re.fullmatch(r"[+-]?\d+", x):
            break
        t.append(int(x))
    if len(head) < 4 and len(t) == len(head):
        raise InputError(f"{path}: truncated: the file ends inside its header, after "
                         f"{len(head)} number(s) {head}")
    fits_lcp = len(t) >= 4 and t[1] in (0, 1, 2) and t[2] == t[3] == t[0]
    fits_fc = len(t) >= 5 and t[0] == 2 and t[2] in (0, 1, 2) and t[3] == t[4] == 2 * t[1]
    if fits_lcp != fits_fc:
        return "lcp" if fits_lcp else "fc2d"
    hint = f"{path.parent.name}/{path.name}".lower()
    if fits_lcp and "lcp" in hint:
        return "lcp"
    if fits_fc and ("fc2d" in hint or "friction" in hint):
        return "fc2d"
    raise InputError(f"{path}: cannot tell an LCP from a 2D friction problem by the header "
                     f"{head}; pass kind='lcp' or kind='fc2d' (on the command line: --kind)")


def parse_siconos(path, kind: str | None = None) -> SiconosData:
    """Read a Siconos LCP or fc2d problem file into dense arrays.

    Parameters
    ----------
    path : str or Path
    kind : {"lcp", "fc2d"}, optional
        Guessed from the header (and the file's name when the header fits both).

    Raises
    ------
    InputError
        Naming the file and what is wrong: unreadable, truncated, inconsistent sizes, an
        unsupported storage, a non-finite number.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read the file ({exc})") from None
    kind = kind or _guess_kind(text, path)
    tk = _Tokens(text, str(path))
    mu = None
    if kind == "lcp":
        n = tk.int("n", 1)
        storage, M = _read_matrix(tk)
        if M.shape != (n, n):
            raise tk.error(f"matrix: expected {n}×{n} for n = {n}, got {M.shape}")
        q = tk.floats(n, "q")
    elif kind == "fc2d":
        dim = tk.int("dimension")
        if dim != 2:
            raise tk.error(f"dimension: only 2D friction problems are read, got {dim}")
        nc = tk.int("number of contacts", 1)
        storage, M = _read_matrix(tk)
        if M.shape != (2 * nc, 2 * nc):
            raise tk.error(f"matrix: expected {2 * nc}×{2 * nc} for {nc} contacts, got {M.shape}")
        q = tk.floats(2 * nc, "q")
        mu = tk.floats(nc, "mu")
    else:
        raise InputError(f"kind: expected 'lcp' or 'fc2d', got {kind!r}")
    for name, a in (("matrix", M), ("q", q), ("mu", mu)):
        if a is not None and not np.all(np.isfinite(a)):
            raise tk.error(f"{name}: non-finite entries")
    return SiconosData(kind, M, q, mu, storage, tk.rest.strip(), path)


def read_siconos(path, kind: str | None = None) -> LCP | ContactProblem:
    """An :class:`~lcpfric.LCP` from a Siconos LCP file, a
    :class:`~lcpfric.ContactProblem` from a 2D friction (fc2d) file.

    The LCP is ``LCP(M, q)`` (Siconos' ``w = M z + q`` is our eq. (40) with the letters
    ``w`` and ``z`` exchanged). The contact problem is ``ContactProblem.from_fc2d(W, q, mu)``
    with ``meta`` holding ``source``, ``storage`` and ``comment``. Both are named after the
    file's stem. See :func:`parse_siconos` for ``kind`` and the errors.
    """
    d = parse_siconos(path, kind)
    try:
        if d.kind == "lcp":
            return LCP(d.matrix, d.q, name=d.path.stem)
        prob = ContactProblem.from_fc2d(d.matrix, d.q, d.mu, name=d.path.stem)
    except InputError as exc:
        raise InputError(f"{d.path}: {exc}") from None
    prob.meta.update(source=str(d.path), storage=d.storage, comment=d.comment)
    return prob

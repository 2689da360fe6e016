"""The linear complementarity problem ``z = M w + r, w ≥ 0, z ≥ 0, wᵀz = 0`` (eq. (40)–(42)).

:class:`LCP` holds ``M`` and ``r`` (validated, read-only), optionally the block layout of
eq. (43) (which slice of ``w`` is ``P``, ``T+``, ``D_T−``, ``q+``, ``q−``), and computes the
residuals by which every solve is certified.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InputError

__all__ = ["LCP", "Blocks", "Residuals", "as_matrix", "as_vector"]


def as_vector(name: str, value, n: int | None = None) -> np.ndarray:
    """``value`` as a finite, read-only float vector of length ``n`` (when given)."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: not a numeric array ({exc})") from None
    if a.ndim == 0 and n is not None:
        a = np.full(n, float(a))
    if a.ndim != 1:
        raise InputError(f"{name}: expected a vector, got an array of shape {a.shape}")
    if n is not None and a.shape[0] != n:
        raise InputError(f"{name}: expected length {n}, got {a.shape[0]}")
    if not np.all(np.isfinite(a)):
        bad = np.flatnonzero(~np.isfinite(a))
        raise InputError(f"{name}: non-finite entries at {bad[:10].tolist()}")
    a.setflags(write=False)
    return a


def as_matrix(name: str, value, shape: tuple[int, int] | None = None) -> np.ndarray:
    """``value`` (dense or scipy.sparse) as a finite, read-only dense float matrix."""
    if hasattr(value, "toarray"):
        value = value.toarray()
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{name}: not a numeric array ({exc})") from None
    if a.ndim != 2:
        raise InputError(f"{name}: expected a matrix, got an array of shape {a.shape}")
    if shape is not None and a.shape != shape:
        raise InputError(f"{name}: expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        i, j = np.argwhere(~np.isfinite(a))[0]
        raise InputError(f"{name}: non-finite entry at ({i}, {j})")
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Blocks:
    """Block layout of eq. (43): k contact pairs and m rigid-body unknowns.

    ``w = [P, T+, D_T−, q+, q−]`` and ``z = [D_n, D_T+, T−, V+, V−]``, each block of length
    k (the first three) or m (the last two).
    """

    k: int
    m: int = 0

    NAMES_W = ("P", "T+", "D_T-", "q+", "q-")
    NAMES_Z = ("D_n", "D_T+", "T-", "V+", "V-")

    @property
    def n(self) -> int:
        return 3 * self.k + 2 * self.m

    def slice(self, block: int) -> slice:
        """The slice of block ``block`` (0 … 4) in ``w`` or ``z``."""
        k, m = self.k, self.m
        starts = (0, k, 2 * k, 3 * k, 3 * k + m, 3 * k + 2 * m)
        return slice(starts[block], starts[block + 1])

    def label(self, i: int, of: str = "w") -> str:
        """A readable name such as ``'P[3]'`` or ``'D_T+[0]'`` for index ``i``."""
        names = self.NAMES_W if of == "w" else self.NAMES_Z
        for b in range(5):
            s = self.slice(b)
            if s.start <= i < s.stop:
                return f"{names[b]}[{i - s.start}]"
        raise IndexError(i)


@dataclass(frozen=True)
class Residuals:
    """What a candidate ``(w, z)`` achieves.

    natural
        ``‖w − max(0, w − z)‖₂ / max(1, ‖r‖₂)``, the natural-map residual (Siconos' measure,
        so numbers compare with theirs); it also measures negativity of ``w`` and ``z``.
    complementarity
        ``max |min(w, z)|``.
    w_min, z_min
        ``min(w)`` and ``min(z)`` (negative values are violations).
    equation
        ``‖z − (M w + r)‖∞``, absolute; :meth:`passes` scales it by ``max(1, ‖r‖∞, ‖M w‖∞)``.
    """

    natural: float
    complementarity: float
    w_min: float
    z_min: float
    equation: float
    equation_scale: float = 1.0

    @property
    def relative(self) -> float:
        """The certificate's measure: ``passes(tol)`` iff ``relative ≤ tol``."""
        eq = self.equation / self.equation_scale if self.equation_scale > 0 else self.equation
        return max(self.natural, eq)

    def passes(self, tol: float) -> bool:
        """The certificate: natural residual and scaled equation residual both ≤ ``tol``."""
        return bool(
            self.natural <= tol and self.equation <= tol * self.equation_scale
        )

    def as_dict(self) -> dict[str, float]:
        return {
            "natural": self.natural,
            "complementarity": self.complementarity,
            "w_min": self.w_min,
            "z_min": self.z_min,
            "equation": self.equation,
        }


@dataclass(frozen=True, eq=False)
class LCP:
    """``z = M w + r``, ``w ≥ 0``, ``z ≥ 0``, ``wᵀz = 0``.

    Parameters
    ----------
    M : (n, n) array_like (dense or scipy.sparse)
    r : (n,) array_like
    blocks : Blocks, optional
        The layout of eq. (43) when the LCP comes from a :class:`~lcpfric.ContactProblem`.
    problem : ContactProblem, optional
        The structured problem this LCP was built from (QP backends use it for their
        convex reformulations).
    name : str, optional
        A label for reports.
    """

    M: np.ndarray
    r: np.ndarray
    blocks: Blocks | None = None
    problem: object | None = field(default=None, repr=False)
    name: str = ""

    def __post_init__(self):
        M = as_matrix("M", self.M)
        if M.shape[0] != M.shape[1]:
            raise InputError(f"M: must be square, got shape {M.shape}")
        if M.shape[0] == 0:
            raise InputError("M: empty problem (n = 0)")
        r = as_vector("r", self.r, M.shape[0])
        if self.blocks is not None and self.blocks.n != M.shape[0]:
            raise InputError(
                f"blocks: layout k={self.blocks.k}, m={self.blocks.m} needs n = "
                f"{self.blocks.n}, but M is {M.shape[0]}×{M.shape[0]}"
            )
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "r", r)

    @property
    def n(self) -> int:
        return self.r.shape[0]

    def with_rhs(self, r) -> LCP:
        """The same ``M`` (the same validated, read-only array: no copy, no re-check, and a
        backend recognises it for warm starts) with another right-hand side ``r``."""
        new = object.__new__(LCP)
        for name, value in (("M", self.M), ("r", as_vector("r", r, self.n)),
                            ("blocks", self.blocks), ("problem", self.problem),
                            ("name", self.name)):
            object.__setattr__(new, name, value)
        return new

    def residuals(self, w, z=None) -> Residuals:
        """Residuals of ``w`` (and ``z``; by default ``z = M w + r``)."""
        w = np.asarray(w, dtype=float)
        Mw = self.M @ w
        zf = Mw + self.r
        z = zf if z is None else np.asarray(z, dtype=float)
        if w.shape != self.r.shape or z.shape != self.r.shape:
            raise InputError(f"w, z: expected length {self.n}, got {w.shape}, {z.shape}")
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(z))):
            inf = float("inf")
            return Residuals(inf, inf, -inf, -inf, inf)
        m = np.minimum(w, z)  # = w − max(0, w − z)
        return Residuals(
            natural=float(np.linalg.norm(m) / max(1.0, np.linalg.norm(self.r))),
            complementarity=float(np.max(np.abs(m))),
            w_min=float(np.min(w)),
            z_min=float(np.min(z)),
            equation=float(np.max(np.abs(z - zf))),
            equation_scale=float(max(1.0, np.max(np.abs(self.r)), np.max(np.abs(Mw)))),
        )

    def basis_matrix(self, basis) -> np.ndarray:
        """The basis matrix ``C`` of a complementary basis (``basis[i]``: ``w_i`` is basic).

        Column ``i`` is ``−M[:, i]`` where ``w_i`` is basic and ``e_i`` where ``z_i`` is, so
        that the basic values ``x`` satisfy ``C x = r``.
        """
        basis = np.asarray(basis, dtype=bool)
        if basis.shape != (self.n,):
            raise InputError(f"basis: expected {self.n} booleans, got shape {basis.shape}")
        C = np.eye(self.n)
        C[:, basis] = -self.M[:, basis]
        return C

    def point_from_basis(self, basis, x) -> tuple[np.ndarray, np.ndarray]:
        """``(w, z)`` from the basic values ``x`` of a complementary basis."""
        basis = np.asarray(basis, dtype=bool)
        x = np.asarray(x, dtype=float)
        w = np.where(basis, x, 0.0)
        z = np.where(basis, 0.0, x)
        return w, z

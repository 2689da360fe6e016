"""The linear complementarity problem ``z = M w + r, w ≥ 0, z ≥ 0, wᵀz = 0`` (eq. (40)–(42)).

:class:`LCP` holds ``M`` and ``r`` (validated, read-only), optionally the layout of eq. (43)
(:class:`~lcpfric.layout.Layout`: what each entry of ``w`` and ``z`` means and, for an LCP of
a contact problem, its physical data), and computes the residuals by which every solve is
certified (:mod:`lcpfric.certificate`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import certificate
from .certificate import Residuals, Scales, problem_scales
from .errors import InputError
from .layout import Layout
from .scaling import (
    Components,
    Equilibration,
    equilibrate,
    lcp_components,
    max_normalized,
    pattern_components,
    rhs_level,
)

__all__ = ["LCP", "Layout", "Residuals", "as_matrix", "as_vector"]


def _real(name: str, value):
    """``value`` itself, or its real part when it is complex with zero imaginary part; a
    complex value with an imaginary part is refused (numpy would drop it with a warning)."""
    if hasattr(value, "toarray"):
        value = value.toarray()
    try:
        complex_ = np.iscomplexobj(value)
    except (TypeError, ValueError):
        return value
    if not complex_:
        return value
    a = np.asarray(value)
    if np.any(a.imag != 0):
        bad = np.argwhere(a.imag != 0)[0].tolist()
        raise InputError(f"{name}: complex entries (first at {bad}); an LCP is real")
    return a.real


def as_vector(name: str, value, n: int | None = None) -> np.ndarray:
    """``value`` as a finite, read-only float vector of length ``n`` (when given)."""
    value = _real(name, value)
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
    value = _real(name, value)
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


@dataclass(frozen=True, eq=False)
class LCP:
    """``z = M w + r``, ``w ≥ 0``, ``z ≥ 0``, ``wᵀz = 0``.

    Parameters
    ----------
    M : (n, n) array_like (dense or scipy.sparse)
    r : (n,) array_like
    layout : Layout, optional
        The layout of eq. (43) (:mod:`lcpfric.layout`); a :class:`~lcpfric.ContactProblem`
        gives its LCPs one with its physical data (``μ``, ``B``, ``A``), from which the
        units are taken and the QP backends build their convex reformulations.
    name : str, optional
        A label for reports.
    """

    M: np.ndarray
    r: np.ndarray
    layout: Layout | None = field(default=None, repr=False)
    name: str = ""

    def __post_init__(self):
        M = as_matrix("M", self.M)
        if M.shape[0] != M.shape[1]:
            raise InputError(f"M: must be square, got shape {M.shape}")
        if M.shape[0] == 0:
            raise InputError("M: empty problem (n = 0)")
        r = as_vector("r", self.r, M.shape[0])
        if self.layout is not None and self.layout.n != M.shape[0]:
            raise InputError(
                f"layout: k={self.layout.k}, m={self.layout.m} needs n = "
                f"{self.layout.n}, but M is {M.shape[0]}×{M.shape[0]}"
            )
        object.__setattr__(self, "M", M)
        object.__setattr__(self, "r", r)
        object.__setattr__(self, "_shared", {})  # what depends on M only (with_rhs shares it)
        object.__setattr__(self, "_own", {})  # what depends on r too (the certificate's)

    @property
    def n(self) -> int:
        return self.r.shape[0]

    def with_rhs(self, r) -> LCP:
        """The same ``M`` (the same validated, read-only array: no copy, no re-check, and a
        backend recognises it for warm starts) with another right-hand side ``r``."""
        new = object.__new__(LCP)
        for name, value in (("M", self.M), ("r", as_vector("r", r, self.n)),
                            ("layout", self.layout), ("name", self.name),
                            ("_shared", self._shared), ("_own", {})):
            object.__setattr__(new, name, value)
        return new

    @property
    def equilibration(self) -> Equilibration:
        """The covariant row and column scales of ``M`` (:mod:`lcpfric.scaling`), computed
        once per ``M`` (every LCP of :meth:`with_rhs` shares them)."""
        eq = self._shared.get("equilibration")
        if eq is None:
            eq = self._shared["equilibration"] = equilibrate(self.M)
        return eq

    @property
    def pattern(self) -> Equilibration | Components:
        """The connected components of ``M``'s non-zero pattern (``row_comp``,
        ``col_comp``, ``n_comp``: those of :attr:`equilibration`), without fitting its scales
        when they are not computed yet (the LCP of a contact problem is judged and pivoted in
        physical units and needs the components only)."""
        eq = self._shared.get("equilibration")
        if eq is not None:
            return eq
        comp = self._shared.get("pattern")
        if comp is None:
            comp = self._shared["pattern"] = pattern_components(self.M)
        return comp

    @property
    def units(self) -> Equilibration:
        """The units in which values of this LCP are judged (:mod:`lcpfric.certificate`)
        and in which the stepper compares them: the physical ones of its layout
        (:meth:`~lcpfric.layout.Layout.units`, when it has the flexibility), else the
        covariant equilibration of ``M``."""
        given = self._shared.get("units")  # e.g. an independent part of a larger LCP's
        if given is not None:
            return given
        if self.layout is not None and self.layout.physical:
            units = self._shared["units"] = self.layout.units()  # (the LCPs of with_rhs
            return units  # share M and layout)
        return self.equilibration

    @property
    def pivot_units(self) -> Equilibration:
        """The units the Lemke backend pivots in: :attr:`units` with every row's and
        column's largest entry brought to 1 (:func:`lcpfric.scaling.max_normalized`; for
        a plain LCP that is its equilibration itself), and the components of ``M``."""
        u = self._shared.get("pivot_units")
        if u is None:
            units = self.units
            if units is not self._shared.get("equilibration"):  # physical units, with the
                u = max_normalized(units, self.M)  # matrix's components
                eq = self.pattern
                u = Equilibration(u.dz, u.dw, eq.row_comp, eq.col_comp, eq.n_comp)
            else:
                u = units
            self._shared["pivot_units"] = u
        return u

    @property
    def components(self) -> tuple[int, np.ndarray]:
        """``(count, label)``: the independent sub-problems of this LCP
        (:func:`lcpfric.scaling.lcp_components`)."""
        comp = self._shared.get("components")
        if comp is None:
            comp = self._shared["components"] = lcp_components(self.pattern)
        return comp

    def scales(self, w=None) -> Scales:
        """This problem's scales of ``z`` and ``w`` for the data ``r`` and, if given, a
        claimed solution ``w`` (:mod:`lcpfric.certificate`)."""
        return problem_scales(self.units, self.r,
                              None if w is None else np.asarray(w, dtype=float))

    def _wz(self, w, z):
        w = np.asarray(w, dtype=float)
        if z is not None:
            z = np.asarray(z, dtype=float)
        if w.shape != self.r.shape or (z is not None and z.shape != self.r.shape):
            raise InputError(f"w, z: expected length {self.n}, got {w.shape}, "
                             f"{None if z is None else z.shape}")
        return w, z

    def _contact(self):
        if self.layout is None or not self.layout.physical:
            return None
        return lambda w, z: certificate.contact_residuals(self.layout, w, z, self.r)

    def residuals(self, w, z=None) -> Residuals:
        """Residuals of ``w`` (and ``z``; by default ``z = M w + r``), as defined in
        :mod:`lcpfric.certificate`."""
        w, z = self._wz(w, z)
        return certificate.residuals(self.M, self.r, self.units, w, z, self._contact())

    def passes(self, w, z=None, tol: float = 1e-10) -> bool:
        """``residuals(w, z).passes(tol)``, decided with one product with ``M`` where the
        answer is clear (:func:`lcpfric.certificate.passes`)."""
        return self.check(w, z, tol)[0]

    def check(self, w, z=None, tol: float = 1e-10) -> tuple[bool, np.ndarray]:
        """``(passes(w, z, tol), M w + r)``: the decision and the ``z`` it computed.

        The last ``w`` that passed (with ``z = M w + r``) is remembered, with its ``tol``:
        the same ``w`` (bit for bit) passes at any ``tol`` at least as large (every measure
        is at most the smallest ``tol`` it passed), so the decision is not computed again,
        e.g. by the registry after the backend's own check of its answer."""
        w, z = self._wz(w, z)
        units = self.units
        own = self.__dict__.setdefault("_own", {})  # (an LCP unpickled from before it)
        if z is None:
            last = own.get("passed")
            if (last is not None and tol >= last[1] and last[3] is units
                    and last[0] == w.tobytes()):
                return True, last[2].copy()
        level = own.get("level")
        if level is not None and level[0] is units:
            level = level[1]
        elif certificate.compiled_for(z):
            level = None  # the compiled test computes it on the way (cheaper than here)
        else:
            level = own["level"] = (units, rhs_level(units, self.r))
            level = level[1]
        ok, zc = certificate.check(self.M, self.r, units, w, z, tol, level)
        if ok and z is None:
            own["passed"] = (w.tobytes(), tol, zc.copy(), units)
        return ok, zc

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

"""Material laws of small-strain linear elasticity: plane strain and axisymmetric.

Each law is a small frozen class with the same interface, chosen once per body (see
:data:`LAWS`), built on scikit-fem's own elasticity model (``skfem.models.elasticity``:
``lame_parameters``, ``linear_elasticity``, ``linear_stress``):

* :meth:`~Law.stiffness`: the bilinear form ``∫ σ(u) : ε(v) dV`` of the paper's eq. (12);
* :meth:`~Law.weight`: the weight of the measure, so ``dV = weight · dA`` and ``dΓ =
  weight · ds``; :meth:`~Law.pressure`, :meth:`~Law.traction` and :meth:`~Law.ring` are the
  surface forms of the load vector (15) and of a node's tributary measure, integrated with it;
* :meth:`~Law.stress`: the stress components at the quadrature points (field recovery);
* :attr:`~Law.modes`: the rigid-body motions of the kinematics, and :meth:`~Law.on_axis`
  the nodes whose radial component the kinematics itself fixes.

Coordinates: plane strain ``(x, y)`` per unit thickness; axisymmetric ``(r, z) = (x[0],
x[1])`` with the hoop strain ``ε_θθ = u_r / r`` and the weight ``2π r``, so that forms
integrate over the whole ring and nodal forces are total ring forces.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar

import numpy as np
from skfem import BilinearForm, Functional, LinearForm
from skfem.helpers import ddot, dot, sym_grad
from skfem.models.elasticity import lame_parameters, linear_elasticity, linear_stress

from ..errors import InputError

__all__ = ["Law", "PlaneStrain", "Axisymmetric", "LAWS", "law_of", "stress_functionals"]


@dataclass(frozen=True)
class Law:
    """What the two kinematics share: the material ``(E, nu)`` and the surface forms."""

    E: float
    nu: float

    #: the kinematics' name (``Body.kind``)
    name: ClassVar[str] = ""
    #: the rigid-body motions (names of ``Body.rigid``)
    modes: ClassVar[tuple[str, ...]] = ()
    #: the stress components :meth:`stress` returns
    components: ClassVar[tuple[str, ...]] = ()
    #: the degree the element quadrature integrates exactly (``skfem.Basis(intorder=)``)
    intorder: ClassVar[int] = 4

    def __post_init__(self):
        if not (self.E > 0 and -1.0 < self.nu < 0.5):
            raise InputError(f"E, nu: need E > 0 and −1 < ν < 0.5, got {self.E}, {self.nu}")

    @cached_property
    def lame(self) -> tuple[float, float]:
        """Lamé's ``(λ, μ)`` (``skfem.models.elasticity.lame_parameters``)."""
        return lame_parameters(self.E, self.nu)

    def weight(self, x):
        """The weight of the measure at the points ``x`` (``dV = weight · dA``)."""
        raise NotImplementedError

    def stiffness(self) -> BilinearForm:
        """The bilinear form ``∫ σ(u) : ε(v) dV`` of eq. (12)."""
        raise NotImplementedError

    def rectangles(self, p: np.ndarray, t: np.ndarray):
        """``(which, Ke)``: the elements of ``t`` whose Q1 matrices of :meth:`stiffness` this
        law gives in closed form, and those matrices (:meth:`PlaneStrain.rectangles`); none
        here (scikit-fem assembles every element)."""
        return np.zeros(0, int), np.zeros((0, 8, 8))

    def stress(self, u, x) -> dict[str, np.ndarray]:
        """The stress components (:attr:`components`) of the field ``u`` at the points
        ``x``."""
        raise NotImplementedError

    def on_axis(self, p: np.ndarray) -> np.ndarray:
        """The nodes (columns of ``p``) whose first component the kinematics fixes."""
        return np.zeros(0, int)

    def pressure(self, p: float) -> LinearForm:
        """A uniform pressure ``p`` (positive pushes into the body): ``−∫ p n·v dΓ``."""

        @LinearForm
        def form(v, w):
            return -p * dot(w.n, v) * self.weight(w.x)

        return form

    def traction(self, t) -> LinearForm:
        """A uniform traction vector ``t`` (force per unit area): ``∫ t·v dΓ``."""
        t0, t1 = float(t[0]), float(t[1])

        @LinearForm
        def form(v, w):
            return (t0 * v[0] + t1 * v[1]) * self.weight(w.x)

        return form

    def ring_mass(self) -> BilinearForm:
        """``∫ φ_i φ_j dΓ`` on the first component: the boundary mass matrix whose row sums
        are :meth:`ring`'s measures (the consistent traction recovery inverts it)."""

        @BilinearForm
        def form(u, v, w):
            return u[0] * v[0] * self.weight(w.x)

        return form

    def ring(self) -> LinearForm:
        """``∫ φ dΓ`` on the first component: each node's tributary measure (length; ring
        area in axisymmetry), the load a uniform unit pressure puts on it."""

        @LinearForm
        def form(v, w):
            return v[0] * self.weight(w.x)

        return form


@dataclass(frozen=True)
class PlaneStrain(Law):
    """Plane strain per unit thickness: ``σ = λ tr(ε) I + 2μ ε`` on the in-plane strain,
    ``σ_zz = λ tr(ε) = ν (σ_xx + σ_yy)``.

    Quadrature: 2 × 2 Gauss points (``intorder = 2``), which integrate the Q1 stiffness
    exactly on parallelograms (its integrand has degree 2 in each reference coordinate
    there) and is the usual full integration of a bilinear quadrilateral otherwise."""

    name: ClassVar[str] = "plane_strain"
    modes: ClassVar[tuple[str, ...]] = ("x", "y", "rz")
    components: ClassVar[tuple[str, ...]] = ("xx", "yy", "xy", "zz")
    intorder: ClassVar[int] = 2

    def weight(self, x):
        return 1.0

    def stiffness(self) -> BilinearForm:
        return linear_elasticity(*self.lame)

    def rectangles(self, p: np.ndarray, t: np.ndarray):
        """The Q1 element matrices of :meth:`stiffness` on the quadrilaterals ``t`` (4 × E
        vertex indices into the points ``p``) that are axis-aligned rectangles, in closed
        form: ``(which, Ke)``, the indices of those elements and their ``(len(which), 8,
        8)`` matrices, local dofs ``(u_x, u_y)`` of vertex 0, then of vertex 1, … (the
        order of ``ElementVector(ElementQuad1())``).

        On a rectangle of sides ``a × b`` the shape function of the vertex at signs
        ``(s, u)`` from the centre is ``(1 + s ξ)(1 + u η)/4``, so ``∂N/∂x = s (1 + u η) /
        (2a)`` and ``∂N/∂y = u (1 + s ξ) / (2b)``, and ``dA = ab/4 dξ dη``; the 2 × 2 Gauss
        rule the basis uses integrates these products exactly, so the matrices equal
        scikit-fem's to round-off (``tests/test_fem_rectangles.py``), at a fraction of the
        cost of its generic assembly. A vertex set is a rectangle when its ``x`` take two
        values, its ``y`` two, and it has one vertex at each pairing (bit for bit: as
        ``MeshQuad.init_tensor`` makes them)."""
        x, y = p[0][t], p[1][t]  # (4, E)
        x0, x1, y0, y1 = x.min(0), x.max(0), y.min(0), y.max(0)
        sx, sy = x == x1, y == y1
        corner = (1 << (2 * sx + sy)).sum(axis=0)  # 15: one vertex at each corner
        rect = ((corner == 15) & ((x == x0) | sx).all(0) & ((y == y0) | sy).all(0)
                & (x1 > x0) & (y1 > y0))
        which = np.flatnonzero(rect)
        ratio = ((y1 - y0) / (x1 - x0))[which, None, None]  # b / a
        # the vertex order (which corner each vertex is): a few orders, often one per mesh
        order = ((2 * sx + sy)[:, which] << (2 * np.arange(4))[:, None]).sum(axis=0)
        codes = np.unique(order)
        Ke = np.empty((which.size, 8, 8))
        for code in codes:
            at = slice(None) if codes.size == 1 else np.flatnonzero(order == code)
            X, Y, Z = self._q1_parts((code >> (2 * np.arange(4))) & 3)
            part = np.multiply(ratio[at], X)
            part += Y / ratio[at]
            part += Z
            Ke[at] = part
        return which, Ke

    def _q1_parts(self, corner: np.ndarray):
        """``(X, Y, Z)``, 8 × 8 each, with the element matrix of a rectangle of sides ``a ×
        b`` equal to ``(b/a) X + (a/b) Y + Z``, for the vertex order ``corner`` (``2·[x at
        the larger x] + [y at the larger y]`` per vertex)."""
        s = np.where(corner >= 2, 1.0, -1.0)
        u = np.where(corner & 1, 1.0, -1.0)
        g = np.array([-1.0, 1.0]) / np.sqrt(3.0)
        xi, eta = np.repeat(g, 2)[:, None], np.tile(g, 2)[:, None]  # (gauss, 1)
        hx = s * (1.0 + u * eta) / 2.0  # a ∂N/∂x at each gauss point and vertex
        hy = u * (1.0 + s * xi) / 2.0  # b ∂N/∂y
        xx, yy, xy = hx.T @ hx / 4.0, hy.T @ hy / 4.0, hx.T @ hy / 4.0  # dA = ab/4 dξ dη
        lam, mu = self.lame
        X, Y, Z = (np.zeros((4, 2, 4, 2)) for _ in range(3))
        X[:, 0, :, 0], X[:, 1, :, 1] = (lam + 2 * mu) * xx, mu * xx
        Y[:, 0, :, 0], Y[:, 1, :, 1] = mu * yy, (lam + 2 * mu) * yy
        Z[:, 0, :, 1] = lam * xy + mu * xy.T
        Z[:, 1, :, 0] = Z[:, 0, :, 1].T
        return X.reshape(8, 8), Y.reshape(8, 8), Z.reshape(8, 8)

    def stress(self, u, x) -> dict[str, np.ndarray]:
        lam, mu = self.lame
        e = sym_grad(u)
        s = linear_stress(lam, mu)(e)
        return dict(xx=s[0, 0], yy=s[1, 1], xy=s[0, 1], zz=lam * (e[0, 0] + e[1, 1]))


@dataclass(frozen=True)
class Axisymmetric(Law):
    """Axisymmetric ``(r, z)``: the strain has the fourth component ``ε_θθ = u_r / r``, so
    ``σ : ε(v)`` gains ``σ_θθ v_r / r`` and the trace includes ``ε_θθ``; the measure is
    ``2π r dr dz``. The only rigid motion is the axial translation ``z``; ``u_r = 0`` on the
    axis ``r = 0``. Stress components ``xx, yy, xy`` (that is ``rr, zz, rz``) and the hoop
    ``tt``.

    Quadrature: 3 × 3 Gauss points (``intorder = 4``): the hoop term ``u_r v_r / r`` of the
    r-weighted integrand is not a polynomial, and the finer rule keeps its error well below
    the discretisation error near the axis."""

    name: ClassVar[str] = "axisymmetric"
    modes: ClassVar[tuple[str, ...]] = ("z",)
    components: ClassVar[tuple[str, ...]] = ("xx", "yy", "xy", "tt")

    def weight(self, x):
        return 2.0 * np.pi * x[0]

    @staticmethod
    def strain(u, r) -> np.ndarray:
        """The 3 × 3 strain ``[[ε_rr, ε_rz, 0], [ε_zr, ε_zz, 0], [0, 0, u_r / r]]``."""
        e, hoop = sym_grad(u), u[0] / r
        z = 0.0 * hoop
        return np.array([[e[0, 0], e[0, 1], z], [e[1, 0], e[1, 1], z], [z, z, hoop]])

    def stiffness(self) -> BilinearForm:
        C = linear_stress(*self.lame)

        @BilinearForm
        def axisymmetric(u, v, w):
            r = w.x[0]
            return ddot(C(self.strain(u, r)), self.strain(v, r)) * self.weight(w.x)

        return axisymmetric

    def stress(self, u, x) -> dict[str, np.ndarray]:
        s = linear_stress(*self.lame)(self.strain(u, x[0]))
        return dict(xx=s[0, 0], yy=s[1, 1], xy=s[0, 1], tt=s[2, 2])

    def on_axis(self, p: np.ndarray) -> np.ndarray:
        scale = np.ptp(p[0]) or 1.0
        return np.flatnonzero(np.abs(p[0]) < 1e-12 * scale)


#: the laws by name (``Body.kind``)
LAWS: dict[str, type[Law]] = {law.name: law for law in (PlaneStrain, Axisymmetric)}


def law_of(kind: str, E: float, nu: float) -> Law:
    """The law named ``kind`` (a key of :data:`LAWS`) for the material ``(E, nu)``."""
    if kind not in LAWS:
        raise InputError(f"kind: expected one of {tuple(LAWS)}, got {kind!r}")
    return LAWS[kind](E, nu)


def stress_functionals(law: Law) -> dict[str, Functional]:
    """Functionals integrating each stress component of the field ``w['u']`` over an
    element (unweighted area), for element-average recovery with ``Functional.elemental``;
    ``"area"`` integrates 1."""
    out = {c: Functional(lambda w, c=c: law.stress(w["u"], w.x)[c]) for c in law.components}
    out["area"] = Functional(lambda w: 1.0 + 0.0 * w.x[0])
    return out

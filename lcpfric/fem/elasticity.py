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

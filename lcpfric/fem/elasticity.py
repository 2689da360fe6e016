"""Weak forms of small-strain linear elasticity: plane strain and axisymmetric.

Each material law is a closure that returns a scikit-fem form, in scikit-fem's own
vocabulary (``sym_grad``, ``ddot``, ``trace``, ``w.x``), after ``skfem.models.elasticity``.
The stiffness of the paper's eq. (12) is the bilinear form below; its load vector (15) is
made of the surface forms :func:`pressure` and :func:`traction`.

Coordinates: plane strain ``(x, y)`` per unit thickness; axisymmetric ``(r, z) = (x[0],
x[1])`` with the hoop strain ``ε_θθ = u_r / r`` and the weight ``2π r``, so that forms
integrate over the whole ring and nodal forces are total ring forces.
"""

from __future__ import annotations

import numpy as np
from skfem import BilinearForm, Functional, LinearForm
from skfem.helpers import ddot, dot, sym_grad, trace

__all__ = ["KINDS", "lame", "stiffness_form", "pressure", "traction", "stress_functionals"]

KINDS = ("plane_strain", "axisymmetric")


def lame(E: float, nu: float) -> tuple[float, float]:
    """Lamé parameters ``(λ, μ)`` of Young's modulus ``E`` and Poisson's ratio ``nu``."""
    return E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu))


def _weight(kind: str, x):
    return 2.0 * np.pi * x[0] if kind == "axisymmetric" else 1.0


def stiffness_form(E: float, nu: float, kind: str) -> BilinearForm:
    """The bilinear form ``∫ σ(u) : ε(v) dV`` of eq. (12).

    Plane strain: ``σ = λ tr(ε) I + 2μ ε`` on the in-plane strain. Axisymmetric: the strain
    has the fourth component ``ε_θθ = u_r / r``, so ``σ : ε(v)`` gains ``σ_θθ v_r / r`` and
    the trace includes ``ε_θθ``; the measure is ``2π r dr dz``.
    """
    lam, mu = lame(E, nu)
    if kind == "plane_strain":

        @BilinearForm
        def plane(u, v, w):
            eu, ev = sym_grad(u), sym_grad(v)
            return 2.0 * mu * ddot(eu, ev) + lam * trace(eu) * trace(ev)

        return plane

    @BilinearForm
    def axisym(u, v, w):
        r = w.x[0]
        eu, ev = sym_grad(u), sym_grad(v)
        hu, hv = u[0] / r, v[0] / r
        tu, tv = trace(eu) + hu, trace(ev) + hv
        return (2.0 * mu * (ddot(eu, ev) + hu * hv) + lam * tu * tv) * 2.0 * np.pi * r

    return axisym


def pressure(p: float, kind: str) -> LinearForm:
    """A uniform pressure ``p`` (positive pushes into the body): ``−∫ p n·v dΓ``."""

    @LinearForm
    def form(v, w):
        return -p * dot(w.n, v) * _weight(kind, w.x)

    return form


def traction(t, kind: str) -> LinearForm:
    """A uniform traction vector ``t`` (force per unit area): ``∫ t·v dΓ``."""
    t0, t1 = float(t[0]), float(t[1])

    @LinearForm
    def form(v, w):
        return (t0 * v[0] + t1 * v[1]) * _weight(kind, w.x)

    return form


def stress_functionals(E: float, nu: float, kind: str) -> dict[str, Functional]:
    """Functionals integrating each stress component of the field ``w['u']`` over an
    element (unweighted area), for element-average recovery with ``Functional.elemental``.

    Components: ``xx, yy, xy`` and ``zz`` (plane strain: ``ν(σ_xx + σ_yy)``) or ``tt``
    (axisymmetric: the hoop stress ``σ_θθ``); in axisymmetric ``xx, yy, xy`` read
    ``rr, zz, rz``.
    """
    lam, mu = lame(E, nu)

    def parts(w):
        e = sym_grad(w["u"])
        h = w["u"][0] / w.x[0] if kind == "axisymmetric" else 0.0 * e[0, 0]
        tr = trace(e) + h
        return e, h, tr

    def comp(which):
        @Functional
        def f(w):
            e, h, tr = parts(w)
            if which == "xx":
                return lam * tr + 2 * mu * e[0, 0]
            if which == "yy":
                return lam * tr + 2 * mu * e[1, 1]
            if which == "xy":
                return 2 * mu * e[0, 1]
            return lam * tr + 2 * mu * h  # σ_zz (plane strain, h = 0) or σ_θθ

        return f

    last = "tt" if kind == "axisymmetric" else "zz"
    out = {c: comp(c) for c in ("xx", "yy", "xy")}
    out[last] = comp(last)
    out["area"] = Functional(lambda w: 1.0 + 0.0 * w.x[0])
    return out

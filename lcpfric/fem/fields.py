"""Field recovery from a contact state: displacements, stresses, contact tractions, VTU.

From a :class:`~lcpfric.problem.ContactState` (total contact forces ``P``, ``S_T``, accumulated
rigid motion ``q``) at load factor ``λ``, each body's displacement is the restrained solve
under the external load ``F₀ + λ ΔF`` and its contact forces ``J^k Λ``, plus ``α q``
(:meth:`Condensed.displacement`, eq. (16)–(18), (22)). Stresses are element averages of
the stress at the quadrature points. Nodal contact forces are exact; the tractions they
stand for are recovered by :func:`tractions` in one of two ways:

* ``"lumped"`` (the default): the pair force divided by the contactor node's tributary
  *measure* ``∫ φ dΓ`` over the contact face (the law's :meth:`~lcpfric.fem.elasticity.Law.ring`:
  half the length of each adjacent contact facet in plane strain, force per unit thickness /
  length = stress; ``∫ 2πr φ ds`` in axisymmetry, total ring force / area = stress). A
  uniform traction comes back exactly on any mesh, and the nodal conditions ``P ≥ 0``,
  ``|S_T| ≤ μP`` hold node by node for the tractions too; a linearly varying traction is
  off by O(h) where the spacing changes.
* ``"consistent"``: the L2 projection ``t = M⁻¹ f`` with ``M = ∫ φ_i φ_j dΓ`` the contact
  face's mass matrix (:attr:`PairGeometry.mass <lcpfric.fem.PairGeometry>`): exact for every
  traction that is linear on each facet, on any mesh and in axisymmetry. ``M⁻¹`` amplifies
  node-to-node oscillation of the nodal forces (a coarse mesh under a concentrated load),
  and ``|q| ≤ μp`` need not hold at the ends of a slip zone.

The model and the loads come from :meth:`ContactModel.build
<lcpfric.fem.ContactModel.build>`: ``built.recover(state)`` and ``built.export_vtu(fields,
prefix)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla

from ..errors import InputError
from .condense import condense
from .elasticity import stress_functionals

__all__ = ["BodyField", "RegionTraction", "Fields", "RECOVERIES", "tractions", "recover",
           "export_vtu"]

RECOVERIES = ("lumped", "consistent")


@dataclass(frozen=True)
class BodyField:
    """Nodal displacement ``u`` (nnodes, 2) and element-average stresses (``xx, yy, xy``
    and ``zz`` or the hoop ``tt``; axisymmetric ``xx, yy, xy`` are ``rr, zz, rz``)."""

    u: np.ndarray
    stress: dict


@dataclass(frozen=True)
class RegionTraction:
    """Per contactor node of one region: position ``x``, forces ``P``, ``S_T`` and the
    tractions ``pressure`` and ``shear`` (the same signs as ``P`` and ``S_T``) recovered by
    ``recovery`` (:func:`tractions`)."""

    name: str
    x: np.ndarray
    P: np.ndarray
    S_T: np.ndarray
    pressure: np.ndarray
    shear: np.ndarray
    recovery: str = "lumped"


@dataclass(frozen=True)
class Fields:
    bodies: dict
    regions: list
    load: float


def element_stress(body, u: np.ndarray) -> dict:
    """Element averages of each stress component (``body.law.components``) of the
    displacement vector ``u``."""
    fs = stress_functionals(body.law)
    uh = body.basis.interpolate(u)
    area = fs.pop("area").elemental(body.basis, u=uh)
    return {c: f.elemental(body.basis, u=uh) / area for c, f in fs.items()}


def tractions(region, *forces: np.ndarray, recovery: str = "lumped") -> list[np.ndarray]:
    """The tractions of nodal ``forces`` (each one value per contactor node of ``region``, a
    :class:`~lcpfric.fem.PairGeometry`, in its order) by ``recovery`` (module docstring).

    >>> import numpy as np
    >>> from lcpfric import fem
    >>> x = fem.graded(3.0, 0.1, 1.5)                     # a graded contact face
    >>> lower, upper = fem.block(x, [-1.0, 0.0]), fem.block(x, [0.0, 1.0])
    >>> model = fem.ContactModel([fem.Body("up", upper, 1.0, 0.3, rigid=("x", "y", "rz")),
    ...                           fem.Body("low", lower, 1.0, 0.3,
    ...                                    supports=[fem.Support("bottom", "xy")])],
    ...                          [fem.ContactPair("up", "bottom", "low", "top")])
    >>> region = model.regions[0]
    >>> t = 2.0 + 0.5 * region.x[:, 0]                    # linear along the face
    >>> f = region.mass @ t                               # its nodal forces
    >>> for how in fem.RECOVERIES:
    ...     (back,) = fem.tractions(region, f, recovery=how)
    ...     print(how, np.abs(back - t).max() < 1e-12)
    lumped False
    consistent True
    """
    if recovery == "lumped":
        return [np.asarray(f) / region.measure for f in forces]
    if recovery == "consistent":
        lu = spla.splu(region.mass)
        return [lu.solve(np.asarray(f, dtype=float)) for f in forces]
    raise InputError(f"recovery: must be one of {RECOVERIES}, got {recovery!r}")


def recover(model, state, loading, load: float | None = None, *,
            recovery: str = "lumped") -> Fields:
    """The fields of every body of ``model`` (a :class:`~lcpfric.fem.ContactModel`) at
    ``state`` (a :class:`~lcpfric.problem.ContactState`) under ``loading`` (a
    :class:`~lcpfric.fem.Loading`); ``load`` defaults to ``state.load``; the contact
    tractions by ``recovery`` (:func:`tractions`). Normally called as
    :meth:`Built.recover <lcpfric.fem.Built.recover>`."""
    if recovery not in RECOVERIES:
        raise InputError(f"recovery: must be one of {RECOVERIES}, got {recovery!r}")
    lam = state.load if load is None else float(load)
    Lam = np.concatenate([state.P, state.S_T])
    out = {}
    for nm, body in model.bodies.items():
        f = loading.external(nm, lam)
        if nm in model.condensed:
            sl = model.rigid_slices.get(nm)
            q = state.q[sl] if sl is not None else np.zeros(0)
            u = model.condensed[nm].displacement(f, model.J[nm] @ Lam, q)
        else:  # a body with no contact: nothing condensed, solve it whole
            u = condense(body, []).displacement(f, np.zeros(0), np.zeros(len(body.rigid)))
        out[nm] = BodyField(u=u[body.dofs], stress=element_stress(body, u))
    regions, s = [], 0
    for name, r in zip(model.region_names, model.regions, strict=True):
        sl = slice(s, s + r.a.size)
        P, S = np.asarray(state.P[sl]), np.asarray(state.S_T[sl])
        regions.append(RegionTraction(name, r.x, P, S, *tractions(r, P, S, recovery=recovery),
                                      recovery=recovery))
        s += r.a.size
    return Fields(bodies=out, regions=regions, load=lam)


def export_vtu(model, fields: Fields, prefix: str) -> list[str]:
    """Write one ``<prefix>_<body>.vtu`` per body of ``model`` (meshio) with the
    displacement as point data and the stresses as cell data; returns the file names."""
    import meshio

    files = []
    for nm, bf in fields.bodies.items():
        m = model.bodies[nm].mesh
        pts = np.column_stack([m.p.T, np.zeros(m.p.shape[1])])
        disp = np.column_stack([bf.u, np.zeros(len(bf.u))])
        cell_data = {f"stress_{c}": [v] for c, v in bf.stress.items()}
        fn = f"{prefix}_{nm}.vtu"
        meshio.write(fn, meshio.Mesh(pts, [("quad", m.t.T)], point_data={"u": disp},
                                     cell_data=cell_data))
        files.append(fn)
    return files


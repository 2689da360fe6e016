"""Field recovery from a contact state: displacements, stresses, contact tractions, VTU.

From a :class:`~lcpfric.problem.ContactState` (total contact forces ``P``, ``S_T``, accumulated
rigid motion ``q``) at load factor ``λ``, each body's displacement is the restrained solve
under the external load ``F₀ + λ ΔF`` and its contact forces ``J^k Λ``, plus ``α q``
(:meth:`Condensed.displacement`, eq. (16)–(18), (22)). Stresses are element averages of
the stress at the quadrature points. Contact tractions are the pair forces divided by the
contactor node's tributary *measure* ``∫ φ dΓ`` over the contact face (the law's
:meth:`~lcpfric.fem.elasticity.Law.ring`): half the length of each adjacent contact facet
in plane strain (force per unit thickness / length = stress), ``∫ 2πr φ ds`` in axisymmetry
(total ring force / area = stress), which is the nodal force a uniform unit pressure puts
on the node, so a uniform contact pressure is recovered exactly. Nodal forces are exact;
the traction is the usual lumped estimate, second-order accurate where the traction is
smooth and poorer at a contact edge.

The model and the loads come from :meth:`ContactModel.build
<lcpfric.fem.ContactModel.build>`: ``built.recover(state)`` and ``built.export_vtu(fields,
prefix)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .condense import condense
from .elasticity import stress_functionals

__all__ = ["BodyField", "RegionTraction", "Fields", "recover", "export_vtu"]


@dataclass(frozen=True)
class BodyField:
    """Nodal displacement ``u`` (nnodes, 2) and element-average stresses (``xx, yy, xy``
    and ``zz`` or the hoop ``tt``; axisymmetric ``xx, yy, xy`` are ``rr, zz, rz``)."""

    u: np.ndarray
    stress: dict


@dataclass(frozen=True)
class RegionTraction:
    """Per contactor node of one region: position ``x``, forces ``P``, ``S_T`` and the
    tractions ``pressure = P / measure``, ``shear = S_T / measure``."""

    name: str
    x: np.ndarray
    P: np.ndarray
    S_T: np.ndarray
    pressure: np.ndarray
    shear: np.ndarray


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


def recover(model, state, loading, load: float | None = None) -> Fields:
    """The fields of every body of ``model`` (a :class:`~lcpfric.fem.ContactModel`) at
    ``state`` (a :class:`~lcpfric.problem.ContactState`) under ``loading`` (a
    :class:`~lcpfric.fem.Loading`); ``load`` defaults to ``state.load``. Normally called
    as :meth:`Built.recover <lcpfric.fem.Built.recover>`."""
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
        regions.append(RegionTraction(name, r.x, P, S, P / r.measure, S / r.measure))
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


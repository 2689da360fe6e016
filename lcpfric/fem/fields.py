"""Field recovery from a contact state: displacements, stresses, contact tractions, VTU.

From a :class:`~lcpfric.ContactState` (total contact forces ``P``, ``S_T``, accumulated
rigid motion ``q``) at load factor ``λ``, each body's displacement is the restrained solve
under the external load ``F₀ + λ ΔF`` and its contact forces ``J^k Λ``, plus ``α q``
(:meth:`Condensed.displacement`, eq. (16)–(18), (22)). Stresses are element averages of
the stress at the quadrature points. Contact tractions are the pair forces divided by the
contactor node's tributary *measure*: half the length of each adjacent contact facet in
plane strain (force per unit thickness / length = stress), the ring area ``∫2πr ds`` over
those half facets in axisymmetry (total ring force / area = stress). Nodal forces are
exact; the traction is the usual lumped estimate, second-order accurate where the
traction is smooth and poorer at a contact edge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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


def _body_load(model, patterns, name):
    f = np.zeros(model.bodies[name].ndof)
    for p in patterns:
        f += p.scale * model.bodies[name].load_vector(p.loads)[0]
    return f


def element_stress(body, u: np.ndarray) -> dict:
    """Element averages of each stress component (``body.law.components``) of the
    displacement vector ``u``."""
    fs = stress_functionals(body.law)
    uh = body.basis.interpolate(u)
    area = fs.pop("area").elemental(body.basis, u=uh)
    return {c: f.elemental(body.basis, u=uh) / area for c, f in fs.items()}


def recover(problem, state, load: float | None = None) -> Fields:
    """The fields of every body at ``state`` (a :class:`~lcpfric.ContactState`).

    ``problem`` must come from :meth:`ContactModel.problem` (it carries the model and the
    load patterns in ``meta``); ``load`` defaults to ``state.load``.
    """
    model = problem.meta["model"]
    lam = state.load if load is None else float(load)
    Lam = np.concatenate([state.P, state.S_T])
    out = {}
    for nm, body in model.bodies.items():
        f = _body_load(model, problem.meta["preload"], nm)
        f += lam * _body_load(model, problem.meta["scaled"], nm)
        if nm in model.condensed:
            c = model.condensed[nm]
            sl = model.rigid_slices.get(nm)
            q = state.q[sl] if sl is not None else np.zeros(0)
            u = c.displacement(f, model.J[nm] @ Lam, q)
        else:  # a body with no contact: nothing condensed, solve it whole
            from .condense import condense
            u = condense(body, []).displacement(f, np.zeros(0), np.zeros(len(body.rigid)))
        out[nm] = BodyField(u=u[body.dofs], stress=element_stress(body, u))
    regions, s = [], 0
    for i, r in enumerate(model.regions):
        sl = slice(s, s + r.a.size)
        P, S = np.asarray(state.P[sl]), np.asarray(state.S_T[sl])
        regions.append(RegionTraction(r.pair.name or f"region{i}", r.x, P, S,
                                      P / r.measure, S / r.measure))
        s += r.a.size
    return Fields(bodies=out, regions=regions, load=lam)


def export_vtu(problem, fields: Fields, prefix: str) -> list[str]:
    """Write one ``<prefix>_<body>.vtu`` per body (meshio) with the displacement as point
    data and the stresses as cell data; returns the file names."""
    import meshio

    model, files = problem.meta["model"], []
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


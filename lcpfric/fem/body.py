"""An elastic body: mesh, material law, supports, loads and rigid-body unknowns.

A :class:`Body` is a scikit-fem quadrilateral mesh with named boundaries, ``E``, ``nu`` and
``kind`` (``"plane_strain"`` or ``"axisymmetric"``), which picks the material law once
(:attr:`Body.law`, a :class:`~lcpfric.fem.elasticity.PlaneStrain` or
:class:`~lcpfric.fem.elasticity.Axisymmetric`). Its displacement is vector Q1 (bilinear
on each quadrilateral) unless ``element`` says otherwise.

Supports fix displacement components on named boundaries or nodes. Rigid-body unknowns
(``rigid``) are the motions of a body that is not fully restrained: ``"x"``, ``"y"``,
``"rz"`` (rotation about ``rigid_center``) in plane strain, ``"z"`` in axisymmetry (the only
rigid motion of an axisymmetric body). Their meaning, following the paper's eq. (19) and
(22): the body rides on a *carrier* that moves by ``q`` along the declared modes; every
constrained component (the supports, and a statically determinate restraint that
:meth:`Body.restraint` adds for the motions the supports leave free) is attached to the
carrier, so the displacement is ``u = u_def + α q`` with ``u_def = 0`` on the constrained
components. A support therefore holds the body against the ground only along motions that
are *not* declared rigid. Loads can act on the body (surface pressure, traction, nodal
forces) or on the carrier (:class:`RigidForce`, a generalized force on one mode).

In axisymmetry the radial component is fixed on the axis (``r = 0``) automatically.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp
from skfem import Basis, ElementQuad1, ElementVector, FacetBasis, Mesh, asm
from skfem.assembly import Dofs

from ..errors import InputError, ModelError
from .elasticity import Law, law_of

__all__ = ["Body", "Support", "Pressure", "Traction", "NodalForce", "RigidForce"]

_COMP = {"x": 0, "y": 1, "r": 0, "z": 1}


@dataclass(frozen=True)
class Support:
    """Fixed components (``"x"``, ``"y"``, ``"xy"``; ``"r"``, ``"z"``, ``"rz"``) on a named
    boundary or on an array of node indices."""

    where: str | tuple
    components: str = "xy"


@dataclass(frozen=True)
class Pressure:
    """Uniform pressure ``p`` on a named boundary of body ``body`` (positive pushes in)."""

    body: str
    boundary: str
    p: float


@dataclass(frozen=True)
class Traction:
    """Uniform traction vector (force per unit area) on a named boundary."""

    body: str
    boundary: str
    t: tuple[float, float]


@dataclass(frozen=True)
class NodalForce:
    """A force ``f = (f_x, f_y)`` on each of ``nodes`` (axisymmetric: total ring force)."""

    body: str
    nodes: tuple
    f: tuple[float, float]


@dataclass(frozen=True)
class RigidForce:
    """A generalized force on the carrier of body ``body`` along its rigid mode ``mode``
    (a force for a translation, a moment for ``"rz"``)."""

    body: str
    mode: str
    value: float


def _q1(element) -> bool:
    """Whether ``element`` is the default vector Q1 (whose rectangles come in closed form)."""
    return (type(element) is ElementVector and type(element.elem) is ElementQuad1
            and element.dim == 2)


def _describe(modes: tuple[str, ...], coef: np.ndarray) -> str:
    names = {"x": "translation along x", "y": "translation along y", "rz": "rotation in-plane",
             "z": "translation along the axis z"}
    c = coef / np.abs(coef).max()
    parts = [f"{c[j]:+.3g}·({names[modes[j]]})" for j in range(len(modes)) if abs(c[j]) > 1e-9]
    return " ".join(parts) if len(parts) > 1 else names[modes[int(np.abs(c).argmax())]]


@dataclass(frozen=True, eq=False)
class Body:
    """A linear elastic body (eq. (11)–(15)); see the module docstring.

    Parameters
    ----------
    name : str
    mesh : skfem.Mesh with named boundaries
    E, nu : float
    kind : ``"plane_strain"`` or ``"axisymmetric"``
    supports : sequence of :class:`Support`
    rigid : sequence of mode names (rigid-body unknowns ``q`` of this body)
    rigid_center : point of the ``"rz"`` rotation (default: the mesh centroid)
    """

    name: str
    mesh: Mesh
    E: float
    nu: float
    kind: str = "plane_strain"
    supports: tuple = ()
    rigid: tuple = ()
    rigid_center: tuple | None = None
    element: object = field(default_factory=lambda: ElementVector(ElementQuad1()))

    def __post_init__(self):
        modes = self.law.modes  # the law is chosen (and E, nu checked) here, once
        bad = [m for m in self.rigid if m not in modes]
        if bad:
            raise InputError(f"rigid: {bad} not rigid modes of a {self.kind} body "
                             f"(allowed: {modes})")
        object.__setattr__(self, "supports", tuple(self.supports))
        object.__setattr__(self, "rigid", tuple(self.rigid))

    @cached_property
    def law(self) -> Law:
        """The material law of ``kind`` (:mod:`lcpfric.fem.elasticity`)."""
        return law_of(self.kind, self.E, self.nu)

    # ------------------------------------------------------------------ assembly
    @cached_property
    def basis(self) -> Basis:
        """The element basis, with the law's quadrature (:attr:`Law.intorder`)."""
        return Basis(self.mesh, self.element, intorder=self.law.intorder, dofs=self.dof_map)

    @cached_property
    def dof_map(self) -> Dofs:
        """The global numbering of the element's dofs (``skfem.Dofs``, the one :attr:`basis`
        uses; made without a quadrature)."""
        return Dofs(self.mesh, self.element)

    @property
    def ndof(self) -> int:
        return self.dof_map.N

    def node_dofs(self, nodes) -> np.ndarray:
        """``(len(nodes), 2)`` dof indices of the two components at ``nodes``, in order."""
        d = self.dof_map.get_vertex_dofs(np.asarray(nodes, int)).nodal
        return np.column_stack([d["u^1"], d["u^2"]])

    @cached_property
    def dofs(self) -> np.ndarray:
        """``(nnodes, 2)``: the dofs of every node (:meth:`node_dofs` of all nodes)."""
        return self.node_dofs(np.arange(self.mesh.nvertices))

    @cached_property
    def K(self):
        """The stiffness matrix of eq. (12) (sparse CSR, no supports applied).

        With the default element, the elements that are axis-aligned rectangles (every
        element of a tensor-grid mesh) come in closed form (:meth:`Law.rectangles
        <lcpfric.fem.elasticity.Law.rectangles>`) and scikit-fem assembles the others: the
        same matrix to round-off, in about a quarter of the time (19 551 rectangles, 40 000
        dofs: 0.046 s against 0.17 for scikit-fem's generic assembly, ``tests/bench_fem.py``)."""
        t = self.mesh.t
        which, Ke = ((np.zeros(0, int), None) if not _q1(self.element)
                     else self.law.rectangles(self.mesh.p, t))
        if which.size == 0:
            return asm(self.law.stiffness(), self.basis).tocsr()
        dofs = self.dof_map.element_dofs[:, which]  # (8, E'): the element's local order
        rows = np.broadcast_to(dofs.T[:, :, None], Ke.shape).ravel()
        cols = np.broadcast_to(dofs.T[:, None, :], Ke.shape).ravel()
        K = sp.coo_matrix((Ke.ravel(), (rows, cols)), shape=(self.ndof,) * 2).tocsr()
        if which.size < t.shape[1]:
            rest = np.setdiff1d(np.arange(t.shape[1]), which)
            K = K + asm(self.law.stiffness(), Basis(self.mesh, self.element,
                                                     intorder=self.law.intorder,
                                                     elements=rest, dofs=self.dof_map)).tocsr()
        return K

    def boundary_facets(self, name: str) -> np.ndarray:
        b = self.mesh.boundaries or {}
        if name not in b:
            raise InputError(f"body {self.name!r}: no boundary named {name!r} "
                             f"(has {sorted(b)})")
        return b[name]

    def boundary_nodes(self, name: str) -> np.ndarray:
        return np.unique(self.mesh.facets[:, self.boundary_facets(name)])

    def facet_basis(self, name: str) -> FacetBasis:
        """The body's basis on the facets of boundary ``name`` (outward normals ``w.n``),
        made once per boundary (on the body's :attr:`dof_map`, without the dof locations:
        each was about 7 ms of Example 1's build at refine 10)."""
        made = self.__dict__.setdefault("_facet_bases", {})
        if name not in made:
            made[name] = FacetBasis(self.mesh, self.element, facets=self.boundary_facets(name),
                                    dofs=self.dof_map, disable_doflocs=True)
        return made[name]

    def boundary_integral(self, form, name: str) -> np.ndarray:
        """``(nnodes, 2)``: the linear ``form`` assembled on boundary ``name``, per node."""
        return asm(form, self.facet_basis(name))[self.dofs]

    def load_vector(self, loads) -> tuple[np.ndarray, np.ndarray]:
        """``(f, g)``: the nodal load vector of eq. (15) from this body's loads in ``loads``,
        and the generalized forces on its carrier (one per rigid mode)."""
        f, g = np.zeros(self.ndof), np.zeros(len(self.rigid))
        for ld in loads:
            if ld.body != self.name:
                continue
            if isinstance(ld, (Pressure, Traction)):
                form = (self.law.pressure(ld.p) if isinstance(ld, Pressure)
                        else self.law.traction(ld.t))
                f += asm(form, self.facet_basis(ld.boundary))
            elif isinstance(ld, NodalForce):
                d = self.node_dofs(np.atleast_1d(ld.nodes))
                np.add.at(f, d[:, 0], ld.f[0])
                np.add.at(f, d[:, 1], ld.f[1])
            elif isinstance(ld, RigidForce):
                if ld.mode not in self.rigid:
                    raise InputError(f"RigidForce: body {self.name!r} has no rigid unknown "
                                     f"{ld.mode!r} (declared: {self.rigid})")
                g[self.rigid.index(ld.mode)] += ld.value
            else:
                raise InputError(f"loads: unknown load type {type(ld).__name__}")
        return f, g

    # ------------------------------------------------------------------ rigid motions
    def rigid_field(self, modes) -> np.ndarray:
        """``(ndof, len(modes))``: the nodal displacement of a unit motion along each mode."""
        p = self.mesh.p
        xc = (np.mean(p, axis=1) if self.rigid_center is None
              else np.asarray(self.rigid_center, float))
        R = np.zeros((self.ndof, len(modes)))
        d = self.dofs
        for j, m in enumerate(modes):
            if m == "rz":
                R[d[:, 0], j], R[d[:, 1], j] = -(p[1] - xc[1]), p[0] - xc[0]
            else:
                R[d[:, _COMP[m]], j] = 1.0
        return R

    def supported_dofs(self) -> np.ndarray:
        """Dofs fixed by the supports (and, in axisymmetry, ``u_r`` on the axis)."""
        out = []
        for s in self.supports:
            nodes = (self.boundary_nodes(s.where) if isinstance(s.where, str)
                     else np.atleast_1d(np.asarray(s.where, int)))
            comps = sorted({_COMP[c] for c in s.components if c in _COMP})
            if not comps:
                raise InputError(f"Support.components: {s.components!r} names no component")
            out.append(self.node_dofs(nodes)[:, comps].ravel())
        axis = self.law.on_axis(self.mesh.p)
        if axis.size:
            out.append(self.dofs[axis, 0])
        return np.unique(np.concatenate(out)) if out else np.zeros(0, int)

    def restraint(self, avoid=()) -> tuple[np.ndarray, np.ndarray]:
        """The constrained dofs and the rigid field ``α`` (eq. (22)) of the declared modes.

        Rigid motions the supports leave free must be declared in ``rigid`` (else
        :class:`ModelError` naming the motion); each gets one more constrained component,
        chosen greedily among nodes far apart (avoiding the nodes ``avoid``, normally the
        contact nodes), so that the added restraint is statically determinate.
        """
        modes = self.law.modes
        R = self.rigid_field(modes)
        D = list(self.supported_dofs())
        sv = np.linalg.svd(R[D], compute_uv=False) if D else np.zeros(0)
        rank = int(np.sum(sv > 1e-10 * max(1.0, sv.max(initial=0.0))))
        if rank < len(modes):
            _, _, vt = np.linalg.svd(R[D] if D else np.zeros((1, len(modes))))
            free = vt[rank:]  # coefficients (on ``modes``) of the unrestrained motions
            declared = np.array([[1.0 if m == d else 0.0 for m in modes] for d in self.rigid])
            if declared.size == 0:
                raise ModelError(f"body {self.name!r} is free to move rigidly: "
                                 f"{_describe(modes, free[0])} is not restrained; add a "
                                 "support or declare it a rigid-body unknown (`rigid=`)")
            for v in free:
                c, *_ = np.linalg.lstsq(declared.T, v, rcond=None)
                if np.linalg.norm(declared.T @ c - v) > 1e-8:
                    raise ModelError(f"body {self.name!r}: {_describe(modes, v)} is "
                                     f"neither supported nor among the rigid unknowns "
                                     f"{self.rigid} (a rotation about another point? "
                                     "set `rigid_center`)")
            D = self._add_determinate(R, D, rank, set(np.asarray(avoid, int).tolist()))
        return np.unique(np.asarray(D, int)), self.rigid_field(self.rigid)

    def _add_determinate(self, R, D, rank, avoid):
        p = self.mesh.p
        nodes = np.array([n for n in range(p.shape[1]) if n not in avoid] or range(p.shape[1]))
        order = [nodes[np.argmax(np.linalg.norm(p[:, nodes] - p.mean(1)[:, None], axis=0))]]
        order.append(nodes[np.argmax(np.linalg.norm(p[:, nodes] - p[:, [order[0]]], axis=0))])
        for n in list(order) + list(nodes):
            for dof in self.dofs[n]:
                if dof in D:
                    continue
                trial = R[D + [dof]]
                sv = np.linalg.svd(trial, compute_uv=False)
                if np.sum(sv > 1e-10 * sv.max()) > rank:
                    D, rank = D + [int(dof)], rank + 1
                    if rank == R.shape[1]:
                        return D
        raise ModelError(f"body {self.name!r}: could not find a determinate restraint")

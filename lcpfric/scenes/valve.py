"""Example 2 of the paper: a valve, its split conical cotter and the spring retainer.

Three axisymmetric bodies (paper §4, Example 2; docs/formulation.md §7): the valve stem,
pressed upward through the cotter by the retainer, on which two valve springs push. Units
are mm, N and MPa (E = 206 GPa is ``206e3``). The coordinates are ``(r, z)``, z along the
stem toward its tip; the springs push the retainer toward the tip.

**The geometry is representative, not the paper's drawing.** The paper's Fig. 11 and 12
are not in its text, so every dimension below is a typical one for the valve train of a
small (125–250 cm³) motorcycle engine, chosen by us:

* valve stem Ø 5.5 mm with one cotter groove 1.6 mm long and 0.6 mm deep (a square groove
  as for multi-groove keepers; single-bead keepers have a rounded one);
* cotter (valve keeper, collet) 8.2 mm long, bore Ø 5.5 mm, one bead 1.2 mm long and
  0.45 mm high in the groove (clearance 0.15 mm at the groove bottom and 0.4 mm under the
  bead), the bore above the bead relieved by 0.1 mm, outer cone of half-angle 7° (the
  common keeper taper; the other standard is 10°) from Ø 7.1 mm at its lower end;
* retainer: the matching cone over 6.6 mm, hub to Ø 11 mm, spring flange to Ø 25 mm and
  2 mm thick; the inner spring seats on it at r = 7.5 mm (point d), the outer at
  r = 11 mm (point e);
* springs (:data:`SPRINGS`): installed (valve closed) 60 N and 140 N, rates 10 and
  22 N/mm, lift 7.5 mm: 135 N and 305 N at full lift.

The paper's data are used as given: E = 206 GPa, ν = 0.3, μ = 0.3 on every region; the
valve's point a (the stem's lower end on the axis, 5 mm below the cotter) fixed axially;
cotter and retainer held only by contact, each with its rigid axial translation as
unknown (the paper: "allowed to have rigid body motions in the z direction").

Three potential contact regions (:data:`REGIONS`), all closed and unstressed before the
springs act (zero initial gap):

1. ``valve-cotter 1``: the bead's upper face on the groove's upper flank (radial);
2. ``valve-cotter 2``: the cotter's bore below the bead on the stem (cylindrical);
3. ``cotter-retainer``: the cone.

**Matched nodes on the cone.** Every body is cut from one grid (:func:`lcpfric.fem.columns`)
of column lines, vertical or slanted (the cone is the line ``r = r₀ + z tan 7°``), and rows
common to all three; a node lies at the same fraction between two lines at a row's height.
So where two bodies share a line (the cone, the bore, the flank) their nodes are the same
points, and node-to-node pairing matches them exactly (zero offset, zero gap). ``refine = N``
splits every row and every column interval into ``N``.

Default mesh: 10, 14 and 23 contact nodes in regions 1, 2 and 3 (the paper's counts);
412 quadrilaterals in the valve, 132 in the cotter, 92 in the retainer (the paper: 105, 133,
86). A tensor-product grid carries each contact face's node spacing through its whole body:
the flank's ten nodes over 0.45 mm run down the stem's outer layer, hence the valve's count.

The cotter is modelled as a full ring, as the paper does: a split cotter has two halves
with gaps between them and carries no hoop stress, so a ring overstates its stiffness
against the cone's squeeze; the comparison with the paper is therefore qualitative.

The history is the valve's lift ``s`` (mm), the load parameter: the spring forces are
``F₀ + k s`` (:data:`SPRINGS`), not proportional to one another (60:140 installed, 135:305
at full lift) but both affine in ``s``, so the load is ``F₀ + s ΔF`` with one direction;
any cam profile ``s(t)`` gives the same states at the same ``s`` (the problem is
rate-independent), so the history is the sequence of the lift's extremes: closed (A),
full lift (B), closed (C), full lift (D), … . The installed forces are applied in one
increment: with every gap zero and the bodies unstressed, the LCP of a proportional load
from the virgin state is positively homogeneous, so its path from zero to ``F₀`` is
radial (the statuses do not change) and one solve is exact (a test steps it instead and
finds the same state).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import fem
from ..errors import InputError
from ..problem import ContactProblem
from ..stepping import LoadHistory

__all__ = ["ValveScene", "valve_cotter", "GEOMETRY", "SPRINGS", "LIFT", "REGIONS", "POINTS",
           "PAPER"]

#: Representative dimensions in mm (module docstring; not the paper's drawing).
GEOMETRY = dict(
    stem_radius=2.75, groove=(4.6, 6.2), groove_radius=2.15,  # groove z-range, bottom r
    cotter=(0.0, 8.2), bead=(5.0, 6.2), bead_radius=2.30, relief=0.10,
    cone_radius=3.55, cone_angle=7.0,  # cone r at the cotter's lower end, half-angle (°)
    retainer=(1.0, 7.6), hub_radius=5.5, flange=(5.6, 7.6), flange_radius=12.5,
    d=7.5, e=11.0,  # radii of the inner and the outer spring's seat
    stem=(-5.0, 9.5),
)
#: The two valve springs (representative): installed force (N) and rate (N/mm).
SPRINGS = dict(inner=dict(preload=60.0, rate=10.0), outer=dict(preload=140.0, rate=22.0))
#: Full lift (mm).
LIFT = 7.5
#: The contact regions in the problem's order (module docstring).
REGIONS = ("valve-cotter 1", "valve-cotter 2", "cotter-retainer")
#: The load points: A closed, B full lift, C closed, D full lift, …, one per half cycle (after
#: H: P8, P9, …).
POINTS = ("A", "B", "C", "D", "E", "F", "G", "H")
#: What the paper reports (§4, Example 2): its contact node counts and the increments it
#: took on loading (A → B), unloading (B → C) and reloading (C → D).
PAPER = dict(nodes=(10, 14, 23), quads=(105, 133, 86), increments=(6, 15, 24))

# elements per row band of the default grid, the bands between the heights of GEOMETRY
# from the cotter's lower end up (module docstring), and the column fractions
_ROW_COUNTS = (2, 11, 1, 2, 2, 6, 2, 2)
_CORE = (0.0, 0.35, 0.6, 0.8, 1.0)  # the stem's core column, finer toward its surface
_COLS = (_CORE, 1, 9, 1, 3, 2, 2, 3, 1)


@dataclass(frozen=True, eq=False)
class ValveScene:
    """The problem (installed spring forces as preload, the lift as load pattern), its
    history in the lift (mm), the FE model and what describes the mesh.

    ``regions``: region name → its nodes' indices in the problem's node order;
    ``x``: each contact node's ``(r, z)`` (mm; the contactor's node); ``measure``: its ring
    area (mm², traction = force / measure); ``quads``: elements per body;
    ``springs(s)``: the two spring forces at lift ``s``.
    """

    problem: ContactProblem
    history: LoadHistory
    built: fem.Built
    regions: dict
    x: np.ndarray
    measure: np.ndarray
    quads: dict
    params: dict

    def springs(self, s) -> dict[str, float]:
        """The inner and outer spring force (N) at lift ``s`` (mm)."""
        return {k: v["preload"] + v["rate"] * s for k, v in self.params["springs"].items()}


def _grid(g: dict, refine: int):
    """Column lines, fractions and rows of the default grid, refined."""
    tan = math.tan(math.radians(g["cone_angle"]))
    r0 = g["cone_radius"] - g["cotter"][0] * tan
    lines = [0.0, g["groove_radius"], g["bead_radius"], g["stem_radius"],
             g["stem_radius"] + g["relief"], lambda z: r0 + z * tan, g["hub_radius"], g["d"],
             g["e"], g["flange_radius"]]
    fr = [fem.split(np.linspace(0, 1, c + 1) if isinstance(c, int) else c, refine)
          for c in _COLS]
    z0, z1 = g["stem"]
    levels = sorted({g["cotter"][0], g["retainer"][0], g["groove"][0], g["bead"][0],
                     g["flange"][0], g["groove"][1], g["retainer"][1], g["cotter"][1], z1})
    if len(levels) != len(_ROW_COUNTS) + 1 or g["bead"][1] != g["groove"][1]:
        raise InputError("GEOMETRY: the grid needs nine distinct heights and the bead's top "
                         "on the groove's upper flank")
    below = -fem.graded(-z0, 0.5 * 1.3, 1.3)[::-1]  # from the cotter's spacing down to a
    rows = np.concatenate([below[:-1]] + [np.linspace(a, b, n + 1)[:-1] for a, b, n in
                                          zip(levels[:-1], levels[1:], _ROW_COUNTS,
                                              strict=True)] + [[z1]])
    return lines, fr, fem.split(rows, refine)


def _tag(mesh, faces: dict, tol: float = 1e-7):
    """Name boundary facets by a predicate on their midpoints ``(r, z)``."""
    return mesh.with_boundaries({k: (lambda x, f=f: f(x[0], x[1], tol)) for k, f in
                                 faces.items()})


def valve_cotter(*, refine: int = 1, cycles: int = 2, mu: float = 0.3, E: float = 206e3,
                 nu: float = 0.3, lift: float = LIFT, springs: dict | None = None,
                 name: str = "valve") -> ValveScene:
    """Build Example 2 (see the module docstring for every dimension and choice).

    Parameters
    ----------
    refine : int ≥ 1
        Every row and column interval of the grid split into ``refine`` parts
        (``9 N + 1``, ``13 N + 1`` and ``22 N + 1`` contact nodes).
    cycles : int ≥ 1
        Lift cycles: the history is ``0 → lift → 0`` repeated (A, B, C, D, …).
    mu, E, nu : friction coefficient (every region) and material of all bodies (MPa).
    lift : full lift (mm).
    springs : ``{"inner": {"preload": N, "rate": N/mm}, "outer": …}`` (default
        :data:`SPRINGS`).
    """
    if not (isinstance(refine, int | np.integer) and refine >= 1):
        raise InputError(f"refine: must be an integer ≥ 1, got {refine!r}")
    if not (isinstance(cycles, int | np.integer) and cycles >= 1):
        raise InputError(f"cycles: must be an integer ≥ 1, got {cycles!r}")
    if not (np.isfinite(mu) and mu >= 0):
        raise InputError(f"mu: must be finite and ≥ 0, got {mu!r}")
    for nm, v in dict(E=E, lift=lift).items():
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{nm}: must be finite and > 0, got {v!r}")
    sp = SPRINGS if springs is None else springs
    if set(sp) != {"inner", "outer"} or any(
            not (np.isfinite(v.get("preload", np.nan)) and np.isfinite(v.get("rate", np.nan))
                 and v["preload"] > 0 and v["rate"] >= 0) for v in sp.values()):
        raise InputError(f"springs: need inner and outer, each with preload > 0 and rate ≥ 0, "
                         f"got {sp!r}")
    g = GEOMETRY
    lines, fr, rows = _grid(g, int(refine))
    Rs, Rg, Rb = g["stem_radius"], g["groove_radius"], g["bead_radius"]
    cone = lines[5]
    zs, zg, zc, zb, zr, zf = g["stem"], g["groove"], g["cotter"], g["bead"], g["retainer"], \
        g["flange"]
    stem = fem.columns(lines, fr, rows, [
        (0, *zs), (1, zs[0], zg[0]), (1, zg[1], zs[1]), (2, zs[0], zg[0]), (2, zg[1], zs[1])])
    cotter = fem.columns(lines, fr, rows, [
        (2, *zb), (3, zc[0], zb[1]), (4, *zc)])
    retainer = fem.columns(lines, fr, rows, [(5, *zr)] + [(j, *zf) for j in (6, 7, 8)])

    stem = _tag(stem, {
        "flank": lambda r, z, t: (np.abs(z - zg[1]) < t) & (r > Rg - t) & (r < Rs + t),
        "surface": lambda r, z, t: (np.abs(r - Rs) < t) & (z > zc[0] - t) & (z < zg[0] + t),
        "bottom": lambda r, z, t: np.abs(z - zs[0]) < t})
    cotter = _tag(cotter, {
        "bead": lambda r, z, t: (np.abs(z - zb[1]) < t) & (r > Rb - t) & (r < Rs + t),
        "bore": lambda r, z, t: (np.abs(r - Rs) < t) & (z < zg[0] + t),
        "cone": lambda r, z, t: np.abs(r - cone(z)) < t})
    retainer = _tag(retainer, {
        "cone": lambda r, z, t: np.abs(r - cone(z)) < t,
        "underside": lambda r, z, t: (np.abs(z - zf[0]) < t)})
    a_node = int(np.flatnonzero((np.abs(stem.p[0]) < 1e-9)
                                & (np.abs(stem.p[1] - zs[0]) < 1e-9))[0])

    def node(m, r, z):
        return int(np.argmin(np.hypot(m.p[0] - r, m.p[1] - z)))

    d, e = node(retainer, g["d"], zf[0]), node(retainer, g["e"], zf[0])
    kind = "axisymmetric"
    bodies = [fem.Body("valve", stem, E, nu, kind=kind, supports=[fem.Support((a_node,), "z")]),
              fem.Body("cotter", cotter, E, nu, kind=kind, rigid=("z",)),
              fem.Body("retainer", retainer, E, nu, kind=kind, rigid=("z",))]
    pairs = [fem.ContactPair("cotter", "bead", "valve", "flank", mu, name=REGIONS[0]),
             fem.ContactPair("cotter", "bore", "valve", "surface", mu, name=REGIONS[1]),
             fem.ContactPair("retainer", "cone", "cotter", "cone", mu, name=REGIONS[2])]
    model = fem.ContactModel(bodies, pairs)

    def at(nd, f):
        return fem.NodalForce("retainer", (nd,), (0.0, f))

    pre = fem.LoadPattern([at(d, sp["inner"]["preload"]), at(e, sp["outer"]["preload"])],
                          name="installed")
    rate = fem.LoadPattern([at(d, sp["inner"]["rate"]), at(e, sp["outer"]["rate"])],
                           name="lift")
    built = model.build(preload=pre, scaled=rate, name=name)
    quads = {b.name: int(b.mesh.t.shape[1]) for b in bodies}
    return ValveScene(
        problem=built.problem, history=LoadHistory([0.0, lift, 0.0], cycles=int(cycles)),
        built=built, regions=dict(built.regions),
        x=np.vstack([r.x for r in model.regions]), measure=built.measure, quads=quads,
        params=dict(refine=int(refine), cycles=int(cycles), mu=mu, E=E, nu=nu, lift=lift,
                    springs={k: dict(v) for k, v in sp.items()}, a=a_node, d=d, e=e))


# ----------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class ValveResult:
    """A followed history of the scene.

    ``points``: load point name (:data:`POINTS`: A closed, B full lift, C closed, …) → its
    step's index in ``path.steps`` (A: the installation, each next one a segment's end);
    ``increments``: steps per segment (the stepper's increments: loading A → B, unloading
    B → C, reloading C → D, …); ``time``: the backend's solve time (s).
    """

    scene: ValveScene
    path: object
    points: dict
    increments: tuple[int, ...]
    time: float

    def at(self, point: str):
        """The :class:`~lcpfric.stepping.Step` at load point ``point``."""
        return self.path.steps[self.points[point]]

    def tractions(self, point: str, recovery: str = "lumped") -> dict[str, tuple]:
        """Per region, ``(s, p, q)`` at ``point``: the nodes' coordinate along the face
        (:func:`coordinate`, mm), the contact pressure and the shear traction (MPa) on the
        contactor along increasing ``s`` (:func:`lcpfric.fem.tractions`)."""
        st = self.at(point)
        out = {}
        for geo, (name, idx) in zip(self.scene.built.model.regions,
                                    self.scene.regions.items(), strict=True):
            s, sign = coordinate(geo)
            p, q = fem.tractions(geo, st.P[idx], sign * st.S_T[idx], recovery=recovery)
            out[name] = (s, p, q)
        return out


def coordinate(region) -> tuple[np.ndarray, float]:
    """A contact region's nodes' coordinate along its face (mm) and the sign that turns a
    force along the pair tangent ``t`` into one along increasing coordinate: ``r`` on a
    radial face (region 1), ``z`` on a cylinder or a cone (regions 2 and 3)."""
    t = region.t[0]
    axis = 0 if abs(t[0]) > abs(t[1]) else 1
    return region.x[:, axis], float(np.sign(t[axis]))


def summarize(scene: ValveScene, path) -> ValveResult:
    """The load points and increments of ``path`` (a :func:`~lcpfric.stepping.follow` of
    ``scene``)."""
    n = len(path.history.segments)
    ends = [max(i for i, s in enumerate(path.steps) if s.segment == j) for j in range(n)
            if any(s.segment == j for s in path.steps)]
    names = POINTS + tuple(f"P{j}" for j in range(len(POINTS), n + 1))
    points = {names[0]: 0} | {names[j + 1]: i for j, i in enumerate(ends)}
    return ValveResult(scene=scene, path=path, points=points,
                       increments=tuple(sum(1 for s in path.steps if s.segment == j)
                                        for j in range(n)),
                       time=float(sum(s.solve_time for s in path.steps)))


def run(scene: ValveScene, backend="lemke", *, tol: float = 1e-10, **native) -> ValveResult:
    """Follow the scene's history with ``backend``, the stepper choosing every increment
    (from 1 % of each segment, the paper's first trial; one BLAS thread)."""
    from ..stepping import follow

    path = follow(scene.problem, scene.history, backend, tol=tol, blas_threads=1, **native)
    return summarize(scene, path)

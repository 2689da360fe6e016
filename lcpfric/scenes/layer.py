"""Example 1 of the paper: an elastic layer on a half-plane under a periodic tangential force.

The layer (thickness ``a``) is pressed on the half-plane by a uniform pressure ``P₀`` and
loaded by a concentrated tangential force ``Q = λ P₀ a`` (direction +x) on its top at
``x = 0``; λ goes ``0 → λ₁ (A) → −λ₁ (B) → λ₁ (C)`` (paper §4, Fig. 7; docs/formulation.md §6),
with Comninou & Barber (1983) as the closed-form reference for an infinite layer.

Modelling choices, and why:

* **Both bodies are finite elements** (plane strain Q1, :mod:`lcpfric.fem`). The half-plane
  is a large block (half-width and depth ``block·a``), fixed on its bottom and held in x
  on its sides. Its closed-form surface compliance (Flamant) would remove the block's
  truncation but not the layer's, would pair a point-force influence function with the
  layer's lumped nodal forces (a different discretisation on each side of the interface)
  and would bypass the FE pipeline the paper itself used; the block's truncation error is
  measured instead (``studies/layer_convergence.py``) and is negligible at the default size.
* **Truncation by the far field.** The infinite configuration at λ = 0 is a uniform state:
  ``σ_yy = −P₀`` everywhere, ``ε_xx = 0``, hence ``σ_xx = −ν/(1 − ν) P₀`` (plane strain) in
  both bodies and no interface shear. The truncated model carries exactly these tractions on
  its cut boundaries: the pressure ``ν/(1 − ν) P₀`` on the layer's two ends and ``P₀`` on the
  half-plane's top beyond the layer (what the rest of the layer presses on it), and the block's
  side rollers and fixed bottom are compatible with ``u_x = 0``. So at λ = 0 the model is
  the infinite solution itself (uniform ``P₀``, zero shear, to round-off) and only the
  perturbation due to ``Q``, which decays away from ``x = 0``, sees the truncation. Free
  layer ends instead carry a corner singularity with shear near ``μp`` that slips
  spuriously as λ grows.
* **Rigid-body unknowns** ``x, y, rz`` (about the point of load, ``(0, a)``): the layer is
  held only by contact and friction, as in the paper; its global equilibrium is part of the
  LCP (eq. (35)–(36)).
* **Mesh** (matching nodes on the interface, :func:`lcpfric.fem.pair_nodes`): spacing
  ``a/4`` on ``|x| ≤ 2a`` (where the slip zones lie, C&B: 0.4a … 1.44a) growing
  geometrically to the layer's ends at ``±half_length·a``, 38 intervals in all; two element
  rows through the layer; the half-plane block shares the interface nodes and grows from the
  interface spacing by 1.3 per element outward and downward. ``refine = N`` splits every
  interval of the layer into ``N`` (meshes nested on the interface), so the interface has
  ``38 N + 1`` contact nodes (39 by default, as in the paper), and starts the block's grading
  from the refined spacing (its element count grows like ``N log N``, not ``N²``). The paper's
  element counts (72 + 128) cannot both hold on tensor-product grids with node-to-node
  pairing (72 is not a multiple of 38 columns); this mesh has 76 quads in the layer and, with
  the larger block that bounds the truncation error, 936 in the half-plane.
* **Layer length** ``±16a`` and block ``80a`` by default. The truncation error decays only
  algebraically: the net force ``Q`` passes into the half-plane, whose surface strain falls
  off like ``1/|x|``, and the sticking layer follows it out to its ends. At 153 contact nodes
  the first-slip λ moves by −0.7 % from ``±16a`` to ``±8a`` but by only +0.07 % to ``±32a``
  (``studies/results/layer_convergence.md``); at ``±8a`` and 381 nodes the layer's end node
  even slips first (λ ≈ 1.55), an artefact of the cut that ``±16a`` removes.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass

import numpy as np

from .. import fem
from ..errors import InputError
from ..layout import NodeStatus
from ..problem import ContactProblem
from ..stepping import LoadHistory

__all__ = ["LayerScene", "LayerResult", "layer", "run", "summarize", "reload_threshold",
           "slip_zones", "reference", "LAMBDA1", "PAPER", "COMNINOU_BARBER", "DEPENDS",
           "POINTS", "SEGMENTS"]

LAMBDA1 = 2.353  # paper §4, Example 1
#: Published values for λ₁ = 2.353 (the paper's own FE results, §4 Example 1), λ in units of
#: P₀a and x in a; the paper found no slip on reloading to λ₁. :func:`reference` says which
#: of them apply to a history of another amplitude.
PAPER = dict(first_slip=2.054, zone_A=(-1.5, -0.5), back_slip=-2.057, zone_B=(0.5, 1.5),
             reload_threshold=3.051)
#: Comninou & Barber (1983), the closed form for an infinite layer, as the paper quotes it.
COMNINOU_BARBER = dict(first_slip=2.03, zone_A=(-1.4445, -0.4), zone_B=(0.4039, 1.4391),
                       reload_threshold=3.1)
#: What each reference depends on: the history's amplitude λ₁ (``"lambda1"``: a value
#: holds at λ₁ = 2.353 only), nothing but reaching it on loading (``"reached"``), nothing
#: (``"none"``: the threshold is a property of the layer, not of one history).
DEPENDS = dict(first_slip="reached", zone_A="lambda1", back_slip="lambda1", zone_B="lambda1",
               reload_threshold="none")


def reference(source: dict, key: str, lambda1: float):
    """What ``source`` (:data:`PAPER` or :data:`COMNINOU_BARBER`) says about ``key`` for
    the history ``0 → λ₁ → −λ₁ → λ₁`` with ``λ₁ = lambda1``, or None where it says nothing
    that applies: the slip zones and the back-slip onset hold at λ₁ = 2.353 only, the first
    slip wherever loading reaches it, the reload threshold always; ``"reload_slip"`` is
    ``"none"`` below the source's threshold and ``"slips"`` above it."""
    if key == "reload_slip":
        return "none" if lambda1 < source["reload_threshold"] else "slips"
    if key not in source:
        return None
    v, rule = source[key], DEPENDS[key]
    if rule == "lambda1" and not math.isclose(lambda1, LAMBDA1, rel_tol=1e-9):
        return None
    if rule == "reached" and lambda1 < v:
        return None
    return v


_ZONE, _H, _OUTER, _GROWTH = 2.0, 0.25, 11, 1.3  # in units of a; see the module docstring


@dataclass(frozen=True, eq=False)
class LayerScene:
    """The problem, its load history, the first increment and what describes the model.

    ``x`` is the contact nodes' position in units of ``a`` (the pair order of ``problem``),
    ``measure`` their tributary length (traction = force / measure); ``built`` is the FE
    model and loading the problem came from (``built.recover(state)``: the displacement and
    stress fields of a state, :mod:`lcpfric.fem.fields`).
    """

    problem: ContactProblem
    history: LoadHistory
    first_increment: float
    a: float
    P0: float
    mu: float
    x: np.ndarray
    measure: np.ndarray
    quads: tuple[int, int]
    params: dict
    built: fem.Built


def _outer_growth(length: float, h: float, n: int) -> float:
    """The growth g with ``h g + h g² + … + h gⁿ = length`` (g = 1 when ``n h ≥ length``):
    the one positive root of that polynomial (its coefficients change sign once)."""
    if n * h >= length:
        return 1.0
    roots = np.roots(np.r_[np.full(n, h), -length])  # h gⁿ + … + h g − length
    return float(max(r.real for r in roots if abs(r.imag) < 1e-9 and r.real > 0))


def _grids(half_length: float, block: float, refine: int):
    """Coordinates in units of a: layer x, block x, layer y, block y (module docstring)."""
    g = _outer_growth(half_length - _ZONE, _H, _OUTER)
    out = _H * np.cumsum(g ** np.arange(1, _OUTER + 1))
    out *= (half_length - _ZONE) / out[-1]
    right = np.concatenate([np.linspace(0.0, _ZONE, int(round(_ZONE / _H)) + 1), _ZONE + out])
    x_layer = fem.split(np.concatenate([-right[:0:-1], right]), refine)
    last = x_layer[-1] - x_layer[-2]
    ext = half_length + fem.graded(block - half_length, last * _GROWTH, _GROWTH)[1:]
    x_block = np.concatenate([-ext[::-1], x_layer, ext])
    y_block = -fem.graded(block, _H / refine, _GROWTH)[::-1]
    return x_layer, x_block, np.linspace(0.0, 1.0, 2 * refine + 1), y_block


def layer(*, refine: int = 1, lambda1: float = LAMBDA1, mu: float = 0.5, E: float = 200000.0,
          nu: float = 0.3, a: float = 1.0, P0: float = 1.0, half_length: float = 16.0,
          block: float = 80.0, name: str = "layer", E_half: float | None = None) -> LayerScene:
    """Build Example 1 (see the module docstring for every modelling choice).

    Parameters
    ----------
    refine : int ≥ 1
        Every mesh interval is split into ``refine`` parts (``38·refine + 1`` contact nodes).
    lambda1 : float > 0
        The load amplitude λ₁ = Q₁/(P₀a) of the history ``0 → λ₁ → −λ₁ → λ₁``.
    mu, E, nu : friction coefficient and material of both bodies (paper: 0.5, 200000, 0.3).
    a, P0 : layer thickness and pressure (the results in units of ``a`` and ``P₀`` do not
        depend on them; defaults 1).
    half_length : the layer spans ``|x| ≤ half_length·a`` (> 2).
    block : the half-plane block's half-width and depth in units of ``a`` (> half_length).
    E_half : the half-plane's Young's modulus, when it differs from the layer's ``E``
        (default: ``E``, both bodies alike, as in the paper).

    Returns
    -------
    LayerScene
        ``problem`` (preload: the pressures; load pattern: ``Q`` per unit λ, eq. (56)),
        ``history`` and ``first_increment = 0.01 λ₁`` (the paper's), with the node positions.
    """
    if not (isinstance(refine, int | np.integer) and refine >= 1):
        raise InputError(f"refine: must be an integer ≥ 1, got {refine!r}")
    E_half = E if E_half is None else E_half
    for nm, v in dict(lambda1=lambda1, E=E, E_half=E_half, a=a, P0=P0).items():
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{nm}: must be finite and > 0, got {v!r}")
    if not (np.isfinite(mu) and mu >= 0):
        raise InputError(f"mu: must be finite and ≥ 0, got {mu!r}")
    if not (half_length > _ZONE and block > half_length):
        raise InputError(f"half_length, block: need {_ZONE} < half_length < block, got "
                         f"{half_length!r}, {block!r}")
    xl, xb, yl, yb = (a * s for s in _grids(half_length, block, int(refine)))
    m_layer = fem.block(xl, yl)
    m_half = fem.block(xb, yb)
    top = m_half.boundaries["top"]
    mid = m_half.p[0, m_half.facets[:, top]].mean(axis=0)
    inside = np.abs(mid) < half_length * a
    m_half = m_half.with_boundaries({"contact": top[inside], "outside": top[~inside]})
    lay = fem.Body("layer", m_layer, E, nu, rigid=("x", "y", "rz"), rigid_center=(0.0, a))
    half = fem.Body("half-plane", m_half, E_half, nu, supports=[
        fem.Support("bottom", "xy"), fem.Support("left", "x"), fem.Support("right", "x")])
    model = fem.ContactModel([lay, half], [
        fem.ContactPair("layer", "bottom", "half-plane", "contact", mu, name="interface")])
    side = nu / (1.0 - nu) * P0  # the infinite layer's σ_xx at λ = 0 (module docstring)
    preload = [fem.Pressure("layer", "top", P0), fem.Pressure("layer", "left", side),
               fem.Pressure("layer", "right", side), fem.Pressure("half-plane", "outside", P0)]
    tops = lay.boundary_nodes("top")
    load_node = int(tops[np.argmin(np.abs(m_layer.p[0, tops]))])
    Q = fem.LoadPattern([fem.NodalForce("layer", (load_node,), (P0 * a, 0.0))], name="Q")
    built = model.build(preload=preload, scaled=Q, name=name)
    region = model.regions[0]
    return LayerScene(
        problem=built.problem, history=LoadHistory([0.0, lambda1, -lambda1, lambda1]),
        first_increment=0.01 * lambda1, a=a, P0=P0, mu=mu, x=region.x[:, 0] / a,
        measure=region.measure, quads=(m_layer.t.shape[1], m_half.t.shape[1]),
        params=dict(refine=int(refine), lambda1=lambda1, mu=mu, E=E, nu=nu, a=a, P0=P0,
                    half_length=half_length, block=block), built=built)


# ----------------------------------------------------------------------------- results
Zone = tuple[float, float]


@dataclass(frozen=True, eq=False)
class LayerResult:
    """What the paper reports about one followed history (λ in units of ``P₀a``, x in ``a``).

    ``first_slip``: λ at which slip starts on loading; ``back_slip``: on unloading;
    ``reload_slip``: on reloading (None: no slip). ``zones_A/B/C``: the slip zones
    ``((x₁, x₂), …)`` in increasing x during the last step before A, B and C (empty: no
    slip), each as :func:`slip_zones` gives them.
    """

    scene: LayerScene
    path: object
    first_slip: float | None
    back_slip: float | None
    reload_slip: float | None
    zones_A: tuple[Zone, ...]
    zones_B: tuple[Zone, ...]
    zones_C: tuple[Zone, ...]
    steps: tuple[int, ...]
    time: float

    @property
    def lambda1(self) -> float:
        """The amplitude λ₁ of the history followed."""
        return float(self.path.history.knots[1])


def _slipping(step) -> np.ndarray:
    return np.array([s in (NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS) for s in step.status])


def _onset(path, seg: int) -> float | None:
    prev = None
    for s in path.steps:
        if s.segment == seg and _slipping(s).any():
            return prev.load if prev is not None else s.load - s.increment
        prev = s
    return None


def slip_zones(x: np.ndarray, status) -> tuple[Zone, ...]:
    """The slip zones of one step: each run of neighbouring nodes (in ``x``) that slip the
    same way, as ``(x₁, x₂)`` with each end midway between the run's outermost node and its
    neighbour that does not slip that way (so within half a spacing; an end node of the
    interface is its own end), in increasing x.

    >>> S, P, M = NodeStatus.STICK, NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS
    >>> slip_zones(np.arange(6.0), [S, P, P, S, M, S])
    ((0.5, 2.5), (3.5, 4.5))
    >>> slip_zones(np.arange(3.0), [S, S, S])
    ()
    """
    order = np.argsort(x)
    xs = np.asarray(x, dtype=float)[order]
    st = [status[i] for i in order]
    zones, i, n = [], 0, len(st)
    while i < n:
        if st[i] not in (NodeStatus.SLIP_PLUS, NodeStatus.SLIP_MINUS):
            i += 1
            continue
        j = i
        while j + 1 < n and st[j + 1] is st[i]:
            j += 1
        lo = 0.5 * (xs[i] + xs[i - 1]) if i > 0 else xs[i]
        hi = 0.5 * (xs[j] + xs[j + 1]) if j + 1 < n else xs[j]
        zones.append((float(lo), float(hi)))
        i = j + 1
    return tuple(zones)


def _zones(x: np.ndarray, path, seg: int) -> tuple[Zone, ...]:
    return slip_zones(x, [s for s in path.steps if s.segment == seg][-1].status)


def summarize(scene: LayerScene, path) -> LayerResult:
    """The paper's quantities of ``path`` (a :func:`~lcpfric.stepping.follow` of ``scene``)."""
    n = len(path.history.segments)
    return LayerResult(
        scene=scene, path=path, first_slip=_onset(path, 0), back_slip=_onset(path, 1),
        reload_slip=_onset(path, 2), zones_A=_zones(scene.x, path, 0),
        zones_B=_zones(scene.x, path, 1), zones_C=_zones(scene.x, path, 2),
        steps=tuple(sum(1 for s in path.steps if s.segment == j) for j in range(n)),
        time=float(sum(s.solve_time for s in path.steps)))


POINTS = ("A", "B", "C")
SEGMENTS = ("loading 0 → A", "unloading A → B", "reloading B → C")


def _one_blas_thread():
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # optional: without it BLAS keeps its own thread count
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def run(scene: LayerScene, backend="lemke", *, lambda1: float | None = None, tol=1e-10,
        cycles: int | str = 1, **native) -> LayerResult:
    """Follow the scene's history (or the same history with amplitude ``lambda1``);
    ``cycles``: how many times (``0 → λ₁ → −λ₁ → λ₁``, then ``→ −λ₁ → λ₁`` each time), or
    ``"steady"``: until the response settles (``follow(..., until="steady")``, at most 20)."""
    from ..stepping import follow

    lam = scene.params["lambda1"] if lambda1 is None else lambda1
    if not (np.isfinite(lam) and lam > 0):
        raise InputError(f"lambda1: must be finite and > 0, got {lambda1!r}")
    if not (cycles == "steady" or isinstance(cycles, int | np.integer) and cycles >= 1):
        raise InputError(f"cycles: must be an integer ≥ 1 or 'steady', got {cycles!r}")
    n = 1 if cycles == "steady" else int(cycles)
    hist = LoadHistory([0.0, lam, -lam, lam], cycles=n)
    until = "steady" if cycles == "steady" else None
    with _one_blas_thread():  # many small dense LUs: threads only cost on a busy machine
        path = follow(scene.problem, hist, backend, first_increment=0.01 * lam, tol=tol,
                      until=until, **native)
    return summarize(scene, path)


def reload_threshold(scene: LayerScene, backend="lemke", *, lo: float | None = None,
                     hi: float | None = None, rtol: float = 1e-4, **native):
    """The smallest λ₁ for which slip occurs on reloading, by bisection over λ₁ (each trial
    a whole history ``0 → λ₁ → −λ₁ → λ₁``). Returns ``(λ₁, trials)``, ``trials`` a list of
    ``(λ₁, slips on reloading)``.

    The bracket starts at ``lo`` (default the scene's λ₁, which must not slip on reloading)
    and ``hi`` (default ``1.5 lo``, raised toward the gross-sliding limit ``μ·(2·half_length)``
    until reloading slips).
    """
    limit = scene.mu * 2.0 * scene.params["half_length"]
    lo = scene.params["lambda1"] if lo is None else lo
    trials = []

    def slips(lam):
        res = run(scene, backend, lambda1=lam, **native)
        trials.append((lam, res.reload_slip is not None))
        return trials[-1][1]

    if slips(lo):
        raise InputError(f"lo: reloading already slips at λ₁ = {lo:g}; give a smaller lo")
    cap = 0.95 * limit
    hi = min(1.5 * lo if hi is None else hi, cap)
    while not slips(hi):
        if hi >= cap:
            raise InputError(f"no slip on reloading below 0.95 of the gross-sliding limit "
                             f"λ = {limit:g}")
        lo, hi = hi, min(1.5 * hi, cap)
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if slips(mid) else (mid, hi)
    return hi, trials

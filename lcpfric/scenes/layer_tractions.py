"""Example 1's interface tractions at A, B and C, and the committed mesh-converged ones.

:func:`tractions` recovers a followed history's contact pressure and shear at the ends of
its three segments; :func:`converged` reads the committed tractions of the paper's scene on
the mesh :data:`CONVERGED_REFINE` (``lcpfric/scenes/data/layer_converged.csv``), which the
report draws over a run's so that its discretisation error shows; :func:`write_converged`
makes that file again.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .layer import POINTS, LayerResult, layer, run

__all__ = ["Tractions", "tractions", "converged", "write_converged", "CONVERGED_REFINE"]

#: The mesh of the committed converged tractions (305 contact nodes; the halving of the spacing
#: that led to it, from 153 nodes, moved the first slip by 0.17 %,
#: studies/results/layer_convergence.md).
CONVERGED_REFINE = 8
_CONVERGED = os.path.join(os.path.dirname(__file__), "data", "layer_converged.csv")
_RECOVERIES = ("lumped", "consistent")


@dataclass(frozen=True, eq=False)
class Tractions:
    """The interface tractions at A, B and C of one history: ``p[j]`` the pressure and
    ``q[j]`` the shear the layer exerts on the half-plane (positive along ``Q``), both in
    units of P₀, at the nodes ``x`` (in a, increasing) at the load ``loads[j]`` (j = A, B,
    C), recovered from the nodal forces by ``recovery`` (:func:`lcpfric.fem.tractions`), on
    the mesh ``refine``."""

    refine: int
    loads: tuple[float, ...]
    x: np.ndarray
    p: np.ndarray
    q: np.ndarray
    recovery: str

    @property
    def nodes(self) -> int:
        return self.x.size


def _ends(path):
    return [[s for s in path.steps if s.segment == j][-1] for j in range(3)]


def tractions(result: LayerResult, recovery: str = "lumped") -> Tractions:
    """The tractions of ``result`` at A, B and C (:class:`Tractions`)."""
    from ..fem import tractions as recover

    sc = result.scene
    region = sc.built.model.regions[0]
    order = np.argsort(sc.x)
    p, q, loads = [], [], []
    for st in _ends(result.path):
        pj, sj = recover(region, st.P, st.S_T, recovery=recovery)
        p.append(pj[order] / sc.P0)
        q.append(-sj[order] / sc.P0)
        loads.append(float(st.load))
    return Tractions(refine=sc.params["refine"], loads=tuple(loads), x=sc.x[order],
                     p=np.array(p), q=np.array(q), recovery=recovery)


def _same_model(a: dict, b: dict) -> bool:
    keys = set(a) - {"refine"}
    return keys == set(b) - {"refine"} and all(math.isclose(a[k], b[k], rel_tol=1e-12)
                                               for k in keys)


def converged(params: dict, recovery: str = "lumped", path: str = _CONVERGED):
    """The committed tractions at A, B and C on the mesh :data:`CONVERGED_REFINE` of the
    scene with ``params`` (a :attr:`LayerScene.params`), or None when the committed ones
    are of another scene (another λ₁, μ, material or size); :func:`write_converged` made
    them (``tests/test_scene_layer.py`` checks that it still does)."""
    if recovery not in _RECOVERIES:
        raise InputError(f"recovery: must be one of {_RECOVERIES}, got {recovery!r}")
    with open(path, encoding="utf-8") as f:
        head = json.loads(f.readline().lstrip("# "))
    if not _same_model(head["params"], params):
        return None
    data = np.loadtxt(path, delimiter=",", skiprows=2)
    c = 1 + 6 * _RECOVERIES.index(recovery)
    return Tractions(refine=head["params"]["refine"], loads=tuple(head["loads"]),
                     x=data[:, 0], p=data[:, c:c + 6:2].T, q=data[:, c + 1:c + 6:2].T,
                     recovery=recovery)


def write_converged(path: str = _CONVERGED, refine: int = CONVERGED_REFINE, **params) -> str:
    """Follow the history on the mesh ``refine`` (the scene's other parameters from
    ``params``, default the paper's) with Lemke and write the tractions at A, B, C by both
    recoveries to ``path`` (what :func:`converged` reads). Returns ``path``."""
    res = run(layer(refine=refine, **params))
    cols, names = [None], ["x/a"]
    for how in _RECOVERIES:
        tr = tractions(res, how)
        cols[0] = tr.x
        for j, pt in enumerate(POINTS):
            cols += [tr.p[j], tr.q[j]]
            names += [f"p/P0 at {pt} ({how})", f"q/P0 at {pt} ({how})"]
    head = dict(params=res.scene.params, loads=tr.loads, nodes=int(tr.nodes),
                made_by="lcpfric.scenes.layer_tractions.write_converged (backend lemke)")
    with open(path, "w", encoding="utf-8") as f:
        f.write("# " + json.dumps(head) + "\n")
        f.write(",".join(names) + "\n")
        np.savetxt(f, np.column_stack(cols), delimiter=",", fmt="%.10g")
    return path

"""Quadrilateral meshes graded toward a contact, with named boundaries.

All meshes are ``skfem.MeshQuad`` tensor grids (``MeshQuad.init_tensor``). :func:`block`
tags ``left, right, bottom, top`` (``Mesh.with_boundaries``); a block may have its bottom
face bent to a profile (a cylinder pressed on a plane, the contact face of a valve seat) by
``Mesh.morphed``, in which case the tags follow the facets, not the coordinates.

:func:`columns` is the grid of several bodies that touch along straight lines, vertical or
slanted (a cone in axisymmetry): every body is cut from the same lines and rows, so where
two bodies share a line their nodes are the same points and node-to-node pairing matches
them exactly.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from skfem import MeshQuad

from ..errors import InputError

__all__ = ["graded", "refined_line", "split", "block", "columns"]


def graded(length: float, h0: float, growth: float = 1.2) -> np.ndarray:
    """Coordinates ``0 = s_0 < … < s_n = length`` whose first interval is ``h0`` and each next
    one ``growth`` times the last (the last interval is stretched to end at ``length``)."""
    if not (length > 0 and h0 > 0 and growth >= 1.0):
        raise InputError(f"graded: need length > 0, h0 > 0, growth ≥ 1 (got {length}, {h0}, "
                         f"{growth})")
    s, h = [0.0], h0
    while s[-1] + h < length * (1 - 1e-9):
        s.append(s[-1] + h)
        h *= growth
    if len(s) > 1 and length - s[-1] < 0.5 * h / growth:
        s.pop()  # merge a sliver into the last interval
    s.append(length)
    return np.array(s)


def refined_line(lo: float, hi: float, zone: float, h: float, growth: float = 1.2,
                 center: float = 0.0) -> np.ndarray:
    """Coordinates on ``[lo, hi]``: uniform spacing ``h`` on ``[center − zone, center +
    zone]`` (clipped to the interval), growing geometrically by ``growth`` outside it."""
    if not (lo < hi and zone > 0 and h > 0):
        raise InputError(f"refined_line: need lo < hi, zone > 0, h > 0 (got {lo}, {hi}, "
                         f"{zone}, {h})")
    z0, z1 = max(lo, center - zone), min(hi, center + zone)
    n = max(1, int(round((z1 - z0) / h)))
    mid = np.linspace(z0, z1, n + 1)
    right = z1 + graded(hi - z1, h * growth, growth)[1:] if hi > z1 else np.empty(0)
    left = z0 - graded(z0 - lo, h * growth, growth)[1:][::-1] if lo < z0 else np.empty(0)
    return np.concatenate([left, mid, right])


def split(s, n: int) -> np.ndarray:
    """Every interval of the coordinates ``s`` split into ``n`` equal parts (a refinement
    nested in ``s``).

    >>> split([0.0, 1.0, 3.0], 2).tolist()
    [0.0, 0.5, 1.0, 2.0, 3.0]
    """
    s = np.asarray(s, float)
    t = np.linspace(0.0, 1.0, int(n) + 1)[:-1]
    return np.concatenate([s[:-1, None] + t * np.diff(s)[:, None], s[-1:, None]], axis=None)


def block(x: np.ndarray, y: np.ndarray,
          bottom_profile: Callable[[np.ndarray], np.ndarray] | None = None) -> MeshQuad:
    """A tensor-product block on the coordinates ``x`` × ``y`` with boundaries ``left,
    right, bottom, top``.

    ``bottom_profile(x)``, when given, lifts the bottom face to ``y_min + profile(x)`` and
    blends the lift linearly to zero at the top face (so the elements stay valid as long as
    the profile is small compared with the height).
    """
    x, y = np.sort(np.asarray(x, float)), np.sort(np.asarray(y, float))
    m = MeshQuad.init_tensor(x, y)
    x0, x1, y0, y1 = x[0], x[-1], y[0], y[-1]
    tol = 1e-9 * max(x1 - x0, y1 - y0)
    m = m.with_boundaries({
        "left": lambda p: np.abs(p[0] - x0) < tol,
        "right": lambda p: np.abs(p[0] - x1) < tol,
        "bottom": lambda p: np.abs(p[1] - y0) < tol,
        "top": lambda p: np.abs(p[1] - y1) < tol,
    })
    if bottom_profile is None:
        return m

    def lifted(p):
        return p[1] + np.asarray(bottom_profile(p[0]), float) * (y1 - p[1]) / (y1 - y0)

    m = m.morphed(None, lifted)  # the same mesh and named boundaries, nodes moved
    if np.any(np.diff(np.sort(m.p[1][np.abs(m.p[0] - x0) < tol])) <= 0):
        raise InputError("bottom_profile: too large for the block height (elements fold)")
    return m


def columns(lines, fractions, rows, material) -> MeshQuad:
    """A quadrilateral mesh cut from a grid of column lines and rows.

    Parameters
    ----------
    lines : sequence of float or callable
        The column lines from left to right, each a constant ``x`` or a function ``x(y)``
        (vectorised; a straight slanted line is ``lambda y: x0 + y * slope``); at every
        height the lines must increase.
    fractions : sequence
        Per column (between lines ``j`` and ``j + 1``): the nodes' fractions of the column's
        width, increasing from 0 to 1, or an int ``n`` (``n`` equal parts).
    rows : array_like
        The rows' node heights ``y``, increasing.
    material : sequence of ``(j, y0, y1)``
        Where the body is: column ``j`` between heights ``y0`` and ``y1`` (each a row height).

    A node lies at ``x = l_j(y) + f (l_{j+1}(y) − l_j(y))`` for a fraction ``f`` of column
    ``j`` and a row height ``y``, so two meshes cut from the same lines, fractions and rows
    share the node positions on every line and row both use. The mesh has no named
    boundaries (``Mesh.with_boundaries`` tags them).
    """
    y = np.asarray(rows, float)
    if y.ndim != 1 or y.size < 2 or np.any(np.diff(y) <= 0):
        raise InputError("columns: rows must be at least two increasing heights")
    if len(fractions) != len(lines) - 1:
        raise InputError(f"columns: {len(lines)} lines make {len(lines) - 1} columns, got "
                         f"{len(fractions)} fraction lists")
    fr = []
    for j, f in enumerate(fractions):
        f = np.linspace(0.0, 1.0, int(f) + 1) if np.isscalar(f) else np.asarray(f, float)
        if f.size < 2 or f[0] != 0.0 or f[-1] != 1.0 or np.any(np.diff(f) <= 0):
            raise InputError(f"columns: fractions of column {j} must rise from 0 to 1")
        fr.append(f)
    xi = np.concatenate([[0.0]] + [j + f[1:] for j, f in enumerate(fr)])
    m = MeshQuad.init_tensor(xi, y)
    xs = [np.full_like(y, float(ln)) if np.isscalar(ln) else np.asarray(ln(y), float)
          for ln in lines]
    if np.any(np.diff(np.vstack(xs), axis=0) <= 0):
        raise InputError("columns: the lines must increase from left to right at every row")
    mid = m.p[:, m.t].mean(axis=1)  # element centres in (ξ, y)
    keep = np.zeros(m.t.shape[1], bool)
    for j, y0, y1 in material:
        keep |= (np.floor(mid[0]) == j) & (mid[1] > y0) & (mid[1] < y1)
    if not keep.any():
        raise InputError("columns: no element lies in the material given")
    m = m.restrict(np.flatnonzero(keep))
    j = np.minimum(np.floor(m.p[0]).astype(int), len(fr) - 1)
    f = m.p[0] - j
    yy = m.p[1]
    left = np.choose(j, [np.interp(yy, y, x) for x in xs[:-1]])
    right = np.choose(j, [np.interp(yy, y, x) for x in xs[1:]])
    return MeshQuad(np.vstack([left + f * (right - left), yy]), m.t)

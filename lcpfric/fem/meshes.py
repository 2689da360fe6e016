"""Quadrilateral meshes graded toward a contact, with named boundaries.

All meshes are ``skfem.MeshQuad`` tensor grids (``MeshQuad.init_tensor``) tagged
``left, right, bottom, top`` (``Mesh.with_boundaries``); a block may have its bottom face
bent to a profile (a cylinder pressed on a plane, the contact face of a valve seat) by
``Mesh.morphed``, in which case the tags follow the facets, not the coordinates.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from skfem import MeshQuad

from ..errors import InputError

__all__ = ["graded", "refined_line", "block"]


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

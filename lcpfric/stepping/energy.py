"""Frictional dissipation, slip and a wear indicator per step and node of a followed path.

Within a step of a sensitivity path the basis is fixed, so every contact force and every
displacement is linear in the load factor λ (and in pseudo-time). A node's slip increment
``Δs = slip_b − slip_a`` is then spread uniformly over the step, and its friction force
``S_T`` keeps one sign while it slips (``S_T = ∓μP`` with ``P ≥ 0``), so the integrals of
the step have closed forms, the trapezoidal rule on the step's two ends:

* dissipation ``∫ |S_T| |ds| = |Δs| (|S_T,a| + |S_T,b|) / 2`` (force × length; a sticking
  node has ``Δs = 0``, an open node ``S_T = 0``; ``|S_T| = μP`` while it slips, so this is
  ``∫ μ P |ds|``);
* wear ``∫ P |ds| = |Δs| (P_a + P_b) / 2`` (force × length), an Archard-type indicator:
  divided by the node's tributary measure (length in plane strain, where forces are per
  unit thickness; ring area ``∫ 2πr φ ds`` in axisymmetry, where forces are the ring's
  totals) it is ``∫ p |ds|``, pressure times slip, per unit contact area
  (:meth:`Energy.wear_per_area`).

These are exact on every sensitivity step. A path that continues from a state
(``follow(..., start=)``) begins with that state, a step of no increment. The preload step
starts from the unloaded state (zero forces and slip) and the fixed-increment strategy
solves each increment's end only; for them the same rule is exact when the statuses of the
step's end hold throughout it (a proportional preload with no initial gaps, say) and an
approximation otherwise.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .path import EventKind

__all__ = ["Energy", "energy"]


@dataclass(frozen=True, eq=False)
class Energy:
    """Per step (rows, in the path's order, the preload first) and node (columns).

    Attributes
    ----------
    dslip
        the step's slip increment ``Δs`` (length, signed as ``Step.slip``)
    dissipation
        the frictional work dissipated in the step, ``∫ |S_T| |ds|`` (force × length ≥ 0)
    wear
        ``∫ P |ds|`` over the step (force × length ≥ 0); :meth:`wear_per_area` divides it by
        the nodes' tributary measure
    """

    dslip: np.ndarray
    dissipation: np.ndarray
    wear: np.ndarray

    @property
    def accumulated_slip(self) -> np.ndarray:
        """``Σ |Δs|`` up to the end of each step (the slip path length, not the net slip)."""
        return np.cumsum(np.abs(self.dslip), axis=0)

    @property
    def total(self) -> np.ndarray:
        """Per step, the dissipation of all nodes."""
        return self.dissipation.sum(axis=1)

    def wear_per_area(self, measure) -> np.ndarray:
        """``∫ p |ds|`` per step and node: :attr:`wear` divided by each node's tributary
        ``measure`` (one value per node, > 0: e.g. ``Built.measure`` of an FE model)."""
        measure = np.asarray(measure, dtype=float)
        if measure.shape != (self.wear.shape[1],) or not np.all(measure > 0):
            raise InputError(f"measure: expected {self.wear.shape[1]} positive values, got "
                             f"shape {measure.shape}")
        return self.wear / measure

    def by_region(self, regions: Mapping[str, np.ndarray], of: str = "dissipation") -> dict:
        """Per step, the sum of ``of`` (``"dissipation"`` or ``"wear"``) over each region's
        nodes (``regions``: name → node indices, e.g. ``Built.regions``)."""
        if of not in ("dissipation", "wear"):
            raise InputError(f"of: must be 'dissipation' or 'wear', got {of!r}")
        values = getattr(self, of)
        return {name: values[:, np.asarray(nodes, dtype=int)].sum(axis=1)
                for name, nodes in regions.items()}


def energy(steps) -> Energy:
    """The :class:`Energy` of a path's ``steps`` (module docstring for the rules)."""
    P = np.array([s.P for s in steps], dtype=float)
    S = np.abs(np.array([s.S_T for s in steps], dtype=float))
    slip = np.array([s.slip for s in steps], dtype=float)
    # the state at each step's start: the unloaded body before a preload, the given state
    # itself before a path's START (no increment: that state's slip is another path's)
    cont = bool(steps) and steps[0].event.kind is EventKind.START

    def prev(a):
        return np.vstack([a[:1] if cont else np.zeros((1, a.shape[1])), a[:-1]])

    ds = slip - prev(slip)
    size = np.abs(ds)
    return Energy(dslip=ds, dissipation=0.5 * size * (S + prev(S)),
                  wear=0.5 * size * (P + prev(P)))

"""The cycles of a periodic load history and the steady response they settle into.

A history traversed several times (``LoadHistory(values, cycles=N)``) has the period
``T = times[-1] − times[0]`` in pseudo-time; cycle ``c`` holds the steps that end in
``(t₀ + cT, t₀ + (c + 1)T]`` (the first also holds the preload). :func:`cycles` gives, per
cycle, its dissipation, the net and the total slip of each node and the statuses of its
steps (:class:`Cycle`); :func:`steady_state` compares the states at the cycles' ends.

Cycle ``j`` *repeats* when the state at its end equals the state at the end of cycle
``j − 1``: the contact forces to ``rtol`` of the path's largest force and the gaps to
``rtol`` of its largest displacement (gap or slip); the accumulated slip is left out, since
it is what ratcheting changes. From the first cycle after which every cycle repeats, the
response is

* **shakedown**: no node slips in the repeating cycles (an elastic cycle);
* **cyclic slip**: nodes slip, but each returns, so the net slip per cycle is zero (to
  ``rtol`` of what it slipped) and every repeating cycle dissipates the same;
* **ratcheting**: some node's net slip per cycle is not zero;
* **not yet steady**: no such cycle among those followed (or only one cycle).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["Cycle", "Response", "SteadyState", "cycles", "steady_state"]


class Response(enum.StrEnum):
    """How a periodically loaded path settles (module docstring)."""

    SHAKEDOWN = "shakedown"
    CYCLIC_SLIP = "cyclic slip"
    RATCHETING = "ratcheting"
    NOT_STEADY = "not yet steady"


@dataclass(frozen=True, eq=False)
class Cycle:
    """One cycle of a path.

    Attributes
    ----------
    index
        0 for the first cycle (which holds the preload)
    steps
        the indices (into ``Path.steps``) of the steps that end in it, in order
    dissipation
        per node, the frictional work of the cycle (force × length)
    net_slip, slipped
        per node, the slip at the cycle's end minus that at its start, and ``Σ |Δs|`` over
        the cycle (length)
    wear
        per node, ``∫ P |ds|`` over the cycle (force × length; ``Energy.wear_per_area``)
    statuses
        per step of the cycle, each node's status during it
    """

    index: int
    steps: tuple[int, ...]
    dissipation: np.ndarray
    net_slip: np.ndarray
    slipped: np.ndarray
    wear: np.ndarray
    statuses: tuple

    @property
    def total(self) -> float:
        """The cycle's dissipation, all nodes."""
        return float(self.dissipation.sum())

    def by_region(self, regions, of: str = "dissipation") -> dict[str, float]:
        """The cycle's ``of`` (``"dissipation"`` or ``"wear"``) summed over each region's
        nodes (``regions``: name → node indices, e.g. ``Built.regions``)."""
        if of not in ("dissipation", "wear"):
            raise InputError(f"of: must be 'dissipation' or 'wear', got {of!r}")
        v = getattr(self, of)
        return {name: float(v[np.asarray(nodes, dtype=int)].sum())
                for name, nodes in regions.items()}


@dataclass(frozen=True, eq=False)
class SteadyState:
    """The response of a periodically loaded path (module docstring).

    Attributes
    ----------
    response
        a :class:`Response`
    from_cycle
        the first cycle from which every cycle repeats (0-based: the first that repeats
        is ``from_cycle``, its predecessor's end being the steady state), None if none
    cycles
        the cycles followed
    dissipation
        the dissipation of the last cycle (all nodes), None if not steady
    net_slip
        the last cycle's net slip per node, None if not steady
    """

    response: Response
    from_cycle: int | None
    cycles: int
    dissipation: float | None = None
    net_slip: np.ndarray | None = None


def _period(history, period):
    if period is not None:
        if not (np.isfinite(period) and period > 0):
            raise InputError(f"period: must be a pseudo-time > 0, got {period!r}")
        return float(period)
    t = history.times
    return float(t[-1] - t[0]) if history.cycles > 1 else float(history.knot_times[-1]
                                                                  - history.knot_times[0])


def cycles(path, period: float | None = None) -> list[Cycle]:
    """The cycles of ``path`` (module docstring); ``period`` in pseudo-time, default the
    history's own (its whole length when it is not repeated)."""
    T = _period(path.history, period)
    t0 = float(path.history.knot_times[0])
    times = np.array([s.time for s in path.steps])
    which = np.maximum(np.ceil((times - t0) / T - 1e-9).astype(int) - 1, 0)
    en = path.energy
    slip = np.array([s.slip for s in path.steps])
    out, before = [], np.zeros(path.problem.k)
    for c in range(int(which.max()) + 1):
        idx = np.flatnonzero(which == c)
        if idx.size == 0:
            continue
        out.append(Cycle(index=c, steps=tuple(int(i) for i in idx),
                         dissipation=en.dissipation[idx].sum(axis=0),
                         net_slip=slip[idx[-1]] - before,
                         slipped=np.abs(en.dslip[idx]).sum(axis=0),
                         wear=en.wear[idx].sum(axis=0),
                         statuses=tuple(path.steps[i].status for i in idx)))
        before = slip[idx[-1]]
    return out


def steady_state(path, rtol: float = 1e-8, period: float | None = None) -> SteadyState:
    """Classify the response of ``path`` over its cycles (module docstring). ``rtol``: the
    relative tolerance of "equal" (the certificate's default 1e-10 per solve, accumulated
    over a cycle's steps, with margin)."""
    if not (0 < rtol < 1):
        raise InputError(f"rtol: must be in (0, 1), got {rtol!r}")
    cs = cycles(path, period)
    if not cs:
        return SteadyState(Response.NOT_STEADY, None, 0)
    steps = path.steps
    force = max(max(np.abs(s.P).max(), np.abs(s.S_T).max()) for s in steps) or 1.0
    length = max(max(np.abs(s.D_n).max(), np.abs(s.slip).max()) for s in steps) or 1.0

    def same(a, b) -> bool:
        return (np.abs(a.P - b.P).max() <= rtol * force
                and np.abs(a.S_T - b.S_T).max() <= rtol * force
                and np.abs(a.D_n - b.D_n).max() <= rtol * length)

    ends = [steps[c.steps[-1]] for c in cs]
    repeats = [j for j in range(1, len(cs)) if same(ends[j], ends[j - 1])]
    first = None
    for j in repeats:  # the first j from which every later cycle repeats too
        if all(i in repeats for i in range(j, len(cs))):
            first = j
            break
    if first is None:
        return SteadyState(Response.NOT_STEADY, None, len(cs))
    last = cs[-1]
    slipped = float(last.slipped.max())
    if slipped <= rtol * length:
        response = Response.SHAKEDOWN
    elif np.abs(last.net_slip).max() <= rtol * max(slipped, length):
        response = Response.CYCLIC_SLIP
    else:
        response = Response.RATCHETING
    return SteadyState(response, first, len(cs), last.total, last.net_slip)

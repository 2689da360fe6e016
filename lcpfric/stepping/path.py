"""The record of a followed load history: events, steps and the path (paper §4).

A :class:`Path` holds one :class:`Step` per status change or segment end (sensitivity
strategy) or per increment (fixed strategy). Each step carries the load factor at its end,
its increment, the basis it was taken on, the status of every node during it, the totals
``P``, ``S_T``, the gap ``D_n`` and the accumulated slip at its end, and the backend's
iterations and time. ``Path.to_frame()`` gives a tidy table, one row per step and node.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..layout import NodeStatus
from ..optional import require

__all__ = ["EventKind", "BasisSource", "Change", "Event", "Step", "Failure", "Path"]


class EventKind(enum.Enum):
    """What ends a step (or, for the breakdown kinds, what was found at its start)."""

    PRELOAD = "preload"  # the first increment: unloaded body → preload + λ₀ pattern
    START = "start"  # a path that continues from a given state: that state, no solve
    STATUS_CHANGE = "status change"  # the ratio test's next event
    SEGMENT_END = "segment end"
    INCREMENT = "increment"  # a fixed increment with no status change
    JUMP = "jump"  # the rate problem has no solution: the state must jump
    BRANCHING = "branching"  # the rate problem has several solutions
    SINGULAR_BASIS = "singular basis"
    SOLVE_FAILED = "solve failed"

    def __str__(self) -> str:
        return self.value

    @property
    def breakdown(self) -> bool:
        return self in (EventKind.JUMP, EventKind.BRANCHING, EventKind.SINGULAR_BASIS)


class BasisSource(enum.StrEnum):
    """How a step's basis was found (sensitivity strategy)."""

    PIVOT = "pivot"  # the last event's pair exchanged, checked on the factorization
    RATE_PROBLEM = "rate problem"  # the rate problem's unique solution
    TRIAL_SOLVE = "trial solve"  # the backend's solve at a trial increment
    NONE = ""  # not a sensitivity step (preload, fixed increments, a jump's solve)


@dataclass(frozen=True)
class Change:
    """Node ``node`` goes from ``before`` (during this step) to ``after`` (the next)."""

    node: int
    before: NodeStatus
    after: NodeStatus
    predicted: bool = False  # the ratio test named this node and this new status

    @property
    def how(self) -> str:
        if self.after is NodeStatus.OPEN:
            return "opens"
        if self.before is NodeStatus.OPEN:
            return f"closes → {self.after}"
        if self.after is NodeStatus.STICK:
            return "slip → stick"
        return f"{self.before} → {self.after}"


@dataclass(frozen=True)
class Event:
    """An event: its kind, the nodes involved, the status changes, the LCP variable the
    ratio test found reaching zero (``pair``, e.g. ``'T+[3]'``), the statuses that variable
    predicts for its node (``expected``: ``P → 0`` opens, ``D_n → 0`` closes, ``T+ → 0``
    slip+, ``T− → 0`` slip−) and a message."""

    kind: EventKind
    nodes: tuple[int, ...] = ()
    changes: tuple[Change, ...] = ()
    pair: str = ""
    message: str = ""
    expected: tuple[NodeStatus, ...] = ()

    @property
    def predicted(self) -> bool:
        """Every observed change was the node the ratio test named."""
        return bool(self.changes) and all(c.predicted for c in self.changes)


@dataclass(frozen=True, eq=False)
class Step:
    """One step of the path; arrays are per node (``q``: per rigid-body unknown), at the
    end of the step, signs as in docs/formulation.md §1.

    Attributes
    ----------
    index, segment
        the step's number and its segment of the history (−1: preload)
    time, load
        pseudo-time and load factor λ at the end of the step
    increment
        the step's Δλ (signed by the segment's direction)
    event, breakdown
        what ends the step (:class:`Event`); ``breakdown``: a jump, branching or singular
        basis found at its start, else None
    basis, status
        the complementary basis the step is taken on and each node's status during it
    P, S_T
        total contact forces (force); ``P ≥ 0``, ``|S_T| ≤ μP``
    D_n, slip
        the gaps (length); ``slip`` the accumulated relative tangential displacement
        ``Σ D_T`` (length; open nodes included)
    q
        accumulated rigid-body displacements
    iterations, solve_time, solves
        the backend's work since the last step
    """

    index: int
    segment: int
    time: float
    load: float
    increment: float
    event: Event
    basis: np.ndarray
    status: tuple[NodeStatus, ...]
    P: np.ndarray
    S_T: np.ndarray
    D_n: np.ndarray
    slip: np.ndarray
    q: np.ndarray
    iterations: int = 0
    solve_time: float = 0.0
    solves: int = 0
    breakdown: Event | None = None
    basis_source: BasisSource = BasisSource.NONE  # how the basis was found
    # solutions of the rate problem at the step's start (1: the path goes on one way, as
    # checked; 0 or > 1: a breakdown); −1 where it was not enumerated (too many degenerate
    # nodes, see rate_solutions) and 0 for steps it does not apply to
    rate_solutions: int = 0


@dataclass(frozen=True)
class Failure:
    """Why a path ended early: the step it would have been, the load tried, a message, the
    failed solution (if a solve failed) and its status (``Status.TIME_LIMIT`` or
    ``ITERATION_LIMIT`` for the path's own limits)."""

    step: int
    load: float
    message: str
    solution: object | None = field(default=None, repr=False)
    status: object | None = None


@dataclass(frozen=True, eq=False)
class Path:
    """The followed history.

    Attributes
    ----------
    problem, history
        what was followed (a ContactProblem and its LoadHistory)
    backend, strategy
        the backend's name and the strategy (``"sensitivity"``, ``"fixed"``)
    steps
        the :class:`Step` s in order, the preload first
    failure
        why the path ended early (:class:`Failure`), else None
    stopped
        the breakdown it stopped at (``on_breakdown="stop"``), else None
    """

    problem: object
    history: object
    backend: str
    strategy: str
    steps: tuple[Step, ...]
    failure: Failure | None = None
    stopped: Event | None = None  # a breakdown at which the path stopped (on request)

    @property
    def complete(self) -> bool:
        return self.failure is None and self.stopped is None

    @property
    def loads(self) -> np.ndarray:
        return np.array([s.load for s in self.steps])

    @cached_property
    def energy(self):
        """Slip increments, frictional dissipation and the wear indicator per step and node
        (:class:`~lcpfric.stepping.energy.Energy`; exact on sensitivity steps)."""
        from .energy import energy

        return energy(self.steps)

    def events(self, kinds=None) -> list[tuple[Step, Event]]:
        """``(step, event)`` in order, breakdowns included; ``kinds`` filters."""
        out = []
        for s in self.steps:
            for e in (s.breakdown, s.event):
                if e is not None and (kinds is None or e.kind in kinds):
                    out.append((s, e))
        return out

    def cycles(self, period: float | None = None):
        """The cycles of a periodic history, each with its dissipation, net and total slip
        per node and statuses (:func:`lcpfric.stepping.cycles.cycles`)."""
        from .cycles import cycles

        return cycles(self, period)

    def steady_state(self, rtol: float = 1e-8, period: float | None = None):
        """Shakedown, cyclic slip, ratcheting or not yet steady, and from which cycle
        (:func:`lcpfric.stepping.cycles.steady_state`)."""
        from .cycles import steady_state

        return steady_state(self, rtol, period)

    def status(self):
        """A DataFrame: one row per step, one column per node, the status during the step."""
        pd = require("pandas", "studies", "Path.status()")

        return pd.DataFrame([[str(x) for x in s.status] for s in self.steps],
                            index=pd.Index([s.index for s in self.steps], name="step"))

    def to_frame(self):
        """The tidy table: one row per step and node (with the step's ``dslip``,
        ``dissipation`` and ``wear`` of :attr:`energy`)."""
        pd = require("pandas", "studies", "Path.to_frame()")

        rows, en = [], self.energy
        for j, s in enumerate(self.steps):
            how = {c.node: c.how for c in s.event.changes}
            bd = s.breakdown
            for i, st in enumerate(s.status):
                rows.append(dict(
                    step=s.index, segment=s.segment, time=s.time, load=s.load,
                    increment=s.increment, event=s.event.kind.value,
                    breakdown=bd.kind.value if bd is not None else "",
                    node=i, status=st.value, change=how.get(i, ""),
                    predicted=any(c.node == i and c.predicted for c in s.event.changes),
                    P=s.P[i], S_T=s.S_T[i], D_n=s.D_n[i], slip=s.slip[i],
                    dslip=en.dslip[j, i], dissipation=en.dissipation[j, i],
                    wear=en.wear[j, i],
                    basis_source=s.basis_source.value, rate_solutions=s.rate_solutions,
                    iterations=s.iterations, solve_time=s.solve_time,
                    backend=self.backend, strategy=self.strategy,
                ))
        return pd.DataFrame(rows)

    def at_time(self, t: float) -> dict[str, np.ndarray]:
        """``P``, ``S_T``, ``slip`` at pseudo-time ``t``, linear between steps (exact on a
        sensitivity path, where every basic value is linear within a step)."""
        times = np.array([s.time for s in self.steps])
        j = int(np.searchsorted(times, t, side="left"))
        j = min(max(j, 1), len(self.steps) - 1)
        a, b = self.steps[j - 1], self.steps[j]
        th = 0.0 if b.time == a.time else (t - a.time) / (b.time - a.time)
        return {n: (1 - th) * getattr(a, n) + th * getattr(b, n) for n in ("P", "S_T", "slip")}

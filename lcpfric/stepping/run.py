"""What one :func:`~lcpfric.stepping.follow` call fixes (:class:`Settings`) and what it
accumulates (:class:`Run`): the steps so far and what the next step starts from."""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass

import numpy as np

from ..backends import solve
from ..certificate import Scales, problem_scales
from ..errors import InputError
from ..problem import ContactProblem, ContactState
from ..scaling import rhs_level
from ..solution import Solution, Status
from .basis import BasisFactor
from .loads import LoadHistory
from .path import BasisSource, Event, Failure, Step
from .tolerances import Tolerances

__all__ = ["Strategy", "OnFailure", "OnBreakdown", "Settings", "Run", "Failed", "data_level"]


class Strategy(enum.StrEnum):
    """How a segment of the history is followed (:func:`~lcpfric.stepping.follow`)."""

    SENSITIVITY = "sensitivity"  # from one change of contact status to the next
    FIXED = "fixed"  # equal increments, one LCP solve each


class OnFailure(enum.StrEnum):
    """What a failed solve does: raise :class:`~lcpfric.SolveFailed`, or end the path with
    ``Path.failure`` set."""

    RAISE = "raise"
    RECORD = "record"


class OnBreakdown(enum.StrEnum):
    """What a jump, branching or singular basis does (always recorded as an event):
    continue along the backend's solution, or stop with ``Path.stopped`` set."""

    CONTINUE = "continue"
    STOP = "stop"


def as_option(kind: type[enum.Enum], name: str, value) -> enum.Enum:
    """``value`` as a member of ``kind`` (a member or its string), else an InputError."""
    try:
        return kind(value)
    except ValueError:
        raise InputError(f"{name}: expected one of {[m.value for m in kind]}, got {value!r}") \
            from None


def data_level(problem: ContactProblem, history: LoadHistory) -> float:
    """The level of the problem's data the stepper's zero tests take (with the state's own
    size, :func:`lcpfric.certificate.problem_scales`): the data ``|r|`` of the unloaded body
    plus the largest ``|λ|`` of the history times ``|g|``. An increment LCP at a state with
    no force and no gap has no scale of its own; the whole problem has, in any units."""
    span = float(np.abs(history.knots).max())
    base = problem.lcp()
    return rhs_level(base.units, np.abs(base.r) + span * np.abs(problem.load_direction()))


@dataclass(frozen=True, eq=False)
class Settings:
    """Everything a :func:`~lcpfric.stepping.follow` call fixes before its first step."""

    problem: ContactProblem
    history: LoadHistory
    backend: object  # a registry name or a backend function
    tol: float  # the certificate's tolerance of every solve
    native: dict  # the backend's own options
    predict: bool  # try the last event's pivot before asking the backend
    on_breakdown: OnBreakdown
    min_increment: float  # relative to a segment's length
    max_steps: int
    deadline: float  # time.perf_counter() at which the path fails (math.inf: none)
    level: float  # data_level
    tolerances: Tolerances
    on_branching: object = None  # a callable choosing the branch, or None: the backend's
    pieces: object = None  # a PatternHistory: each segment's problem comes from it and base
    base: object = None  # the problem as given (with a PatternHistory: its preload only)

    @property
    def g(self) -> np.ndarray:
        """The load direction ``dr/dλ`` (eq. (56))."""
        return self.problem.load_direction()


class Failed(Exception):
    """A path that cannot go on: its :class:`~lcpfric.stepping.path.Failure`."""

    def __init__(self, failure: Failure):
        super().__init__(failure.message)
        self.failure = failure


def _total(v) -> float:
    return float(sum(v.values())) if isinstance(v, dict) else float(v)


class Run:
    """The record one :func:`~lcpfric.stepping.follow` call accumulates: its steps, the last
    certified solution (the next solve's warm start), the last step's basis, and the
    :class:`~lcpfric.stepping.basis.BasisFactor` carried along the path (:meth:`keep`)."""

    def __init__(self, settings: Settings):
        self.settings = settings
        self.steps: list[Step] = []
        self.last: Solution | None = None
        self.basis: np.ndarray | None = None
        self.factor: BasisFactor | None = None
        self._iters, self._time, self._solves = 0, 0.0, 0

    # ------------------------------------------------------------------ factorizations
    def factor_for(self, lcp, basis) -> BasisFactor:
        """A :class:`BasisFactor` of ``basis``, updated from the one carried."""
        if self.factor is None or self.factor.M is not lcp.M:
            return BasisFactor(lcp, basis, tolerances=self.settings.tolerances)
        return self.factor.with_basis(basis)

    def keep(self, factor: BasisFactor) -> None:
        """Carry ``factor`` on: the next steps update it."""
        self.factor = factor

    def scales(self, lcp, w) -> Scales:
        """The scales the zero tests at the state ``w`` take (:func:`data_level`)."""
        return problem_scales(lcp.units, lcp.r, w, level=self.settings.level)

    # ------------------------------------------------------------------ solves
    def _within_budget(self, load: float) -> None:
        s = self.settings
        if len(self.steps) > s.max_steps:
            raise Failed(Failure(len(self.steps), load, f"more than {s.max_steps} steps",
                                 status=Status.ITERATION_LIMIT))
        if time.perf_counter() > s.deadline:
            raise Failed(Failure(len(self.steps), load, "the path's time limit was reached",
                                 status=Status.TIME_LIMIT))

    def lcp(self, state: ContactState | None, load: float):
        """The increment LCP from ``state`` to ``load``."""
        self._within_budget(load)
        return self.settings.problem.lcp(state, load)

    def solve(self, lcp, load: float) -> Solution:
        """The backend's certified solution of ``lcp``, warm-started from the last one;
        :class:`Failed` if it is not found."""
        self._within_budget(load)
        s = self.settings
        left = s.deadline - time.perf_counter()
        limit = None if left > 3600.0 else max(left, 1e-3)  # None: the solve's own default
        sol = solve(lcp, s.backend, tol=s.tol, warm_start=self.last, time_limit=limit,
                    **s.native)
        self._iters += int(_total(sol.iterations))
        self._time += _total(sol.solve_time)
        self._solves += 1
        if not sol.found:
            raise Failed(Failure(len(self.steps), load, f"{sol.status}: {sol.message}", sol,
                                 status=sol.status))
        self.last = sol
        return sol

    # ------------------------------------------------------------------ steps
    def record(self, segment: int, load: float, increment: float, event: Event, basis,
               status, state: ContactState, breakdown: Event | None = None,
               source: BasisSource = BasisSource.NONE, rate: int = 0) -> None:
        """Append the step that ends at ``load`` in ``state`` (the solves since the last
        step are counted in it)."""
        hist = self.settings.history
        t = hist.knot_times[0] if segment < 0 else hist.time_of(segment, load)
        self.steps.append(Step(
            index=len(self.steps), segment=segment, time=float(t), load=float(load),
            increment=float(increment), event=event, basis=np.asarray(basis, bool),
            status=tuple(status), P=state.P, S_T=state.S_T, D_n=state.gap, slip=state.slip,
            q=state.q, iterations=self._iters, solve_time=self._time, solves=self._solves,
            breakdown=breakdown, basis_source=source, rate_solutions=rate,
        ))
        self.basis = np.asarray(basis, bool)
        self._iters, self._time, self._solves = 0, 0.0, 0


def deadline(time_limit: float | None) -> float:
    """The ``time.perf_counter()`` value at which a path of ``time_limit`` seconds fails."""
    return math.inf if time_limit is None else time.perf_counter() + time_limit

"""The stepper: follow a load history on a contact problem (paper §3–4, eq. (48)–(66)).

:func:`follow` gives a :class:`Path` (the records are in :mod:`lcpfric.stepping.path`). The
package's modules, from the top: :mod:`~lcpfric.stepping.follow` (the entry point and the
strategy table), :mod:`~lcpfric.stepping.segment` (one segment of each strategy),
:mod:`~lcpfric.stepping.run` (what a call fixes and accumulates),
:mod:`~lcpfric.stepping.rate` (the rate problem, and the basis of a solution known by its
values), :mod:`~lcpfric.stepping.sensitivity` (statuses, ``C⁻¹g``, the ratio test),
:mod:`~lcpfric.stepping.basis` (factorizations along a path of bases),
:mod:`~lcpfric.stepping.tolerances` (every threshold), :mod:`~lcpfric.stepping.loads`,
:mod:`~lcpfric.stepping.path`, :mod:`~lcpfric.stepping.energy` (dissipation, slip and
wear per step and node, ``Path.energy``) and :mod:`~lcpfric.stepping.cycles` (the cycles of
a periodic history and its steady response, ``Path.cycles()``, ``Path.steady_state()``).

``strategy="sensitivity"`` (docs/formulation.md §5). From the state at ``λ_t`` the increment LCP
has ``r(Δλ) = r₀ + Δλ g`` (``g = dr/dλ``, eq. (56), signed by the segment's direction). Each
step

1. solves the rate problem at ``Δλ = 0`` over the nodes whose pairs are degenerate there
   (:func:`~lcpfric.stepping.rate.rate_solutions`): none → a **jump**, several → a
   **branching**, reported as events with the nodes involved (skipped, and so not
   detected, when more than ``Tolerances.max_combinations`` (256) status combinations
   would have to be tried; ``Step.rate_solutions`` records the count, −1 where skipped);
2. finds the basis of the increment LCP for small ``Δλ > 0``:

   * *predicted* (``predict=True``, the default for a backend whose capabilities say it
     returns a complementary basis, i.e. Lemke): the last basis with the last
     event's pair exchanged — the complementary pivot a warm-started Lemke makes from it —
     (a closing node tries stick, slip+, slip− in turn; at a segment's start the last basis,
     then its slipping nodes stuck), or else the rate problem's unique solution;
   * otherwise, or when no prediction holds: the backend solves the increment LCP at a trial
     ``Δλ*`` (the last step's increment, capped at the segment end), warm-started from the
     last solution, and its basis is taken (the backend's own, or identified from the
     values, :func:`~lcpfric.stepping.rate.active_set`);

3. checks that this basis holds at ``Δλ = 0``: ``x₀ = C⁻¹r₀`` feasible, equal to the
   current state (not another solution of the same LCP) and feasible for a positive
   increment. If a trial's basis does not, an event lies inside ``(0, Δλ*)`` and the
   directional basis of step 1 is used instead (or, when the rate problem was too large to
   enumerate, ``Δλ*`` is halved, and a trial that shrinks below ``min_increment`` is
   reported as a jump). When the rate problem was not enumerated, a basis (predicted or a
   trial's) that holds but whose blocking value is zero already (an event at ``Δλ = 0``)
   is pivoted on that event and checked again, at most ``Tolerances.degenerate_pivots``
   times (``segment._pivot_at_start``): several status changes at one λ, which no smaller
   trial increment separates;
4. takes ``dx/dλ = C⁻¹ g`` and the ratio test for the next event, capped at the segment
   end, and sets the state at the event to ``x₀ + Δλ dx/dλ``, certified by its residuals
   (a warm-started backend solve replaces it if it does not pass).

``C⁻¹`` comes from one :class:`~lcpfric.stepping.basis.BasisFactor` carried along the path: an LU of
some earlier basis, updated by the Woodbury formula in the few columns where the current one
differs, so that a step costs O(n²) (one triangular solve for ``r₀``; ``C₀⁻¹ g`` is kept)
and an LU (of the block of basic ``w`` only) is needed only every ``n/8`` exchanged
columns or so.

Within a step the basis is fixed, every basic value is linear in Δλ and each slipping node
slips one way, so the steps reproduce the quasi-static path exactly.

``strategy="fixed"``: ``increments`` equal increments per segment, each one LCP solve; the
basis changes wherever it will inside an increment (the paper's point).
"""

from .cycles import Cycle, Response, SteadyState
from .energy import Energy
from .follow import STRATEGIES, follow
from .loads import LoadHistory, Pattern, PatternHistory
from .path import BasisSource, Change, Event, EventKind, Failure, Path, Step
from .run import OnBreakdown, OnFailure, Strategy
from .tolerances import Tolerances

__all__ = [
    "follow", "STRATEGIES", "Strategy", "OnFailure", "OnBreakdown", "Tolerances",
    "LoadHistory", "Path", "Step", "Event", "EventKind", "Change", "Failure", "BasisSource",
    "Energy", "Cycle", "Response", "SteadyState", "Pattern", "PatternHistory",
]

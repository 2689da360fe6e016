"""Every threshold of the stepper, in one record.

Each is relative (to the problem's scales, :mod:`lcpfric.certificate`, to the largest entry
of the quantity it tests, or to the segment's length), so that the stepper takes the same
decisions in any units. :func:`~lcpfric.stepping.follow` takes a :class:`Tolerances`
(``tolerances=``); the defaults are those every test and benchmark of the package is
measured with.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..errors import InputError

__all__ = ["Tolerances", "DEFAULT"]


@dataclass(frozen=True)
class Tolerances:
    """The stepper's thresholds (all relative; see each field)."""

    #: A basic value below this times the problem's scales is zero: the degenerate pairs of
    #: the rate problem, and a blocking value that is zero already at the step's start. Far
    #: above the round-off of a basis solve (~1e-13 in scaled units), far below any real gap
    #: or force of a state the certificate accepted at 1e-10.
    zero: float = 1e-9
    #: A basis holds at the state when every non-basic value is below
    #: ``max(start, start_factor × certificate tol)`` of the scales: the state is only as
    #: exact as the solve that made it.
    start: float = 1e-8
    start_factor: float = 100.0
    #: Node status (:func:`~lcpfric.stepping.sensitivity.node_status`): ``P`` below this
    #: times the force scale is open; ``|D_T|`` below it times the increment's displacement
    #: scale is no slip.
    status: float = 1e-8
    #: Ratio test: a rate below this times the largest (in the basis' units) is zero.
    ratio: float = 1e-12
    #: Ratio test: steps within ``(1 + tie)`` of the smallest are the same event (the first
    #: pair in the layout's order is taken).
    tie: float = 1e-9
    #: An event closer than this times the segment's length is at the start of the step (the
    #: basis is feasible at zero and not beyond: the wrong directional basis).
    blocking: float = 1e-12
    #: λ within this times the segment's own scale of its end is at the end.
    end: float = 1e-14
    #: A step reaching ``(1 − reach)`` of the rest of the segment ends it.
    reach: float = 1e-12
    #: An LU pivot below this times the largest makes a basis singular
    #: (:class:`~lcpfric.stepping.basis.BasisFactor`).
    singular: float = 1e-13
    #: A low-rank update whose capacitance matrix has a reciprocal condition number below
    #: this is refactorized instead (it would lose more than 6 of 16 digits).
    refactor_rcond: float = 1e-10
    #: A rate-problem combination whose capacitance matrix has rcond below this is too
    #: ill-conditioned for its rates to mean anything (it is not refactorized: skipped).
    combination_rcond: float = 1e-12
    #: Two rate-problem solutions are the same when their physical rates differ by less than
    #: this times ``zero`` of the largest.
    distinct: float = 1e3
    #: The rate problem is not enumerated beyond this many status combinations.
    max_combinations: int = 256
    #: At most this many bases are reached by degenerate pivots from one candidate basis whose
    #: blocking value is zero already (events at the very start of a step, resolved one pivot
    #: at a time when the rate problem is not enumerated:
    #: ``segment._pivot_at_start``). A bound on the work, not on accuracy: each pivot is one
    #: status change at the same λ (a node may change twice on the way), so this is room for
    #: that many; past it the next candidate basis is tried. Example 1 takes up to 13 from
    #: the guess at a reversal at 305 contact nodes, 27 at 609.
    degenerate_pivots: int = 64
    #: The first trial step across a jump, relative to the segment (at least
    #: ``min_increment``).
    jump_step: float = 1e-6
    #: A path that takes more than this many steps in a row of the smallest increment
    #: (``min_increment``), each a jump found by the shrinking trial with no status change,
    #: makes no progress: it ends with a failure naming the point, instead of creeping on
    #: (2e8 such steps would cross Example 1's segment). A genuine jump changes a status in
    #: its first step; 8 leaves room for round-off-level near-ties.
    stalled_jumps: int = 8

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (v > 0):
                raise InputError(f"tolerances.{f.name}: must be > 0, got {v!r}")

    def start_zero(self, cert_tol: float) -> float:
        """The relative size below which a non-basic value is zero at a step's start."""
        return max(self.start, self.start_factor * cert_tol)


DEFAULT = Tolerances()

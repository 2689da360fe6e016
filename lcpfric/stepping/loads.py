"""Load histories: the load factor λ piecewise linear in pseudo-time (paper §4, Fig. 7).

The external load is ``F₀ + λ ΔF`` (eq. (56)); ``F₀`` is the problem's preload (its
``F_n, F_t, HF``) and ``ΔF`` its load pattern (``dF_n, dF_t, dHF``). A history gives λ at a
sequence of knots in pseudo-time; between knots λ is linear. The first increment takes the
unloaded body to the preload plus ``λ₀ ΔF`` in one step; the segments follow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

__all__ = ["LoadHistory", "Pattern", "PatternHistory"]


@dataclass(frozen=True)
class LoadHistory:
    """λ piecewise linear in pseudo-time through ``values``, traversed ``cycles`` times.

    Parameters
    ----------
    values : sequence of float
        λ at the knots, at least two, finite; e.g. ``[0, λ₁, −λ₁, λ₁]`` for Example 1.
    times : sequence of float, optional
        Pseudo-time of each knot, strictly increasing (default ``0, 1, 2, …``).
    cycles : int
        The knots after the first are traversed ``cycles`` times; a knot equal to the one
        before it (as where a cycle ``λ₁ → −λ₁ → λ₁`` meets the next) is dropped, so
        ``LoadHistory([0, 1, -1, 1], cycles=2).knots`` is ``[0, 1, -1, 1, -1, 1]``.

    Attributes
    ----------
    knots, knot_times : ndarray
        The expanded knots and their pseudo-times (read-only).
    """

    values: tuple
    times: tuple | None = None
    cycles: int = 1

    def __post_init__(self):
        try:
            v = np.array(self.values, dtype=float).ravel()
        except (TypeError, ValueError) as exc:
            raise InputError(f"values: not a sequence of numbers ({exc})") from None
        if v.size < 2:
            raise InputError(f"values: a load history needs at least two points, got {v.size}")
        if not np.all(np.isfinite(v)):
            raise InputError(f"values: non-finite λ at knots {np.flatnonzero(~np.isfinite(v))}")
        if self.times is None:
            t = np.arange(v.size, dtype=float)
        else:
            t = np.array(self.times, dtype=float).ravel()
            if t.shape != v.shape:
                raise InputError(f"times: expected {v.size} values, got {t.size}")
            if not np.all(np.isfinite(t)):
                raise InputError("times: non-finite pseudo-time")
            bad = np.flatnonzero(np.diff(t) <= 0)
            if bad.size:
                raise InputError(
                    f"times: pseudo-time must increase strictly, but t[{bad[0] + 1}] = "
                    f"{t[bad[0] + 1]:g} follows t[{bad[0]}] = {t[bad[0]]:g}"
                )
        if not (isinstance(self.cycles, int | np.integer) and self.cycles >= 1):
            raise InputError(f"cycles: must be an integer ≥ 1, got {self.cycles!r}")
        kv, kt = [v[0]], [t[0]]
        period = t[-1] - t[0]
        for c in range(int(self.cycles)):
            for vi, ti in zip(v[1:], t[1:], strict=True):
                if vi != kv[-1]:
                    kv.append(vi)
                    kt.append(ti + c * period)
                elif c == 0:  # a pause within the first pass: keep its time, no segment
                    kt[-1] = ti
        if len(kv) < 2:
            raise InputError(f"values: λ never changes (all {v[0]:g}); nothing to follow")
        knots, knot_times = np.array(kv), np.array(kt)
        knots.setflags(write=False)
        knot_times.setflags(write=False)
        object.__setattr__(self, "values", tuple(float(x) for x in v))
        object.__setattr__(self, "times", tuple(float(x) for x in t))
        object.__setattr__(self, "knots", knots)
        object.__setattr__(self, "knot_times", knot_times)

    @property
    def start(self) -> float:
        """λ₀, applied with the preload in the first increment."""
        return float(self.knots[0])

    @property
    def segments(self) -> list[tuple[float, float]]:
        """The monotone pieces ``(λ_a, λ_b)``, in order."""
        return [(float(a), float(b)) for a, b in zip(self.knots[:-1], self.knots[1:], strict=True)]

    def time_of(self, segment: int, load: float) -> float:
        """The pseudo-time at which segment ``segment`` reaches ``load``."""
        a, b = self.knots[segment], self.knots[segment + 1]
        ta, tb = self.knot_times[segment], self.knot_times[segment + 1]
        return float(ta + (load - a) / (b - a) * (tb - ta))

    def load_at(self, time) -> np.ndarray | float:
        """λ at pseudo-time ``time`` (linear between knots, constant outside)."""
        out = np.interp(time, self.knot_times, self.knots)
        return float(out) if np.ndim(out) == 0 else out


@dataclass(frozen=True)
class Pattern:
    """One load pattern's terms per unit amplitude (eq. (56)'s ``ΔF``): the relative
    displacements it produces at the pairs when every contact force is zero (``dF_n``,
    ``dF_t``, length) and its ``HᵀΔF`` on the rigid-body unknowns (``dHF``); None: zero.
    :meth:`of` takes them from a problem's own load pattern."""

    dF_n: object = None
    dF_t: object = None
    dHF: object = None

    @classmethod
    def of(cls, problem) -> Pattern:
        """The load pattern of ``problem`` (its ``dF_n``, ``dF_t``, ``dHF``)."""
        return cls(problem.dF_n, problem.dF_t, problem.dHF)

    def terms(self, k: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        out = []
        for name, v, n in (("dF_n", self.dF_n, k), ("dF_t", self.dF_t, k), ("dHF", self.dHF, m)):
            v = np.zeros(n) if v is None else np.asarray(v, dtype=float).ravel()
            if v.shape != (n,) or not np.all(np.isfinite(v)):
                raise InputError(f"Pattern.{name}: expected {n} finite values for this "
                                 f"problem, got shape {v.shape}")
            out.append(v)
        return tuple(out)


class PatternHistory:
    """Several named load patterns, each with its own amplitude piecewise linear in
    pseudo-time (non-proportional loading): the load is the problem's preload plus
    ``Σ a_p(t) ΔF_p``.

    Between consecutive knots of all the amplitudes together every amplitude is linear in
    ``t``, so each such piece is a segment on which ``r`` is linear in ``t`` with the exact
    direction ``g = Σ (da_p/dt) g_p``; :func:`~lcpfric.stepping.follow` steps through the
    pieces in pseudo-time (a step's ``load`` and ``time`` are both ``t``), so sensitivity
    stepping stays exact. :class:`LoadHistory` is the one-pattern case.

    Parameters
    ----------
    patterns : mapping
        name → ``(Pattern, times, values)``: the pattern's terms and its amplitude at the
        knots ``times`` (increasing; every pattern over the same span of pseudo-time).
    cycles : int
        The knots after the first are traversed ``cycles`` times (period: the span).

    Attributes
    ----------
    knot_times, knots : ndarray
        Every knot of every amplitude (union, over all cycles); ``knots`` equals
        ``knot_times`` (the stepping parameter is pseudo-time).
    times : tuple
        The knot times of one pass (what the period of :meth:`Path.cycles` is taken from).
    """

    def __init__(self, patterns, cycles: int = 1):
        if not patterns:
            raise InputError("patterns: give at least one named pattern")
        if not (isinstance(cycles, int | np.integer) and cycles >= 1):
            raise InputError(f"cycles: must be an integer ≥ 1, got {cycles!r}")
        amps = {}
        for name, spec in patterns.items():
            try:
                pattern, times, values = spec
            except (TypeError, ValueError):
                raise InputError(f"patterns[{name!r}]: expected (Pattern, times, values)") \
                    from None
            if not isinstance(pattern, Pattern):
                raise InputError(f"patterns[{name!r}]: its first item must be a Pattern, got "
                                 f"{type(pattern).__name__}")
            t, v = (np.asarray(x, dtype=float).ravel() for x in (times, values))
            if t.size < 2 or t.shape != v.shape:
                raise InputError(f"patterns[{name!r}]: need at least two knots and one value "
                                 f"per time, got {t.size} times and {v.size} values")
            if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
                raise InputError(f"patterns[{name!r}]: non-finite time or amplitude")
            if np.any(np.diff(t) <= 0):
                raise InputError(f"patterns[{name!r}]: times must increase strictly")
            amps[name] = (pattern, t, v)
        spans = {(float(t[0]), float(t[-1])) for _, t, _ in amps.values()}
        if len(spans) != 1:
            raise InputError(f"patterns: every amplitude must span the same pseudo-time, got "
                             f"{sorted(spans)}")
        (t0, t1), = spans
        if cycles > 1:
            open_ = [n for n, (_, _, v) in amps.items() if v[0] != v[-1]]
            if open_:
                raise InputError(f"patterns {open_}: a repeated history needs each amplitude "
                                 "to end where it starts (follow a first loading on its own "
                                 "and continue with start=)")
        one_pass = np.unique(np.concatenate([t for _, t, _ in amps.values()]))
        period = t1 - t0
        kt = np.concatenate([one_pass] + [one_pass[1:] + c * period
                                          for c in range(1, int(cycles))])
        self.patterns, self.cycles, self.period = amps, int(cycles), period
        if all(np.all(v == v[0]) for _, _, v in amps.values()):
            raise InputError("patterns: no amplitude ever changes; nothing to follow")
        kt.setflags(write=False)
        self.times = tuple(float(x) for x in one_pass)
        self.knot_times = kt
        self.knots = kt
        self.time_history = LoadHistory(kt, kt)  # the stepping parameter: λ ≡ t

    @property
    def start(self) -> float:
        return float(self.knot_times[0])

    @property
    def segments(self) -> list[tuple[float, float]]:
        return self.time_history.segments

    def time_of(self, segment: int, load: float) -> float:
        return float(load)

    def amplitude(self, name: str, t):
        """The amplitude of pattern ``name`` at pseudo-time ``t`` (periodic over the cycles)."""
        _, times, values = self.patterns[name]
        t = np.asarray(t, dtype=float)
        t0 = times[0]
        c = np.clip(np.ceil((t - t0) / self.period - 1e-12) - 1, 0, self.cycles - 1)
        out = np.interp(t - c * self.period, times, values)
        return float(out) if out.ndim == 0 else out

    def load_at(self, t) -> dict:
        """Every pattern's amplitude at pseudo-time ``t``."""
        return {name: self.amplitude(name, t) for name in self.patterns}

    def segment_problem(self, problem, segment: int):
        """``problem`` under the load of piece ``segment`` written as ``F₀' + t g'``: the
        preload plus each pattern's amplitude, exact on the piece (and what ``follow``
        steps on)."""
        ta, tb = self.segments[segment]
        k, m = problem.k, problem.m
        F = [np.array(problem.F_n, float), np.array(problem.F_t, float),
             np.array(problem.HF, float)]
        dF = [np.zeros(k), np.zeros(k), np.zeros(m)]
        for name, (pattern, _, _) in self.patterns.items():
            a, b = self.amplitude(name, ta), self.amplitude(name, tb)
            rate = (b - a) / (tb - ta)
            for i, v in enumerate(pattern.terms(k, m)):
                F[i] = F[i] + (a - rate * ta) * v
                dF[i] = dF[i] + rate * v
        return problem.with_loads(F_n=F[0], F_t=F[1], HF=F[2], dF_n=dF[0], dF_t=dF[1],
                                  dHF=dF[2])

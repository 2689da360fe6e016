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

__all__ = ["LoadHistory"]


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

"""The random generator of one Lemke solve (its drift checks and restart coverings)."""

from __future__ import annotations

import threading

import numpy as np

_IDLE = threading.local()  # per thread: seed -> (a generator not in use, its seeded state)


class LazyRng:
    """``np.random.default_rng(seed)`` for one solve, made when first used (a run that never
    measures its drift, nor restarts, needs none): the same stream. Making a generator costs
    35 µs within a solve (10 alone); for an integer seed one is kept per thread and reset to
    its seeded state instead (1.5 µs), taken for one solve and given back by
    :meth:`release` (a solve within a solve makes its own)."""

    __slots__ = ("_seed", "_gen", "_state")

    def __init__(self, seed):
        self._seed, self._gen, self._state = seed, None, None

    def __getattr__(self, name):
        if self._gen is None:
            seed = self._seed
            if isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0:
                idle = _IDLE.__dict__.setdefault("generators", {})
                kept = idle.pop(seed, None)
                if kept is None:
                    gen = np.random.default_rng(seed)
                    kept = (gen, gen.bit_generator.state)
                else:
                    kept[0].bit_generator.state = kept[1]
                self._gen, self._state = kept
            else:
                self._gen = np.random.default_rng(seed)
        return getattr(self._gen, name)

    def release(self) -> None:
        """Give the generator back (the solve is over)."""
        if self._state is not None:
            _IDLE.__dict__.setdefault("generators", {})[self._seed] = (self._gen, self._state)
            self._gen = self._state = None


def seeded_normals(seed, count: int) -> np.ndarray | None:
    """The first ``count`` (at least) standard normals of ``np.random.default_rng(seed)``,
    read-only, kept per thread (None for a seed that is not a non-negative integer): what a
    fresh :class:`LazyRng` of that seed draws, however its draws are split, so compiled code
    can take its vectors from here instead of from a generator (handing one to it costs
    20 µs a call)."""
    if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
        return None
    kept = _IDLE.__dict__.setdefault("normals", {})
    have = kept.get(seed)
    if have is None or have.size < count:
        size = max(count, 2 * (0 if have is None else have.size), 256)
        have = np.random.default_rng(seed).standard_normal(size)
        have.setflags(write=False)
        kept[seed] = have
    return have

"""Quiet solvers: what they print through Python's ``sys.stdout`` whatever their settings say,
and the warnings that repeat the status they return.

OSQP's C code prints some messages without looking at its ``verbose`` setting ("Polishing
not needed - no active set detected at optimal point" on every QP whose solution has no
active constraint, "ERROR in osqp_setup: ... non-convex" on a nonconvex one), and SCS its
setup failures ("P not PSD"); both print through ``PySys_WriteStdout``, i.e. through
``sys.stdout``. What they say is reported anyway, as the result's status. :func:`muted`
drops what the calling thread writes to ``sys.stdout`` and ``sys.stderr`` during a native
call: other threads' output passes on unchanged, and output written to the file
descriptors directly (a solver's ``printf``) is not touched (every solver here keeps that
quiet through its own settings).

:func:`quiet` also keeps the user warnings of a native call (qpsolvers' "OSQP exited with
status ...", cvxpy's "Solution may be inaccurate ...": the status the backend reports
anyway) as notes for the result's status text instead of warning them; any other warning
(a deprecation, say) is passed on.
"""

from __future__ import annotations

import sys
import threading
import warnings
from collections import Counter
from contextlib import contextmanager

__all__ = ["muted", "noted", "quiet"]

_lock = threading.Lock()
_STREAMS = ("stdout", "stderr")


class _Muted:
    """A stream that drops the writes of the threads in ``threads`` and passes the rest on."""

    def __init__(self, stream):
        self.stream = stream
        self.threads: Counter[int] = Counter()

    def write(self, text: str) -> int:
        if threading.get_ident() in self.threads:
            return len(text)
        return self.stream.write(text)

    def __getattr__(self, name: str):
        return getattr(self.stream, name)


@contextmanager
def muted(enabled: bool = True):
    """While the block runs, what this thread writes to ``sys.stdout``/``sys.stderr`` is
    dropped (nothing changes when ``enabled`` is false, e.g. for ``verbose=True``)."""
    if not enabled:
        yield
        return
    me = threading.get_ident()
    held: list[tuple[str, _Muted]] = []
    with _lock:
        for name in _STREAMS:
            stream = getattr(sys, name)
            if stream is None:  # no console at all: nothing to mute
                continue
            if not isinstance(stream, _Muted):
                stream = _Muted(stream)
                setattr(sys, name, stream)
            stream.threads[me] += 1
            held.append((name, stream))
    try:
        yield
    finally:
        with _lock:
            for name, stream in held:
                stream.threads[me] -= 1
                if stream.threads[me] <= 0:
                    del stream.threads[me]
                # the last one out puts the stream back, unless someone has replaced it since
                if not stream.threads and getattr(sys, name) is stream:
                    setattr(sys, name, stream.stream)


@contextmanager
def quiet(enabled: bool = True):
    """:func:`muted`, and the user warnings raised in the block kept in the list it yields
    (filled when the block ends) instead of being warned; nothing changes when ``enabled``
    is false (``verbose=True``)."""
    notes: list[str] = []
    if not enabled:
        yield notes
        return
    caught: list[warnings.WarningMessage] = []
    try:
        with warnings.catch_warnings(record=True) as caught, muted():
            warnings.simplefilter("always", UserWarning)
            yield notes
    finally:
        for w in caught:
            if issubclass(w.category, UserWarning):
                notes.append(str(w.message))
            else:  # for the developer to see
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def noted(native: str, notes: list[str]) -> str:
    """A status text with the notes of :func:`quiet` appended, each once."""
    notes = list(dict.fromkeys(notes))
    return f"{native} ({'; '.join(notes)})" if notes else native

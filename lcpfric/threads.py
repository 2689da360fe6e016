"""Pinning the BLAS to a number of threads, cheaply and re-entrantly.

Pivoting and the stepper's updates are memory-bound BLAS-2 operations; a multi-threaded
BLAS only adds synchronisation to them (Lemke on Siconos' fc2d 00727 measured 2.3× slower
with OpenBLAS's default threads than on one, on a 2-core machine busy with two other
processes; 1.6× when idle). This uses threadpoolctl when it is installed, with one controller
for the process (finding the BLAS libraries costs about 1 ms, as much as a warm re-solve of a
small problem), and does nothing inside a block that already holds the same limit.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager, nullcontext

__all__ = ["blas_limit"]

_state = threading.local()
_controller = None


def _get_controller():
    global _controller
    if _controller is None:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # pragma: no cover - depends on the environment
            _controller = False
        else:
            _controller = ThreadpoolController()
    return _controller


@contextmanager
def _limited(controller, threads: int):
    prev = getattr(_state, "threads", None)
    _state.threads = threads
    try:
        with controller.limit(limits=threads, user_api="blas"):
            yield
    finally:
        _state.threads = prev


def blas_limit(threads: int | None):
    """A context manager holding the BLAS to ``threads`` (None or 0: leave it alone)."""
    if not threads or getattr(_state, "threads", None) == threads:
        return nullcontext()
    controller = _get_controller()
    if not controller:
        return nullcontext()
    return _limited(controller, threads)

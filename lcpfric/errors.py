"""The library's exceptions: one base class, one subclass per kind of failure."""

from __future__ import annotations

__all__ = ["LcpfricError", "InputError", "ModelError", "BackendNotFound", "SolveFailed",
           "MissingDependency"]


class LcpfricError(Exception):
    """Base class of every error raised by lcpfric."""


class InputError(LcpfricError, ValueError):
    """Bad data: a wrong shape, a NaN, μ < 0, an empty contact set ...

    The message names the offending field.
    """


class ModelError(LcpfricError):
    """A model that cannot be solved as posed (a body free to move rigidly with no
    rigid-body unknowns, a singular stiffness, unmatched contact nodes ...)."""


class BackendNotFound(LcpfricError, KeyError):
    """An unknown or uninstalled backend; the message lists the installed ones and the
    pip extra that brings the missing one."""

    def __str__(self) -> str:  # KeyError quotes its message; we want it plain
        return str(self.args[0]) if self.args else ""


class SolveFailed(LcpfricError):
    """A solve that did not produce a certified solution where one was required.

    ``solution`` holds the failed :class:`~lcpfric.Solution` (when there is one), so that
    nothing computed is lost.
    """

    def __init__(self, message: str, solution=None, path=None):
        super().__init__(message)
        self.solution = solution
        self.path = path


class MissingDependency(LcpfricError, ImportError):
    """An optional package a feature needs is not installed; the message names the pip
    extra that brings it (one line, as the command line prints it)."""

"""lcpfric: quasi-static frictional contact of elastic bodies as an LCP (Im & Kwak).

A tour (runs as a doctest)::

    >>> import numpy as np, lcpfric
    >>> # one contact node, a spring of flexibility 1 pressed by a gap closure of 0.5
    >>> prob = lcpfric.ContactProblem(B_nn=[[1.0]], B_nt=[[0.0]], B_tn=[[0.0]], B_tt=[[1.0]],
    ...                               mu=0.3, beta=[-0.5], F_t=[0.1])
    >>> sol = lcpfric.solve(prob.lcp())           # Lemke, the default backend
    >>> sol.found, sol.status.value
    (True, 'solved')
    >>> f = prob.forces(sol)
    >>> round(float(f.P[0]), 12), round(float(f.S_T[0]), 12)   # stick: S_T = -0.1
    (0.5, -0.1)

Follow a load history from one change of contact status to the next (paper §3–4)::

    >>> from lcpfric import springs
    >>> path = lcpfric.follow(springs.one_node(), [0.0, 1.0, -1.0, 1.0])
    >>> path.complete
    True
    >>> [(round(s.load, 6), str(e.kind)) for s, e in path.events()][1]  # first slip
    (0.3, 'status change')
"""

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # for readers and type checkers; at run time each name loads on first use
    from .backends import available_backends, solve
    from .errors import BackendNotFound, InputError, LcpfricError, ModelError, SolveFailed
    from .io import read_siconos
    from .layout import NodeStatus
    from .lcp import LCP
    from .problem import ContactProblem
    from .solution import Solution, Status
    from .stepping import LoadHistory, Path, follow

# What a user types; the records (a path's steps and events, a solution's residuals, the
# LCP's layout) are reached through their modules: lcpfric.stepping, lcpfric.certificate,
# lcpfric.layout, lcpfric.problem.
__all__ = [
    "solve",
    "follow",
    "LCP",
    "ContactProblem",
    "LoadHistory",
    "read_siconos",
    "available_backends",
    "Solution",
    "Status",
    "Path",
    "NodeStatus",
    "LcpfricError",
    "InputError",
    "ModelError",
    "BackendNotFound",
    "SolveFailed",
]
__version__ = "0.1.0"

# Where each exported name lives: ``import lcpfric`` (and so ``python -m lcpfric``) imports
# none of them until one is asked for, so that a command loads only what it runs.
_HOME = {
    "solve": "backends", "available_backends": "backends",
    "LcpfricError": "errors", "InputError": "errors", "ModelError": "errors",
    "BackendNotFound": "errors", "SolveFailed": "errors",
    "read_siconos": "io", "NodeStatus": "layout", "LCP": "lcp", "ContactProblem": "problem",
    "Solution": "solution", "Status": "solution",
    "LoadHistory": "stepping", "Path": "stepping", "follow": "stepping",
}


def __getattr__(name: str):
    home = _HOME.get(name)
    if home is not None:
        value = getattr(importlib.import_module(f".{home}", __name__), name)
        globals()[name] = value
        return value
    if not name.startswith("_"):  # a submodule reached as an attribute (``lcpfric.io``)
        try:
            return importlib.import_module(f".{name}", __name__)
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{name}":
                raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOME))

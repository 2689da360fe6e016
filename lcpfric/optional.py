"""Optional dependencies: imported where a feature needs them, with an error that says how
to install them."""

from __future__ import annotations

import importlib
import importlib.util

from .errors import MissingDependency

__all__ = ["require", "check"]


def _message(module: str, extra: str, what: str) -> str:
    return (f"{what} needs the package {module!r}, which is not installed here: "
            f"`pip install 'lcpfric[{extra}]'` brings it")


def check(module: str, extra: str, what: str) -> None:
    """Raise :class:`~lcpfric.errors.MissingDependency` unless ``module`` can be imported."""
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        raise MissingDependency(_message(module, extra, what))


def require(module: str, extra: str, what: str):
    """``module`` imported, or :class:`~lcpfric.errors.MissingDependency` naming the pip
    ``extra`` that brings it and ``what`` needs it."""
    check(module.split(".")[0], extra, what)
    return importlib.import_module(module)

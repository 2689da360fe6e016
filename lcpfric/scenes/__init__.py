"""Scenes: functions that build a problem and its load history, listed in one table.

``SCENES`` maps a scene's name to the module and function that run it from the command
line (``lcpfric run NAME``), imported only when asked for.

==========  ==========================================================================
``layer``   Example 1: a layer on a half-plane under a periodic tangential force
            (:func:`lcpfric.scenes.layer.layer`, report :mod:`lcpfric.scenes.report`)
``valve``   Example 2: valve, cotter and retainer, axisymmetric, under two periodic
            spring forces (:func:`lcpfric.scenes.valve.valve_cotter`, report
            :mod:`lcpfric.scenes.valve_report`)
==========  ==========================================================================
"""

from __future__ import annotations

import importlib

from ..errors import InputError

__all__ = ["SCENES", "run_cli"]

#: name → (module, command-line entry point taking the parsed arguments, one-line summary)
SCENES: dict[str, tuple[str, str, str]] = {
    "layer": ("lcpfric.scenes.report", "cli",
              "Example 1: a layer pressed on a half-plane under a periodic tangential force"),
    "valve": ("lcpfric.scenes.valve_report", "cli",
              "Example 2: valve, cotter and retainer under two periodic spring forces"),
}


def run_cli(args) -> int:
    """Run scene ``args.scene`` for ``lcpfric run`` (its exit status)."""
    if args.scene not in SCENES:
        raise InputError(f"scene {args.scene!r} is unknown; known scenes: {sorted(SCENES)}")
    module, func, _ = SCENES[args.scene]
    return getattr(importlib.import_module(module), func)(args)

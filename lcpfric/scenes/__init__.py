"""Scenes: functions that build a problem and its load history, listed in one table."""

from __future__ import annotations

from ..errors import InputError

SCENES: dict[str, str] = {}


def run_cli(args) -> int:
    if args.scene not in SCENES:
        raise InputError(f"scene {args.scene!r} is unknown; known scenes: {sorted(SCENES)}")
    raise NotImplementedError

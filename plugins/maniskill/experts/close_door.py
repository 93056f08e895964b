"""Scripted expert for CloseDoor-v1: push the open door shut with the closed fingers."""

from __future__ import annotations

from typing import Any, Iterator

from ..tasks.base import ExpertKeyframe
from .common import unwrap
from .parts_hinges import door_close


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach (hover) -> approach (beside the door) -> revolve-in (door)."""
    env = unwrap(sim)
    yield from door_close(env, env.cabinet, env.SPEC, "door", env.PUSH_RADIUS, steps=env.STEPS, hover=env.HOVER)

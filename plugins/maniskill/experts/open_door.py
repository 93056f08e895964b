"""Scripted expert for OpenDoor-v1: grasp the handle bar from above, swing the door out."""

from __future__ import annotations

from typing import Any, Iterator

from ..tasks.base import ExpertKeyframe
from .common import unwrap
from .parts_hinges import door_open


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach (over the handle) -> grasp (handle) -> revolve-out (door)."""
    env = unwrap(sim)
    yield from door_open(env, env.cabinet, env.SPEC, "handle", env.TARGET, steps=env.STEPS)

"""Scripted expert for OpenBox-v1: grasp the front flap, swing the lid open about its hinge."""

from __future__ import annotations

from typing import Any, Iterator

from ..tasks.base import ExpertKeyframe
from .common import unwrap
from .parts_surface import lid_flip_open


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach (in front of the flap) -> grasp (the flap) -> flip-open (about the hinge)."""
    env = unwrap(sim)
    yield from lid_flip_open(env, env.box, env.SPEC, "lid", env.TARGET)

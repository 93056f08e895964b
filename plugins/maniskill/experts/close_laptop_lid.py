"""Scripted expert for CloseLaptopLid-v1: press the open screen down shut from above."""

from __future__ import annotations

from typing import Any, Iterator

from ..tasks.base import ExpertKeyframe
from .common import unwrap
from .parts_surface import lid_press


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach (over the lid) -> flip-close (straight down)."""
    env = unwrap(sim)
    yield from lid_press(env, env.laptop, env.SPEC, "screen", env.PRESS_INSET, env.APPROACH_CLEARANCE)

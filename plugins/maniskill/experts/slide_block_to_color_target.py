"""Scripted expert for SlideBlockToColorTarget-v1: push the block onto the named target."""

from __future__ import annotations

from typing import Any, Iterator

from ..tasks.base import ExpertKeyframe
from .common import unwrap
from .parts_surface import push


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach (hover) -> approach (beside the block) -> push / slide (onto the target)."""
    env = unwrap(sim)
    yield from push(env, env.block, "block", env.goal, env.BLOCK_HALF)

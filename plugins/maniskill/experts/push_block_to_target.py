"""Scripted expert for PushBlockToTarget-v1: push the block forward onto the target."""

from __future__ import annotations

from typing import Any, Iterator

from ..tasks.base import ExpertKeyframe
from .common import unwrap
from .parts_surface import push


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach (hover) -> approach (behind the block) -> push (onto the target)."""
    env = unwrap(sim)
    yield from push(env, env.block, "block", env.goal, env.BLOCK_HALF, phase="push")

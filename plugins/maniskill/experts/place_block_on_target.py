"""Scripted expert for PlaceBlockOnTarget-v1: pick the block, carry it over the named pad,
set it down."""

from __future__ import annotations

from typing import Any, Iterator

from ..tasks.base import ExpertKeyframe
from .common import box_grasp_closing, unwrap
from .parts_insertion import align_insert, approach_grasp_lift

#: Height of the block's bottom above the table while it is carried over the pad (m).
CARRY = 0.06
#: Height of the block's bottom above the table when it is released (m).
RELEASE_GAP = 0.004


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> place."""
    env = unwrap(sim)
    h = env.BLOCK_HALF
    target = env.target_center()
    pre = target + [0.0, 0.0, CARRY + h]
    final = target + [0.0, 0.0, RELEASE_GAP + h]
    yield from approach_grasp_lift(env, env.block, "block", env.grasp_point(), box_grasp_closing(env, env.block),
                                   lift_z=pre[2])
    yield from align_insert(env, env.block, "block", "target", pre, final, level=True, final_phase="place",
                            adjust=False)

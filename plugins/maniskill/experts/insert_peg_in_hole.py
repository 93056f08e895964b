"""Scripted expert for InsertPegInHole-v1: pick the peg, carry it over the matching hole,
align it, push it into the pocket and let go."""

from __future__ import annotations

from typing import Any, Iterator

from ..tasks.base import ExpertKeyframe
from ..tasks.parts_insertion import yaw_of
from .common import box_grasp_closing, pose_of, tcp_closing_axis, unwrap
from .parts_insertion import align_insert, approach_grasp_lift, nearest_yaw, symmetric_yaws

#: Height of the peg's bottom above the block's top before it is pushed in (m).
CLEARANCE = 0.015
#: Height of the peg's bottom above the pocket's floor when it is released (m).
RELEASE_GAP = 0.008


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> pose-adjust -> insert."""
    env = unwrap(sim)
    peg, h = env.peg, env.PEG_HALF_H
    top = env.hole_top()
    pre = top + [0.0, 0.0, CLEARANCE + h]
    final = top + [0.0, 0.0, env.FLOOR + RELEASE_GAP + h - env.BLOCK_TOP]
    closing = tcp_closing_axis(env) if env.target == "round" else box_grasp_closing(env, peg)
    yield from approach_grasp_lift(env, peg, "peg", env.grasp_point(), closing, lift_z=pre[2] + 0.02)

    def yaw_delta(e):
        if e.target == "round":
            return 0.0
        return nearest_yaw(yaw_of(pose_of(e.peg).q), symmetric_yaws(yaw_of(pose_of(e.block).q), 4))

    yield from align_insert(env, peg, "peg", "block", pre, final, yaw_delta, level=True)

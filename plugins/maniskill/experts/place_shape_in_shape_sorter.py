"""Scripted expert for PlaceShapeInShapeSorter-v1: pick the named shape, carry it over its
hole, turn it to the hole's yaw, lower it into the hole and let go."""

from __future__ import annotations

from typing import Any, Iterator


from ..tasks.base import ExpertKeyframe
from ..tasks.parts_insertion import yaw_of
from .common import box_grasp_closing, pose_of, tcp_closing_axis, unwrap
from .parts_insertion import align_insert, approach_grasp_lift, nearest_yaw, symmetric_yaws

#: Height of the shape's bottom above the plate before it is lowered in (m).
CLEARANCE = 0.015
#: How far the shape's bottom goes below the plate's underside before release (m).
DEPTH = 0.005


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> pose-adjust -> insert."""
    env = unwrap(sim)
    shape, name = env.shape, env.target
    h = env.SHAPE_HALF_H
    top = env.hole_top()
    pre = top + [0.0, 0.0, CLEARANCE + h]
    final = top + [0.0, 0.0, -2 * env.PLATE_HALF_T - DEPTH + h]
    closing = tcp_closing_axis(env) if name == "cylinder" else box_grasp_closing(env, shape)
    yield from approach_grasp_lift(env, shape, name, env.grasp_point(), closing, lift_z=pre[2] + 0.02)

    def yaw_delta(e):
        if e.hole_symmetry() == 0:
            return 0.0
        return nearest_yaw(e.shape_yaw(), symmetric_yaws(yaw_of(pose_of(e.sorter).q), e.hole_symmetry()))

    yield from align_insert(env, shape, name, "shape sorter", pre, final, yaw_delta, level=True)

"""Scripted expert for InsertOntoSquarePeg-v1: grasp the ring by its tab, carry it over
the named peg, turn it to the peg's yaw, lower it down the peg and let go."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from ..tasks.base import ExpertKeyframe
from ..tasks.parts_insertion import yaw_of
from .common import pose_of, unwrap
from .parts_insertion import align_insert, approach_grasp_lift, nearest_yaw, symmetric_yaws

#: Height of the ring's bottom above the peg's top before it is lowered (m).
CLEARANCE = 0.02
#: Height of the ring's bottom above the base when it is released (m).
RELEASE_GAP = 0.015


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> pose-adjust -> insert."""
    env = unwrap(sim)
    R = pose_of(env.ring).to_transformation_matrix()[:3, :3]
    top = env.peg_top()
    h = env.RING_HALF_H
    pre = top + [0.0, 0.0, CLEARANCE + h]
    final = np.array([top[0], top[1], env.base_top_z() + RELEASE_GAP + h])
    # close across the tab (the ring's y axis)
    yield from approach_grasp_lift(env, env.ring, "ring", env.grasp_point(), R[:, 1], lift_z=pre[2] + 0.02)

    def yaw_delta(e):
        # the square ring fits the square peg at any of four yaws: turn by at most 45 degrees
        return nearest_yaw(yaw_of(pose_of(e.ring).q), symmetric_yaws(e.peg_yaw(), 4))

    yield from align_insert(env, env.ring, "ring", "peg", pre, final, yaw_delta, level=True)

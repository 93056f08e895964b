"""Scripted expert for StackCube-v1: stack the red cube on the green cube."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import above, back_off, box_grasp_closing, keyframe, np_vec, top_down_grasp, unwrap

#: Clearance above the target cube's top at which the carried cube is held before it is
#: lowered; 5 cm clears the target cube whatever the carried cube's tilt in the hand.
PRE_PLACE_CLEARANCE = 0.05
#: Gap left under the carried cube when it is released: releasing in contact would press
#: the stack; a few millimetres' drop settles within the 5 mm success band.
RELEASE_GAP = 0.003


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer (over cube B) -> place (on cube B)."""
    env = unwrap(sim)
    a, b = env.cubeA, env.cubeB
    grasp = top_down_grasp(env, np_vec(a.pose.p), box_grasp_closing(env, a))
    yield keyframe(back_off(grasp, 0.05), True, "approach", "red cube")
    yield keyframe(grasp, False, "grasp", "red cube", ignore_collisions=True)
    yield keyframe(above(grasp, 0.1), False, "lift", "red cube", ignore_collisions=True)

    h = 2 * float(np_vec(env.cube_half_size)[2])
    # closed loop: where the cube sits in the hand after the grasp and lift
    hand_to_cube = np_vec(env.agent.tcp.pose.p) - np_vec(a.pose.p)
    target = np_vec(b.pose.p) + np.array([0.0, 0.0, h])
    q = np_vec(env.agent.tcp.pose.q)
    yield keyframe(sapien.Pose(target + hand_to_cube + [0, 0, PRE_PLACE_CLEARANCE], q), False, "transfer",
                   "red cube", ignore_collisions=True)
    hand_to_cube = np_vec(env.agent.tcp.pose.p) - np_vec(a.pose.p)
    target = np_vec(b.pose.p) + np.array([0.0, 0.0, h + RELEASE_GAP])
    yield keyframe(sapien.Pose(target + hand_to_cube, q), True, "place", "green cube", ignore_collisions=True)

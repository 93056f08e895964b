"""Scripted expert for PickCube (LexiPickCube-v1): pick up the cube, carry it to the goal."""

from __future__ import annotations

from typing import Any, Iterator

import sapien

from ..tasks.base import ExpertKeyframe
from .common import back_off, box_grasp_closing, keyframe, np_vec, top_down_grasp, unwrap

#: Height the cube is lifted to before it is carried to the goal; goals lower than this
#: are reached by the transfer, so the cube never drags along the table.
LIFT_HEIGHT = 0.08


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer (to the goal marker)."""
    env = unwrap(sim)
    cube_p = np_vec(env.cube.pose.p)
    grasp = top_down_grasp(env, cube_p, box_grasp_closing(env, env.cube))
    yield keyframe(back_off(grasp, 0.05), True, "approach", "cube")
    yield keyframe(grasp, False, "grasp", "cube", ignore_collisions=True)
    goal = np_vec(env.goal_site.pose.p)
    # closed loop: carry the cube's actual offset in the hand, not the planned one
    offset = np_vec(env.agent.tcp.pose.p) - np_vec(env.cube.pose.p)
    lift_z = max(LIFT_HEIGHT, goal[2]) + offset[2]
    yield keyframe(sapien.Pose([*np_vec(env.agent.tcp.pose.p)[:2], lift_z], grasp.q), False, "lift", "cube",
                   ignore_collisions=True)
    offset = np_vec(env.agent.tcp.pose.p) - np_vec(env.cube.pose.p)
    yield keyframe(sapien.Pose(goal + offset, grasp.q), False, "transfer", "cube", ignore_collisions=True)

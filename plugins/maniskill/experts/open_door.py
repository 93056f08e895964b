"""Scripted expert for OpenDoor-v1: grasp the door's bar handle horizontally, then swing
the hand about the hinge axis (one keyframe: a rotation about a fixed axis, which the
executor's screw planner follows as an arc)."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import keyframe, tcp_pose, unwrap
from .parts_containers import PRE_GRASP, back_along, handle_grasp, reachable_variant, turned_about

#: How far the expert swings the door (radians; success needs 45 degrees), in
#: ``STEPS`` equal keyframes: a single 65-degree screw motion is refused by the planner
#: (it falls back to RRT, whose path lets go of the handle).
SWING = np.deg2rad(66)
STEPS = 3
FLIP = True


def grasp_pose(env: Any) -> sapien.Pose:
    return handle_grasp(env, env.door.pose.sp, env.FRAME.door_handle())


def pre_grasp_pose(env: Any) -> sapien.Pose:
    return back_along(grasp_pose(env), PRE_GRASP)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> revolve-out (x STEPS)."""
    env = unwrap(sim)
    grasp = grasp_pose(env)
    if FLIP:
        grasp = grasp * sapien.Pose(q=[0.0, 0.0, 0.0, 1.0])
    pre = reachable_variant(env, back_along(grasp, PRE_GRASP), grasp)
    grasp = sapien.Pose(grasp.p, pre.q)
    yield keyframe(pre, True, "approach", "door handle")
    yield keyframe(grasp, False, "grasp", "door handle", ignore_collisions=True)
    for _ in range(STEPS):
        start = tcp_pose(env)  # closed loop: swing from where the hand holds the handle
        yield keyframe(turned_about(start, env.hinge_world(), np.array([0.0, 0.0, 1.0]), SWING / STEPS), False,
                       "revolve-out", "door", ignore_collisions=True)

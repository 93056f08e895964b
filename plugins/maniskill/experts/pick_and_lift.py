"""Scripted expert for PickAndLift-v1: grasp the named block, lift it into the marker."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import keyframe, np_vec, tcp_pose, unwrap
from .parts_transport import actor_yaw, closing_for_yaw, grasp_candidates, pregrasp_point, top_down_pose


def grasp_center(env: Any) -> np.ndarray:
    return np_vec(env.block.pose.p) + np.array([0.0, 0.0, env.BLOCK_HALF])


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift (closed loop: the block's offset in the hand is re-read)."""
    env = unwrap(sim)
    closings = grasp_candidates(closing_for_yaw(actor_yaw(env.block)), 4)
    grasp = top_down_pose(env, grasp_center(env), closings + [-c for c in closings])
    yield keyframe(sapien.Pose(pregrasp_point(grasp_center(env)), grasp.q), True, "approach", "block")
    yield keyframe(grasp, False, "grasp", "block", ignore_collisions=True)
    tcp = tcp_pose(env)
    centre = np_vec(env.block.pose.p) + np.array([0.0, 0.0, env.BLOCK_HALF])
    offset = np.asarray(tcp.p) - centre
    goal = np_vec(env.goal.pose.p)
    yield keyframe(sapien.Pose(goal + offset, tcp.q), False, "lift", "block", ignore_collisions=True)

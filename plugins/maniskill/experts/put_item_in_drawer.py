"""Scripted expert for PutItemInDrawer-v1: open the named drawer (the open_drawer steps,
letting go of the handle at the end of the pull), then a top-down pick of the block on
the cabinet's top and a place into the opened part of the drawer.

The transfer keeps the block at its lift height (above the cabinet's top) until it is
over the drawer, and the place goes straight down into it, so the block never meets the
cabinet's front edge or the handles above the drawer.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import back_off, first_reachable, keyframe, pose_of, tcp_pose, top_down_grasp, unwrap
from .open_drawer import open_drawer

#: How far the drawer is pulled out (m; travel 0.18).
PULL_DISTANCE = 0.16
#: Where the block goes, in the drawer's frame: this far behind its front panel (the
#: opened part is ~0.15 m long; the hand's thin side stays clear of the handle above).
BLOCK_TARGET_X = 0.05
#: How far the block is lifted off the cabinet's top (m).
LIFT = 0.05
PRE = 0.05
RELEASE_GAP = 0.004


def block_grasp(env: Any) -> sapien.Pose:
    R = env.cabinet_pose().to_transformation_matrix()[:3, :3]
    return top_down_grasp(env, np.asarray(env.block.pose.sp.p), R[:, 1])


def block_pre_grasp(env: Any) -> sapien.Pose:
    return back_off(block_grasp(env), PRE)


def _tcp_for_block_at(env: Any, center: np.ndarray) -> sapien.Pose:
    """The TCP pose (orientation kept) that puts the held block's centre at ``center``."""
    tcp = tcp_pose(env)
    in_hand = tcp.inv() * pose_of(env.block)
    R = tcp.to_transformation_matrix()[:3, :3]
    return sapien.Pose(np.asarray(center) - R @ np.asarray(in_hand.p), tcp.q)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    env = unwrap(sim)
    i = env.target
    yield from open_drawer(env, i, PULL_DISTANCE, release=True)
    grasp = block_grasp(env)
    pre = first_reachable(env, [back_off(grasp, PRE), back_off(grasp * sapien.Pose(q=[0.0, 0.0, 0.0, 1.0]), PRE)])
    grasp = sapien.Pose(grasp.p, pre.q)  # grasp with the hand turned the way the approach ended up
    yield keyframe(pre, True, "approach", "block")
    yield keyframe(grasp, False, "grasp", "block", ignore_collisions=True)
    lift_z = env.block_start_z + LIFT
    yield keyframe(_tcp_for_block_at(env, np.asarray(env.block.pose.sp.p)[:2].tolist() + [lift_z]), False,
                   "lift", "block", ignore_collisions=True)
    drawer = env.drawer_links[i].pose.sp
    floor = env.CABINET.drawer_inner(i)[0][2]
    target = np.asarray((drawer * sapien.Pose([BLOCK_TARGET_X, 0.0, floor + env.BLOCK_HALF + RELEASE_GAP])).p)
    yield keyframe(_tcp_for_block_at(env, [target[0], target[1], lift_z]), False, "transfer", "block",
                   ignore_collisions=True)
    yield keyframe(_tcp_for_block_at(env, target), True, "place", "drawer", ignore_collisions=True)

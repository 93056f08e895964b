"""Scripted expert for OpenDrawer-v1: grasp the named drawer's handle, pull it out."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import keyframe, tcp_pose, unwrap
from .parts_containers import PRE_GRASP, back_along, handle_grasp, reachable_variant, shifted

#: How far the expert pulls the drawer (m); success needs 0.1.
PULL_DISTANCE = 0.15


def grasp_pose(env: Any, i: int | None = None) -> sapien.Pose:
    """The grasp pose on drawer ``i``'s handle (default: the named drawer)."""
    i = env.target if i is None else i
    return handle_grasp(env, env.drawer_links[i].pose.sp, env.CABINET.drawer_handle(i))


def pre_grasp_pose(env: Any, i: int | None = None) -> sapien.Pose:
    return back_along(grasp_pose(env, i), PRE_GRASP)


def pull_direction(env: Any) -> np.ndarray:
    """The drawers' opening direction (the cabinet's -x axis) in the world."""
    return -env.cabinet_pose().to_transformation_matrix()[:3, 0]


def open_drawer(env: Any, i: int, distance: float, release: bool = False) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> pull for drawer ``i`` (``release``: open the hand after the pull)."""
    grasp = grasp_pose(env, i)
    pre = reachable_variant(env, back_along(grasp, PRE_GRASP), grasp)
    # grasp with the hand turned the way the approach ended up
    grasp = sapien.Pose(grasp.p, pre.q)
    yield keyframe(pre, True, "approach", "drawer handle")
    yield keyframe(grasp, False, "grasp", "drawer handle", ignore_collisions=True)
    # closed loop: pull from where the hand actually holds the handle
    start = tcp_pose(env)
    yield keyframe(shifted(sapien.Pose(start.p, grasp.q), pull_direction(env) * distance), release, "pull",
                   "drawer", ignore_collisions=True)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    env = unwrap(sim)
    yield from open_drawer(env, env.target, PULL_DISTANCE)

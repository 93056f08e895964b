"""Scripted expert for CloseDrawer-v1: the closed fingers, pointing down, go down in front
of the open drawer's handle bar and push it in along the cabinet's axis until shut.

The hand stays top-down (the Panda's start orientation, turned about the vertical only)
with its fingers closing along the cabinet's y axis, so its thin side (6 cm) faces the
cabinet and it never reaches the cabinet's front while the bar (4 cm out) is pushed home.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from ..tasks.parts_containers import HANDLE_HALF
from .common import above, keyframe, top_down_grasp, unwrap
from .parts_containers import turned_about

#: Gap between the fingers and the bar's front face before the push.
PRE_PUSH = 0.04
#: Height of the hover above the pre-push pose.
HOVER = 0.12
#: The TCP goes this far below the bar's centre (the fingers reach up from the TCP).
BELOW_BAR = 0.012
#: Half the closed fingers' thickness along the push.
FINGER_HALF = 0.0105
#: Aim this far past the bar's front face at the closed position (pushes it home).
PUSH_PAST = 0.008
#: The hand is tilted this far (radians) from pointing down, fingertips toward the
#: cabinet, so the hand body trails behind the fingers and cannot touch the handle of the
#: drawer above before the pushed drawer is home.
TILT = 0.3


def _push_pose(env: Any, frame: sapien.Pose, i: int, along: float) -> sapien.Pose:
    """The TCP with the fingers' front face at drawer ``i``'s bar front face (drawer frame
    ``frame``) plus ``along`` metres into the cabinet."""
    h = env.CABINET.drawer_handle(i)
    local = np.array([h[0] - HANDLE_HALF - FINGER_HALF + along, h[1], h[2] - BELOW_BAR])
    R = frame.to_transformation_matrix()[:3, :3]
    pose = top_down_grasp(env, np.asarray((frame * sapien.Pose(local)).p), R[:, 1])
    # turn about the closing axis through the TCP, so the approach axis leans toward +x
    tilt = turned_about(pose, pose.p, R[:, 1], TILT)
    if tilt.to_transformation_matrix()[:3, 2] @ R[:, 0] < 0:
        tilt = turned_about(pose, pose.p, R[:, 1], -TILT)
    return tilt


def pre_push_pose(env: Any) -> sapien.Pose:
    i = env.target
    return _push_pose(env, env.drawer_links[i].pose.sp, i, -PRE_PUSH)


def hover_pose(env: Any) -> sapien.Pose:
    return above(pre_push_pose(env), HOVER)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    env = unwrap(sim)
    i = env.target
    # gripper_open=False: the fingers close at the hover, before any contact
    yield keyframe(hover_pose(env), False, "approach", "drawer handle")
    yield keyframe(pre_push_pose(env), False, "approach", "drawer handle", ignore_collisions=True)
    # where the bar is when the drawer is shut: the drawer frame at q = 0 is the cabinet's
    # frame raised to the drawer's compartment
    closed = env.cabinet_pose() * sapien.Pose([0.0, 0.0, env.CABINET.drawer_compartments()[i][0]])
    yield keyframe(_push_pose(env, closed, i, PUSH_PAST), False, "push", "drawer", ignore_collisions=True)

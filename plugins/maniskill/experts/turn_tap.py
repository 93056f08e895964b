"""Scripted expert for TurnTap-v1: grasp the named handle's bar from above and turn it 90 degrees.

The grasp is centred on the handle's axis, so turning the wrist's last joint turns the
handle about its own axis; of the two grasps across the bar, the one that leaves the
wrist room for the turn is used.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import back_off, keyframe, unwrap
from .parts_mechanisms import grasp_for_turn, wrist_turned

PRE = 0.05
#: The turn, radians of the last joint (positive turns the hand clockwise seen from above).
TURN = np.pi / 2


def pregrasp_pose(env: Any) -> sapien.Pose:
    """Where the approach ends (position only: what the approach phase check compares with)."""
    return sapien.Pose(env.bar_center(env.side) + np.array([0.0, 0.0, PRE]))


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> rotate."""
    env = unwrap(sim)
    side = env.side
    turn = -TURN if side == "left" else TURN  # left opens counter-clockwise
    yaw = env.handle_yaw(side)  # the bar lies along the handle's y: close along its x
    grasp = grasp_for_turn(env, env.bar_center(side), turn, yaws=[yaw, yaw + np.pi])
    yield keyframe(back_off(grasp, PRE), True, "approach", f"{side} tap handle")
    yield keyframe(grasp, False, "grasp", f"{side} tap handle", ignore_collisions=True)
    yield keyframe(wrist_turned(env, turn), False, "rotate", f"{side} tap handle", ignore_collisions=True)

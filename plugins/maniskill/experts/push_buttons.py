"""Scripted expert for PushButtons-v1: press each named button in turn with the closed gripper."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import unwrap
from .parts_mechanisms import HOVER, TIP_BELOW_TCP, press_down

#: How far below the cap's rest top the fingertips go: the full travel plus a little, so
#: the cap reaches its limit (the arm stops a few millimetres short, held by the cap).
PRESS_DEPTH = 0.015


def hover_pose(env: Any, i: int) -> sapien.Pose:
    """The approach pose over button ``i`` (what the approach phase check compares with)."""
    return sapien.Pose(env.cap_top(i) + np.array([0.0, 0.0, HOVER + TIP_BELOW_TCP]), env.agent.tcp.pose.sp.q)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """(approach -> press) per named button."""
    env = unwrap(sim)
    for i in list(env.targets):
        yield from press_down(env, env.cap_top(i), PRESS_DEPTH, f"{env.colors[i]} button")

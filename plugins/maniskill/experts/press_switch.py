"""Scripted expert for PressSwitch-v1: press the rocker's raised end down with the closed gripper."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import unwrap
from .parts_mechanisms import HOVER, TIP_BELOW_TCP, down_pose, press_down

#: How far past the "on" position of the press point the fingertips aim. The executor
#: stops a keyframe once within 1 cm of its pose, so the aim is deep enough that the
#: rocker's "on" stop, not that tolerance, ends the press (the keyframe then reports
#: timed_out a millimetre or two short of its pose: the switch holds the hand up).
OVERPRESS = 0.006


def _yaw(env: Any) -> float:
    # fingers close across the rocker (along its pivot axis): the closed fingertips form a
    # short edge along the rocker's length, all of it on the raised half
    return env.yaw() + np.pi / 2


def hover_pose(env: Any) -> sapien.Pose:
    """The approach pose over the raised end (what the approach phase check compares with)."""
    top = env.press_point(-env.ANGLE)
    return down_pose(env, top + np.array([0.0, 0.0, HOVER + TIP_BELOW_TCP]), _yaw(env))


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> press."""
    env = unwrap(sim)
    top = env.press_point(-env.ANGLE)
    depth = top[2] - env.press_point(env.ANGLE)[2] + OVERPRESS
    yield from press_down(env, top, depth, "switch", yaw=_yaw(env))

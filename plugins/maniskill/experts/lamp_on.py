"""Scripted expert for LampOn-v1: press the button on the lamp's base with the closed gripper."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import unwrap
from .parts_mechanisms import HOVER, TIP_BELOW_TCP, down_pose, press_down
from .push_buttons import PRESS_DEPTH


def _yaw(env: Any) -> float:
    # the hand is long along its closing axis: keep that axis across the button-to-pole
    # line, so the hand's narrow side faces the lamp's shade
    return env.yaw() + np.pi / 2


def hover_pose(env: Any) -> sapien.Pose:
    """The approach pose over the button (what the approach phase check compares with)."""
    return down_pose(env, env.cap_top() + np.array([0.0, 0.0, HOVER + TIP_BELOW_TCP]), _yaw(env))


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> press."""
    env = unwrap(sim)
    yield from press_down(env, env.cap_top(), PRESS_DEPTH, "lamp button", yaw=_yaw(env))

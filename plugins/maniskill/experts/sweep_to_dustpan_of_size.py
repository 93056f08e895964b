"""Scripted expert for SweepToDustpanOfSize-v1: grasp the broom by its handle, set its head
down behind the dirt across the named dustpan's axis, sweep along the axis into the pan.

Broom placements are converted to TCP poses from the broom's measured pose in the hand
(closed loop against slip in the grasp).
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import above, keyframe, np_vec, pose_of, top_down_grasp, unwrap
from .parts_surface import held_tool_tcp, unit_xy

#: Where the hand grasps the handle: this far from the handle's centre toward the head,
#: near the broom's centre of mass (a grasp further back lets the head droop in the hand).
GRASP_AT = 0.03
#: Gap between the head and the nearest dirt cube when the head is set down.
GAP = 0.02
#: Height of the broom's bottom above the table while sweeping (the dustpans' floor is 4 mm).
CLEARANCE = 0.007
#: How far short of the dustpan's back wall the head's front face stops.
END_MARGIN = 0.045
PRE_GRASP = 0.05
LIFT = 0.1
HOVER = 0.07


def broom_grasp_pose(env: Any) -> sapien.Pose:
    R = pose_of(env.broom).to_transformation_matrix()[:3, :3]
    p = np_vec(env.broom.pose.p) + R[:, 0] * GRASP_AT
    return top_down_grasp(env, p, R[:, 1])


def sweep_dir(env: Any) -> np.ndarray:
    """The named dustpan's axis (into the pan); the sweep runs along it, through its centre."""
    return unit_xy(env.pan.to_transformation_matrix()[:3, 0])


def _head_front(env: Any) -> float:
    """Distance from the broom's origin (the handle's centre) to the head's front face."""
    return env.HANDLE_HALF[0] + 2 * env.HEAD_HALF[0]


def _broom_pose(env: Any, front: np.ndarray) -> sapien.Pose:
    """The broom with its head's front face centred at ``front`` (xy), facing the sweep."""
    d = sweep_dir(env)
    c = np.asarray(front, dtype=np.float64) - d * _head_front(env)
    c[2] = env.HANDLE_HALF[2] + CLEARANCE
    yaw = float(np.arctan2(d[1], d[0]))
    return sapien.Pose(c, [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def sweep_start(env: Any) -> sapien.Pose:
    """The broom's pose with its head set down just behind the dirt."""
    d = sweep_dir(env)
    c = np.asarray(env.pan.p)
    back = min(float((np_vec(x.pose.p) - c) @ d) for x in env.dirt)  # the rearmost cube
    return _broom_pose(env, c + d * (back - env.DIRT_HALF - GAP))


def sweep_end(env: Any) -> sapien.Pose:
    """The broom's pose with its head inside the named dustpan."""
    d = sweep_dir(env)
    wall = np.asarray(env.pan.p) + d * env.PAN_FLOOR[0]
    return _broom_pose(env, wall - d * END_MARGIN)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer (over) -> transfer (down) -> wipe (sweep)."""
    env = unwrap(sim)
    grasp = broom_grasp_pose(env)
    yield keyframe(above(grasp, PRE_GRASP), True, "approach", "broom")
    yield keyframe(grasp, False, "grasp", "broom", ignore_collisions=True)
    yield keyframe(above(grasp, LIFT), False, "lift", "broom", ignore_collisions=True)
    start = sweep_start(env)
    yield keyframe(held_tool_tcp(env, env.broom, above(start, HOVER)), False, "transfer", "broom",
                   ignore_collisions=True)
    yield keyframe(held_tool_tcp(env, env.broom, start), False, "transfer", "broom", ignore_collisions=True)
    yield keyframe(held_tool_tcp(env, env.broom, sweep_end(env)), False, "wipe", "dirt", ignore_collisions=True)

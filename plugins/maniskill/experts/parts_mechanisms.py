"""Expert building blocks of the "mechanisms" family: pressing a button or a switch with
the closed gripper, and turning a held part about a joint axis.

A press is two keyframes: an approach to a hover pose straight above (or in front of)
the contact point with the gripper closed (the two fingertips form one flat pusher),
then the press itself, a straight move along the contact normal to a depth that drives
the part to its travel limit.
"""

from __future__ import annotations

from typing import Any, Iterator, Sequence

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import keyframe, np_vec, top_down_grasp, yaw_closing

#: Height of the hover pose above a contact point.
HOVER = 0.05
#: Distance from the TCP to the lowest point of the closed fingertips (measured: the
#: closed fingertips reach about 9 mm below the TCP).
TIP_BELOW_TCP = 0.009


def down_pose(env: Any, point: np.ndarray, yaw: float | None = None) -> sapien.Pose:
    """A pointing-down TCP pose at ``point`` (closing axis at ``yaw``, or the current one)."""
    closing = yaw_closing(yaw) if yaw is not None else np_vec(env.agent.tcp.pose.sp.to_transformation_matrix()[:3, 1])
    return top_down_grasp(env, np.asarray(point, dtype=np.float64), closing)


def press_down(env: Any, top: np.ndarray, depth: float, obj: str, hover: float = HOVER,
               yaw: float | None = None) -> Iterator[ExpertKeyframe]:
    """approach (hover ``hover`` above ``top``, gripper closed) -> press (``depth`` below ``top``)."""
    top = np.asarray(top, dtype=np.float64)
    yield keyframe(down_pose(env, top + [0.0, 0.0, hover + TIP_BELOW_TCP], yaw), False, "approach", obj)
    yield keyframe(down_pose(env, top + [0.0, 0.0, TIP_BELOW_TCP - depth], yaw), False, "press", obj,
                   ignore_collisions=True)


def ik_qpos(env: Any, pose: sapien.Pose) -> np.ndarray | None:
    """Joint positions that put the TCP at ``pose`` (None when IK fails)."""
    from .common import _ik_planner

    planner = _ik_planner(env)
    qpos = np_vec(env.agent.robot.get_qpos())
    local = env.agent.robot.pose.sp.inv() * pose
    status, sols = planner.IK(np.concatenate([local.p, local.q]), qpos)
    if status != "Success":
        return None
    full = qpos.copy()
    full[:7] = np.asarray(sols[0])[:7]  # the arm's 7 joints (the fingers keep their opening)
    return full


#: The Panda's last (wrist) joint limits, radians.
WRIST_LIMITS = (-2.8973, 2.8973)


def grasp_for_turn(env: Any, center: np.ndarray, turn: float, candidates: int = 12,
                   yaws: Sequence[float] | None = None) -> sapien.Pose:
    """A top-down grasp of a round part at ``center`` whose wrist angle leaves room for a
    later turn of ``turn`` radians of the last joint (positive: the hand turns clockwise
    seen from above). Round parts can be grasped at any yaw, so the yaw is chosen among
    ``candidates`` such that the wrist ends the turn farthest from its limits. ``yaws``
    restricts the closing directions (a bar handle: across the bar, either way)."""
    best, best_margin = None, -np.inf
    for yaw in (yaws if yaws is not None else [np.pi * k / candidates for k in range(candidates)]):
        pose = env.agent.build_grasp_pose(np.array([0.0, 0.0, -1.0]), yaw_closing(yaw), np.asarray(center, float))
        q = ik_qpos(env, pose)
        if q is None:
            continue
        q7 = float(q[6])
        end = q7 + turn
        margin = min(q7 - WRIST_LIMITS[0], WRIST_LIMITS[1] - q7, end - WRIST_LIMITS[0], WRIST_LIMITS[1] - end)
        # prefer wrists near the middle of their range (less arm reconfiguration)
        margin -= 0.1 * abs(q7 - float(np_vec(env.agent.robot.get_qpos())[6]))
        if margin > best_margin:
            best, best_margin = pose, margin
    if best is None:
        return top_down_grasp(env, center, yaw_closing(0.0 if yaws is None else yaws[0]))
    return best


def wrist_turned(env: Any, turn: float) -> sapien.Pose:
    """The TCP pose with the last joint turned by ``turn`` radians from where it is now
    (a rotation about the TCP's own axis, which the screw planner follows exactly)."""
    from .common import tcp_pose_at

    q = np_vec(env.agent.robot.get_qpos()).copy()
    q[6] += turn
    return tcp_pose_at(env, q)

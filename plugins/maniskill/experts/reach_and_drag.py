"""Scripted expert for ReachAndDrag-v1: grasp the stick, put it behind the cube, drag the
cube onto the named target.

The stick is turned across the drag direction (cube -> target) and held with the cube
``LATERAL`` metres from the hand along the stick, so neither the fingers nor the hand
touch the cube; every stick placement is converted to a TCP pose from the stick's
measured pose in the hand (closed loop against slip in the grasp).
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import above, keyframe, np_vec, pose_of, top_down_grasp, unwrap
from .parts_surface import held_tool_tcp, unit_xy

#: Where along the stick (from its centre, along its long axis) the hand grasps it.
GRASP_S = 0.07
#: Distance along the stick from the hand to the point that meets the cube.
LATERAL = 0.12
#: Gap between the stick and the cube's far face when the stick is lowered behind it.
GAP = 0.025
#: Height of the stick's bottom above the table while it drags the cube.
CLEARANCE = 0.003
PRE_GRASP = 0.05
LIFT = 0.1
#: Height above the lowered pose at which the stick is first brought behind the cube.
HOVER = 0.07


def _yaw_axis(actor: Any) -> np.ndarray:
    return pose_of(actor).to_transformation_matrix()[:3, 0]


def stick_grasp_pose(env: Any) -> sapien.Pose:
    """The top-down grasp of the stick ``GRASP_S`` from its centre, toward the end that will
    be on the hand's side of the drag (see :func:`_across`)."""
    p = np_vec(env.stick.pose.p)
    ax = _yaw_axis(env.stick)
    if ax[1] * _across(drag_dir(env))[1] < 0:
        ax = -ax
    R = pose_of(env.stick).to_transformation_matrix()[:3, :3]
    return top_down_grasp(env, p + ax * GRASP_S, R[:, 1])


def drag_dir(env: Any) -> np.ndarray:
    return unit_xy(env.goal - np_vec(env.cube.pose.p))


def behind_point(env: Any) -> np.ndarray:
    """Where the stick's centre goes, lowered behind the cube (world frame)."""
    d = drag_dir(env)
    a = _across(d)
    cube = np_vec(env.cube.pose.p)
    line = cube - d * (env.CUBE_HALF + env.STICK_HALF[1] + GAP)
    # the cube meets the stick at (GRASP_S - LATERAL) from its centre
    p = line - a * (GRASP_S - LATERAL)
    p[2] = env.STICK_HALF[2] + CLEARANCE
    return p


def _across(d: np.ndarray) -> np.ndarray:
    """The horizontal direction across the drag toward the hand's side: the side nearer
    the robot (so the hand never reaches beyond the cube), +y when the drag is straight."""
    a = np.array([-d[1], d[0], 0.0])
    if abs(a[0]) < 0.05:
        return a if a[1] >= 0 else -a
    return a if a[0] < 0 else -a


def _stick_pose(env: Any, center: np.ndarray) -> sapien.Pose:
    """The stick at ``center`` with its grasped (+s) end toward the hand's side."""
    a = _across(drag_dir(env))
    # the stick's x axis must point to where the hand grasped it (+GRASP_S): along a
    ax_now = _yaw_axis(env.stick)
    hand_s = float((np_vec(env.agent.tcp.pose.p) - np_vec(env.stick.pose.p)) @ ax_now)
    x = a if hand_s >= 0 else -a
    yaw = float(np.arctan2(x[1], x[0]))
    return sapien.Pose(center, [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer (over) -> transfer (down) -> slide."""
    env = unwrap(sim)
    grasp = stick_grasp_pose(env)
    yield keyframe(above(grasp, PRE_GRASP), True, "approach", "stick")
    yield keyframe(grasp, False, "grasp", "stick", ignore_collisions=True)
    yield keyframe(above(grasp, LIFT), False, "lift", "stick", ignore_collisions=True)
    behind = behind_point(env)
    yield keyframe(held_tool_tcp(env, env.stick, _stick_pose(env, behind + [0, 0, HOVER])), False, "transfer",
                   "stick", ignore_collisions=True)
    yield keyframe(held_tool_tcp(env, env.stick, _stick_pose(env, behind_point(env))), False, "transfer",
                   "stick", ignore_collisions=True)
    d = drag_dir(env)
    cube = np_vec(env.cube.pose.p)
    # move the stick by the cube's remaining way to the goal
    shift = np.asarray(env.goal) - cube
    shift[2] = 0.0
    shift = d * float(shift @ d)
    end = np_vec(env.stick.pose.p) + shift
    end[2] = env.STICK_HALF[2] + CLEARANCE
    yield keyframe(held_tool_tcp(env, env.stick, _stick_pose(env, end)), False, "slide", "cube",
                   ignore_collisions=True)

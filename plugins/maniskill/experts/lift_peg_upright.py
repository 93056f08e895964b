"""Scripted expert for LiftPegUpright-v1: stand a lying peg upright on the table.

ManiSkill's solution grasps the peg off-centre with a partly closed gripper and lets it
swing upright; a keyframe's gripper is binary (open or closed), so this expert grasps the
peg at its centre with a firm grip and turns it a quarter turn with the wrist instead,
then lowers it onto its end and lets go.

Why the wrist: with the peg lying along x and the fingers closing along y, standing it
up is a quarter turn about y. Turning the hand to point away from the robot needs the
wrist-flex joint (joint 6) past its limit, so IK finds only far-away configurations and
the arm would swing through a large reconfiguration (measured: the peg is shaken out of
the hand). Turning it to point back toward the robot is joint 6 alone, a rotation about
a fixed axis that the screw planner follows exactly.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import back_off, keyframe, np_vec, tcp_pose_at, top_down_grasp, unwrap

#: TCP height for the quarter turn: the peg's half length (12 cm) below the TCP must
#: clear the table with margin while the hand swings.
ROTATE_HEIGHT = 0.25
#: Height of the peg's lower end above the table when it is released.
RELEASE_GAP = 0.003
#: Index of the Panda's wrist-flex joint in the 9-dof qpos (0-based).
WRIST_FLEX = 5


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> rotate (upright) -> place (on its end)."""
    env = unwrap(sim)
    peg = env.peg
    R = peg.pose.sp.to_transformation_matrix()[:3, :3]
    long_axis = R[:, 0]  # ManiSkill builds the peg along its local x axis
    closing = np.cross([0.0, 0.0, 1.0], long_axis)  # horizontal, across the peg
    grasp = top_down_grasp(env, np_vec(peg.pose.p), closing)
    yield keyframe(back_off(grasp, 0.05), True, "approach", "peg")
    yield keyframe(grasp, False, "grasp", "peg", ignore_collisions=True)
    lift = sapien.Pose([*grasp.p[:2], ROTATE_HEIGHT], grasp.q)
    yield keyframe(lift, False, "lift", "peg", ignore_collisions=True)

    # the quarter turn, as the pose the TCP reaches with joint 6 turned by -90 degrees
    qpos = np_vec(env.agent.robot.get_qpos()).copy()
    qpos[WRIST_FLEX] -= np.pi / 2
    turned = tcp_pose_at(env, qpos)
    yield keyframe(turned, False, "rotate", "peg", ignore_collisions=True)

    # closed loop: lower by the peg's actual lowest point, whatever slipped in the hand
    tcp = np_vec(env.agent.tcp.pose.p)
    Rp = peg.pose.sp.to_transformation_matrix()[:3, :3]
    half = np.array([env.peg_half_length, env.peg_half_width, env.peg_half_width])
    lowest = float(np_vec(peg.pose.p)[2] - np.abs(Rp[2, :]) @ half)
    target = tcp - np.array([0.0, 0.0, lowest - RELEASE_GAP])
    yield keyframe(sapien.Pose(target, turned.q), True, "place", "peg", ignore_collisions=True)

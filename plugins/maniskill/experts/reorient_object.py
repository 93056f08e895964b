"""Scripted expert for ReorientObject-v1: grasp the lying block across its middle, lift
it, turn it upright about the closing axis, carry it over the pad and stand it there.

The quarter turn is a rotation of the hand in place about its closing axis, in the sense
that leaves the fingers pointing away from the robot's base (the hand reaching forward,
horizontal): from there the carry to the pad and the set-down are reachable, whereas
the hand tipped back toward the robot cannot reach the pad. The block is then made
exactly vertical by the transfer (closed loop, from its measured pose in the hand).
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import keyframe, np_vec, pose_of, tcp_for_held, tcp_pose, unwrap
from .parts_insertion import approach_grasp_lift

#: Height of the TCP for the quarter turn (the block's half length swings below it).
ROTATE_Z = 0.2
#: Height of the block's lower end above the table while carried / when released (m).
CARRY = 0.04
RELEASE_GAP = 0.004


def _turns(env: Any) -> list[sapien.Pose]:
    """The TCP turned in place about its closing (y) axis by a quarter turn, the way that
    leaves the fingers pointing away from the robot's base (the hand reaching
    forward, horizontal)."""
    tcp = tcp_pose(env)
    base = np_vec(env.agent.robot.pose.p)
    out = np.asarray(tcp.p) - base
    out[2] = 0.0
    out /= np.linalg.norm(out)

    def turned(a: float) -> sapien.Pose:
        return tcp * sapien.Pose(q=[np.cos(a / 2), 0.0, np.sin(a / 2), 0.0])

    s = max((1.0, -1.0), key=lambda s: float(turned(s * np.pi / 2).to_transformation_matrix()[:3, 2] @ out))
    return [turned(s * np.pi / 2)]


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> rotate -> transfer -> place."""
    env = unwrap(sim)
    R = pose_of(env.block).to_transformation_matrix()[:3, :3]
    closing = R[:, 0]  # across the lying block (its long axis is its local z)
    lift_z = ROTATE_Z - 0.004
    yield from approach_grasp_lift(env, env.block, "block", env.grasp_point(), closing, lift_z=lift_z)
    # one keyframe (measured: splitting it in two halves does not make the screw planner
    # follow it, and fails more often)
    for pose in _turns(env):
        yield keyframe(pose, False, "rotate", "block", ignore_collisions=True)
    half = env.BLOCK_HALF[2]
    pad = env.pad_center()

    def block_at(z: float) -> sapien.Pose:
        # over the pad, its long axis made exactly vertical by the smallest rotation (the
        # end that points down after the turn stays down)
        pose = pose_of(env.block)
        a = pose.to_transformation_matrix()[:3, 2]
        t = np.array([0.0, 0.0, 1.0 if a[2] >= 0 else -1.0])
        axis = np.cross(a, t)
        n = float(np.linalg.norm(axis))
        if n < 1e-9:
            corr = sapien.Pose()
        else:
            ang = float(np.arctan2(n, float(a @ t)))
            corr = sapien.Pose(q=[np.cos(ang / 2), *(np.sin(ang / 2) * axis / n)])
        # turned about the vertical with the arm, so the hand keeps pointing back at the
        # robot's base over the pad as it did over the block's start
        p0 = np.asarray(pose.p)
        base = np_vec(env.agent.robot.pose.p)
        turn = np.arctan2(pad[1] - base[1], pad[0] - base[0]) - np.arctan2(p0[1] - base[1], p0[0] - base[0])
        spin = sapien.Pose(q=[np.cos(turn / 2), 0.0, 0.0, np.sin(turn / 2)])
        return sapien.Pose([pad[0], pad[1], z], (spin * corr * sapien.Pose(q=pose.q)).q)

    command = tcp_for_held(env, env.block, block_at(half + CARRY))
    yield keyframe(command, False, "transfer", "block", ignore_collisions=True)
    command = tcp_for_held(env, env.block, block_at(half + RELEASE_GAP))
    yield keyframe(command, True, "place", "target pad", ignore_collisions=True)

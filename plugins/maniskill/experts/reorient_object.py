"""Scripted expert for ReorientObject-v1: grasp the lying block across its middle, lift
it, turn it upright about the closing axis, carry it over the pad and stand it there.

The quarter turn is the wrist-flex joint alone (as LiftPegUpright's expert does): with
the block lying along x and the fingers closing across it, that tips the hand back
toward the robot and stands the block up; the way forward needs the wrist past its
limits.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import keyframe, np_vec, pose_of, tcp_for_held, tcp_pose_at, unwrap
from .parts_insertion import approach_grasp_lift

#: Height of the TCP for the quarter turn (the block's half length swings below it).
ROTATE_Z = 0.2
#: Height of the block's lower end above the table while carried / when released (m).
CARRY = 0.04
RELEASE_GAP = 0.004


#: Index of the Panda's wrist-flex joint in the 9-dof qpos (0-based).
WRIST_FLEX = 5


def _turn(env: Any) -> sapien.Pose:
    """The TCP pose with the wrist-flex joint turned a quarter turn (the hand tips back
    toward the robot: a rotation about a fixed axis, which the screw planner follows)."""
    qpos = np_vec(env.agent.robot.get_qpos()).copy()
    qpos[WRIST_FLEX] -= np.pi / 2
    return tcp_pose_at(env, qpos)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> rotate -> transfer -> place."""
    env = unwrap(sim)
    R = pose_of(env.block).to_transformation_matrix()[:3, :3]
    closing = R[:, 0]  # across the lying block (its long axis is its local z)
    lift_z = ROTATE_Z - 0.004
    yield from approach_grasp_lift(env, env.block, "block", env.grasp_point(), closing, lift_z=lift_z)
    yield keyframe(_turn(env), False, "rotate", "block", ignore_collisions=True)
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
        return sapien.Pose([pad[0], pad[1], z], (corr * sapien.Pose(q=pose.q)).q)

    command = tcp_for_held(env, env.block, block_at(half + CARRY))
    yield keyframe(command, False, "transfer", "block", ignore_collisions=True)
    command = tcp_for_held(env, env.block, block_at(half + RELEASE_GAP))
    yield keyframe(command, True, "place", "target pad", ignore_collisions=True)

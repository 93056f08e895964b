"""Scripted expert for PegInsertionSide-v1: insert a peg sideways into a box's hole.

Based on ManiSkill's solution (grasp behind the peg's centre, align in front of the
hole, refine, push in), made closed loop throughout: the peg's pose in the hand is
measured after the grasp rather than assumed from the grasp pose, and the
pre-insertion pose is refined from the peg's measured pose until it is within a
millimetre of where it should be (the hole's clearance is 3 mm). Of the two grasps
(the hand turned either way about the vertical), the one whose insertion pose IK can
reach is taken.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import (above, back_off, corrected, keyframe, pose_of, reachable, rot_z, tcp_for_held,
                     top_down_grasp, unwrap)

#: Distance (m) of the peg's head in front of the box's entrance before it is pushed in.
STANDOFF = 0.01
#: How far past the hole's centre the head is pushed (success needs it within 1.5 cm
#: short of the centre, so this leaves margin for the last millimetres of lag).
OVERSHOOT = 0.02
#: Refinement stops when the peg's position error is below this (m), or after REFINE_MAX.
REFINE_TOL = 0.001
REFINE_MAX = 3


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer (in front of the hole) -> pose-adjust (xN) ->
    insert."""
    env = unwrap(sim)
    peg = pose_of(env.peg)
    half_len = float(env.peg_half_sizes[0, 0])
    R = peg.to_transformation_matrix()[:3, :3]
    axis = R[:, 0]  # the head is at +x
    center = np.asarray(peg.p) - axis * max(0.05, half_len / 2 + 0.01)
    grasp = top_down_grasp(env, center, R[:, 1])
    goal = env.goal_pose.sp  # the peg's pose when inserted to the hole's centre
    # the insertion pose each grasp would need (peg in hand as grasped; measured later)
    for candidate in (grasp, grasp * rot_z(np.pi)):
        insert_tcp = goal * (candidate.inv() * peg).inv()
        if reachable(env, insert_tcp) and reachable(env, candidate):
            grasp = candidate
            break

    yield keyframe(back_off(grasp, 0.05), True, "approach", "peg")
    yield keyframe(grasp, False, "grasp", "peg", ignore_collisions=True)
    yield keyframe(above(grasp, 0.1), False, "lift", "peg", ignore_collisions=True)

    pre = goal * sapien.Pose([-(half_len + STANDOFF), 0.0, 0.0])
    command = tcp_for_held(env, env.peg, pre)
    yield keyframe(command, False, "transfer", "peg", ignore_collisions=True)
    for _ in range(REFINE_MAX):
        err = float(np.linalg.norm(np.asarray(pose_of(env.peg).p) - np.asarray(pre.p)))
        if err < REFINE_TOL:
            break
        command = corrected(env, env.peg, pre, command)
        yield keyframe(command, False, "pose-adjust", "peg", ignore_collisions=True)
    # push along the hole's axis: the same motion relative to the corrected command, so
    # the correction carries over
    insert = goal * sapien.Pose([OVERSHOOT, 0.0, 0.0])
    yield keyframe((insert * pre.inv()) * command, False, "insert", "box", ignore_collisions=True)

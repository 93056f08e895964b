"""Scripted expert for PlugCharger-v1: plug a charger into a wall receptacle.

Based on ManiSkill's solution (grasp the charger's base with the hand pitched 15 degrees,
align 5 cm in front of the receptacle, push in), with the alignment refined closed loop:
the charger is carried to 5 cm in front of the receptacle, brought to 2 cm (the pins' tips
4 mm off its face) and its measured pose corrected there until the lateral error is
below 0.3 mm (the pins' clearance is 0.5 mm a side), at most REFINE_MAX times, before the
straight push along the receptacle's axis.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien
import trimesh
from mani_skill.examples.motionplanning.base_motionplanner.utils import compute_grasp_info_by_obb
from transforms3d.euler import euler2quat

from ..tasks.base import ExpertKeyframe
from .common import (FINGER_LENGTH, above, back_off, corrected, keyframe, pose_of, tcp_closing_axis,
                     tcp_for_held, unwrap)

#: Distance (m) in front of the receptacle the charger is carried to.
STANDOFF = 0.05
#: Distance (m) of the charger from its plugged pose where it is aligned before the push:
#: the pins (16 mm long) stop 4 mm short of the receptacle's face.
NEAR = 0.02
#: Alignment is refined until the lateral error is below this (m; the pins' clearance
#: is 0.5 mm a side), at most REFINE_MAX more times.
REFINE_TOL = 0.0003
REFINE_MAX = 5
#: Fraction of the measured error each refinement corrects: full corrections overshoot
#: (measured: the error flips sign between refinements).
REFINE_GAIN = 0.6
#: Pitch of the grasp (ManiSkill's value): the fingers clear the receptacle's face.
GRASP_PITCH = np.deg2rad(15)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer (in front of the receptacle) -> pose-adjust
    (xN) -> insert."""
    env = unwrap(sim)
    base_pose = env.charger_base_pose.sp
    obb = trimesh.primitives.Box(extents=np.array(env._base_size) * 2,
                                 transform=base_pose.to_transformation_matrix())
    approaching = np.array([0.0, 0.0, -1.0])
    info = compute_grasp_info_by_obb(obb, approaching=approaching, target_closing=tcp_closing_axis(env),
                                     depth=FINGER_LENGTH)
    grasp = env.agent.build_grasp_pose(approaching, info["closing"], info["center"])
    grasp = grasp * sapien.Pose(q=euler2quat(0, GRASP_PITCH, 0))

    yield keyframe(back_off(grasp, 0.05), True, "approach", "charger")
    yield keyframe(grasp, False, "grasp", "charger", ignore_collisions=True)
    yield keyframe(above(grasp, 0.05), False, "lift", "charger", ignore_collisions=True)

    goal = env.goal_pose.sp
    # carry to 5 cm in front, then close in to NEAR (the pins' tips 4 mm off the face) and
    # correct there: corrections made far out do not survive the approach (the arm's
    # tracking error changes with its configuration)
    far = goal * sapien.Pose([-STANDOFF, 0.0, 0.0])
    command = tcp_for_held(env, env.charger, far)
    yield keyframe(command, False, "transfer", "charger", ignore_collisions=True)
    near = goal * sapien.Pose([-NEAR, 0.0, 0.0])
    command = corrected(env, env.charger, near, command)
    yield keyframe(command, False, "pose-adjust", "charger", ignore_collisions=True)
    for _ in range(REFINE_MAX):
        if _error(env, near) < REFINE_TOL:
            break
        command = corrected(env, env.charger, near, command, gain=REFINE_GAIN)
        yield keyframe(command, False, "pose-adjust", "charger", ignore_collisions=True)
    # the push: the same motion relative to the corrected command, so the correction
    # carries over (pushing in short corrected strokes was measured worse: 1/10)
    yield keyframe((goal * near.inv()) * command, False, "insert", "receptacle", ignore_collisions=True)


def _error(env: Any, target: sapien.Pose) -> float:
    """Lateral misalignment (m) of the charger with ``target``: the offset across the
    insertion axis plus the tilt's displacement at the pins' tips (16 mm ahead)."""
    rel = target.inv() * pose_of(env.charger)
    lateral = float(np.linalg.norm(np.asarray(rel.p)[1:]))
    angle = 2.0 * float(np.arccos(min(1.0, abs(float(rel.q[0])))))
    return lateral + 0.016 * angle

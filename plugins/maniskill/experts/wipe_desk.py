"""Scripted expert for WipeDesk-v1: grasp the sponge, set it down at the patch's right
edge (long side along x), wipe to the left, past the patch's left edge.

Sponge placements are converted to TCP poses from the sponge's measured pose in the hand.
"""

from __future__ import annotations

from typing import Any, Iterator

import sapien

from ..tasks.base import ExpertKeyframe
from .common import above, keyframe, np_vec, pose_of, top_down_grasp, unwrap
from .parts_surface import held_tool_tcp

#: Gap between the sponge's leading face and the patch's right edge at the stroke's start.
GAP = 0.02
#: How far past the patch's left edge the sponge's leading face ends the stroke.
OVERSHOOT = 0.015
#: Height of the sponge's bottom over the table during the stroke (grazing contact).
CLEARANCE = 0.0005
PRE_GRASP = 0.05
LIFT = 0.1


def sponge_grasp_pose(env: Any) -> sapien.Pose:
    """Top-down at the sponge's centre, closing across its short side."""
    R = pose_of(env.sponge).to_transformation_matrix()[:3, :3]
    return top_down_grasp(env, np_vec(env.sponge.pose.p), R[:, 1])


def _sponge_at(env: Any, y: float) -> sapien.Pose:
    """The sponge on the table on the patch's centre line, its centre at world ``y``, long side along x."""
    return sapien.Pose([env.patch_c[0], y, env.SPONGE_HALF[2] + CLEARANCE], [1.0, 0.0, 0.0, 0.0])


def _aligned(env: Any, pose: sapien.Pose) -> sapien.Pose:
    """``pose`` turned by a half turn about z if that is nearer the sponge's current yaw
    (the sponge is symmetric; the wrist should not spin)."""
    R = pose_of(env.sponge).to_transformation_matrix()[:3, :3]
    if R[0, 0] < 0:
        return pose * sapien.Pose(q=[0.0, 0.0, 0.0, 1.0])
    return pose


def stroke_start(env: Any) -> sapien.Pose:
    y = env.patch_c[1] - env.PATCH_HALF[1] - GAP - env.SPONGE_HALF[1]
    return _aligned(env, _sponge_at(env, y))


def stroke_end(env: Any) -> sapien.Pose:
    y = env.patch_c[1] + env.PATCH_HALF[1] + OVERSHOOT - env.SPONGE_HALF[1]
    return _aligned(env, _sponge_at(env, y))


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer (down at the patch's edge) -> wipe (across it)."""
    env = unwrap(sim)
    grasp = sponge_grasp_pose(env)
    yield keyframe(above(grasp, PRE_GRASP), True, "approach", "sponge")
    yield keyframe(grasp, False, "grasp", "sponge", ignore_collisions=True)
    yield keyframe(above(grasp, LIFT), False, "lift", "sponge", ignore_collisions=True)
    yield keyframe(held_tool_tcp(env, env.sponge, stroke_start(env)), False, "transfer", "sponge",
                   ignore_collisions=True)
    yield keyframe(held_tool_tcp(env, env.sponge, stroke_end(env)), False, "wipe", "desk", ignore_collisions=True)

"""Expert routines the insertion family shares: pick, align and insert (or place).

The routine is closed loop: the object's pose in the hand is measured after the grasp
(and again before each later keyframe), so a grasp that slipped or tilted still ends
with the *object* where it should be; the insertion keyframe also carries the residual
error measured after the alignment (an integral correction, as ManiSkill's insertion
solutions refine).
"""

from __future__ import annotations

from typing import Any, Iterator, Sequence

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from ..tasks.parts_insertion import wrap, yaw_of
from .common import (back_off, corrected, keyframe, pose_of, reachable, tcp_for_held, tcp_pose, top_down_grasp)


#: Largest residual correction the insertion move applies (beyond it, none is applied).
MAX_CORRECTION_M = 0.015
MAX_CORRECTION_RAD = np.radians(8.0)


def _angle(q: Sequence[float]) -> float:
    return float(2.0 * np.arccos(min(1.0, abs(float(q[0])))))


def yaw_rot(a: float) -> sapien.Pose:
    """A rotation of ``a`` about the world z axis (to left-multiply a world pose)."""
    return sapien.Pose(q=[np.cos(a / 2), 0.0, 0.0, np.sin(a / 2)])


def nearest_yaw(current: float, candidates: Sequence[float]) -> float:
    """The signed yaw change (rad) from ``current`` to the nearest of ``candidates``."""
    deltas = [wrap(c - current) for c in candidates]
    return min(deltas, key=abs)


def symmetric_yaws(base_yaw: float, order: int) -> list[float]:
    """The ``order`` yaws equivalent to ``base_yaw`` for an ``order``-fold symmetric part."""
    return [base_yaw + 2 * np.pi * k / order for k in range(order)]


def object_target(actor: Any, p: np.ndarray, yaw_delta: float = 0.0, level: bool = False) -> sapien.Pose:
    """A pose for ``actor`` at ``p``, turned by ``yaw_delta`` about the vertical from its
    current orientation (``level``: its tilt removed too, for parts whose z axis is up)."""
    q = np.asarray(pose_of(actor).q)
    if level:
        q = yaw_rot(yaw_of(q) + yaw_delta).q
    else:
        q = (yaw_rot(yaw_delta) * sapien.Pose(q=q)).q
    return sapien.Pose(np.asarray(p, dtype=np.float64), q)


def grasp_pose(env: Any, center: np.ndarray, closing: np.ndarray) -> sapien.Pose:
    """A top-down grasp at ``center``; of the two hand yaws the reachable one is kept."""
    g = top_down_grasp(env, center, closing)
    if not reachable(env, g):
        c = -g.to_transformation_matrix()[:3, 1]
        flipped = env.agent.build_grasp_pose(np.array([0.0, 0.0, -1.0]), c, np.asarray(center, dtype=np.float64))
        if reachable(env, flipped):
            return flipped
    return g


def approach_grasp_lift(env: Any, actor: Any, obj: str, center: np.ndarray, closing: np.ndarray,
                        lift_z: float, pre: float = 0.06) -> Iterator[ExpertKeyframe]:
    """approach (above the grasp point) -> grasp -> lift (the object's centre to ``lift_z``)."""
    grasp = grasp_pose(env, center, closing)
    yield keyframe(back_off(grasp, pre), True, "approach", obj)
    yield keyframe(grasp, False, "grasp", obj, ignore_collisions=True)
    tcp = tcp_pose(env)
    dz = lift_z - float(np.asarray(pose_of(actor).p)[2])
    yield keyframe(sapien.Pose(np.asarray(tcp.p) + [0.0, 0.0, dz], tcp.q), False, "lift", obj,
                   ignore_collisions=True)


def align_insert(env: Any, actor: Any, obj: str, target_obj: str, pre_p: np.ndarray, final_p: np.ndarray,
                 yaw_delta_fn=None, level: bool = False, final_phase: str = "insert",
                 release: bool = True, transfer: bool = True, adjust: bool = True) -> Iterator[ExpertKeyframe]:
    """transfer (the held object over ``pre_p``, orientation kept) -> pose-adjust (turned by
    ``yaw_delta_fn(env)`` about the vertical and re-centred over ``pre_p``) -> insert
    (lowered along the insertion axis to ``final_p`` and released).

    ``yaw_delta_fn`` is called after the transfer, so it sees the object's pose then;
    ``adjust=False`` leaves the pose-adjust out (transfer -> place, for parts that need no
    re-orientation); ``final_phase`` names the last keyframe (insert or place).
    """
    pre_p = np.asarray(pre_p, dtype=np.float64)
    final_p = np.asarray(final_p, dtype=np.float64)
    goal = object_target(actor, pre_p, 0.0, level)
    command = tcp_for_held(env, actor, goal)
    if transfer:
        yield keyframe(command, False, "transfer", obj, ignore_collisions=True)
    if adjust:
        goal = object_target(actor, pre_p, yaw_delta_fn(env) if yaw_delta_fn else 0.0, level)
        command = tcp_for_held(env, actor, goal)
        yield keyframe(command, False, "pose-adjust", obj, ignore_collisions=True)
    # the residual error after the alignment, cancelled in the insertion move (unless it
    # is implausibly large: then the hold changed and the measured offset is kept)
    fixed = corrected(env, actor, goal, command, gain=0.8)
    step = fixed * command.inv()
    if np.linalg.norm(step.p) < MAX_CORRECTION_M and _angle(step.q) < MAX_CORRECTION_RAD:
        command = fixed
    insert = sapien.Pose(final_p - pre_p) * command
    yield keyframe(insert, release, final_phase, target_obj, ignore_collisions=True)


__all__ = ["align_insert", "approach_grasp_lift", "grasp_pose", "nearest_yaw", "object_target", "symmetric_yaws",
           "yaw_rot"]

"""Expert building blocks of the "transport" family: a generic top-down pick and a
generic place, closed loop (each keyframe re-reads the held object's pose in the hand).

A task's expert describes its object by a grasp point and a closing direction and its
target by the point the object's origin (the bottom centre, see
``tasks.parts_transport``) must reach; :func:`pick` and :func:`place` turn them into
keyframes with the paper's phase labels. :func:`pregrasp_point` is the point the
approach keyframe's TCP aims at, so the tasks' approach predicates can recompute it.
"""

from __future__ import annotations

from typing import Any, Iterator, Sequence

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import keyframe, np_vec, pose_of, reachable, tcp_closing_axis, tcp_pose

#: How far above the grasp point the approach keyframe stops (metres).
PRE_GRASP = 0.06
#: How far the lift raises the object.
LIFT = 0.1
#: Height above the target at which the transfer holds the object before placing it.
CLEARANCE = 0.05
#: Gap left under the object when it is released.
RELEASE_GAP = 0.004


def pregrasp_point(center: np.ndarray, pre: float = PRE_GRASP) -> np.ndarray:
    """Where a top-down approach to the grasp point ``center`` puts the TCP."""
    return np.asarray(center, dtype=np.float64) + np.array([0.0, 0.0, pre])


def grasp_candidates(closing: np.ndarray, symmetry: int = 2) -> list[np.ndarray]:
    """The closing directions equivalent to ``closing`` for an object with ``symmetry``
    fold symmetry about the vertical (2: a box's face pair; 4: a cube's two face pairs;
    12: a twelve-walled cup), both signs each."""
    c = np.asarray(closing, dtype=np.float64).copy()
    c[2] = 0.0
    yaw = float(np.arctan2(c[1], c[0]))
    return [closing_for_yaw(yaw + 2 * np.pi * k / symmetry) for k in range(symmetry)]


def top_down_pose(env: Any, center: np.ndarray, closings: Sequence[np.ndarray], pre: float = PRE_GRASP
                  ) -> sapien.Pose:
    """The top-down grasp pose at ``center`` whose closing direction, of ``closings``,
    needs the least wrist turn from the current TCP while both it and its pre-grasp pose
    are reachable (the Panda's last joint has limited travel: one of a box's face pairs
    may be out of range where the other is not)."""
    cur = tcp_closing_axis(env)
    center = np.asarray(center, dtype=np.float64)
    down = np.array([0.0, 0.0, -1.0])
    ordered = sorted(closings, key=lambda c: -float(np.asarray(c)[:2] @ cur[:2]))
    poses = [env.agent.build_grasp_pose(down, np.asarray(c, dtype=np.float64), center) for c in ordered]
    for g in poses:
        if reachable(env, g) and reachable(env, sapien.Pose(pregrasp_point(center, pre), g.q)):
            return g
    return poses[0]


def pick(env: Any, obj: str, center: np.ndarray, closing: np.ndarray | Sequence[np.ndarray], lift: float = LIFT,
         pre: float = PRE_GRASP) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift, top-down at ``center`` closing along ``closing`` (or
    the reachable one of a list of equivalent closings needing the least wrist turn)."""
    closings = [closing] if np.ndim(closing) == 1 else list(closing)
    grasp = top_down_pose(env, center, closings + [-np.asarray(c) for c in closings], pre)
    yield keyframe(sapien.Pose(pregrasp_point(center, pre), grasp.q), True, "approach", obj)
    yield keyframe(grasp, False, "grasp", obj, ignore_collisions=True)
    tcp = tcp_pose(env)
    yield keyframe(sapien.Pose(np.asarray(tcp.p) + [0.0, 0.0, lift], grasp.q), False, "lift", obj,
                   ignore_collisions=True)


def tcp_for_origin(env: Any, actor: Any, origin: np.ndarray, q: np.ndarray | None = None) -> sapien.Pose:
    """The TCP pose that puts the held ``actor``'s origin at ``origin`` (the hand keeps
    orientation ``q``, by default its current one), from the grasp as measured now."""
    tcp = tcp_pose(env)
    in_hand = tcp.inv() * pose_of(actor)
    q = tcp.q if q is None else np.asarray(q, dtype=np.float64)
    R = sapien.Pose(q=q).to_transformation_matrix()[:3, :3]
    return sapien.Pose(np.asarray(origin, dtype=np.float64) - R @ np.asarray(in_hand.p), q)


def place(env: Any, actor: Any, obj: str, target: np.ndarray, support: str, clearance: float = CLEARANCE,
          release_gap: float = RELEASE_GAP, q: np.ndarray | None = None,
          final_phase: str = "place") -> Iterator[ExpertKeyframe]:
    """transfer (the object's origin ``clearance`` above ``target``) -> place (lowered to
    ``release_gap`` above it, gripper opened). ``final_phase`` may be "hang" etc."""
    target = np.asarray(target, dtype=np.float64)
    yield keyframe(tcp_for_origin(env, actor, target + [0.0, 0.0, clearance], q), False, "transfer", obj,
                   ignore_collisions=True)
    yield keyframe(tcp_for_origin(env, actor, target + [0.0, 0.0, release_gap], q), True, final_phase, support,
                   ignore_collisions=True)


def aligned_q(env: Any, actor: Any, target_yaw: float, target: np.ndarray, period: float = np.pi) -> np.ndarray:
    """A top-down hand orientation that turns the held ``actor`` to yaw ``target_yaw``
    (modulo ``period``: pi for a box, pi/2 for a cube) with its origin at ``target``: the
    hand's current yaw turned by the smallest correction whose placing pose is reachable
    (corrections of one more period either way are tried next)."""
    cur = tcp_closing_axis(env)
    err = target_yaw - actor_yaw(actor)
    base = float(np.arctan2(cur[1], cur[0])) + (((err + period / 2) % period) - period / 2)
    p = np_vec(env.agent.tcp.pose.p)
    down = np.array([0.0, 0.0, -1.0])
    qs = [env.agent.build_grasp_pose(down, closing_for_yaw(base + d), p).q
          for d in sorted({0.0, period, -period, np.pi, -np.pi}, key=abs)]
    for q in qs:
        if reachable(env, tcp_for_origin(env, actor, target, q)):
            return q
    return qs[0]


#: How far the open hand rises off a released object before it moves on.
RETREAT = 0.06


def retreat(env: Any, obj: str) -> ExpertKeyframe:
    """An approach keyframe (for the next object) that first lifts the open hand straight
    up by ``RETREAT`` off what it just released, so the move to the next object cannot
    drag the fingers through it (the planner leaves out objects the fingers touch)."""
    tcp = tcp_pose(env)
    return keyframe(sapien.Pose(np.asarray(tcp.p) + [0.0, 0.0, RETREAT], tcp.q), True, "approach", obj,
                    ignore_collisions=True)


def closing_for_yaw(yaw: float) -> np.ndarray:
    """A horizontal closing direction at angle ``yaw``."""
    return np.array([np.cos(yaw), np.sin(yaw), 0.0])


def actor_yaw(actor: Any) -> float:
    """The yaw of the actor's local x axis."""
    R = pose_of(actor).to_transformation_matrix()[:3, :3]
    return float(np.arctan2(R[1, 0], R[0, 0]))


def origin(actor: Any) -> np.ndarray:
    """The actor's origin (world position)."""
    return np_vec(actor.pose.p)

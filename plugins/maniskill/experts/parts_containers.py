"""Expert building blocks of the "containers" family: handle grasps, drawer pulls and
pushes, and door swings about a vertical hinge.

A handle is a vertical bar: the hand approaches it horizontally along the face's inward
normal with the fingers closing sideways (so the hand's thin side is vertical). A door
swing is one keyframe: the TCP pose turned about the hinge axis, which the executor's
screw planner follows as an arc (a rotation about a fixed axis is a screw motion).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sapien
from transforms3d.quaternions import axangle2quat

from .common import np_vec, tcp_closing_axis, tcp_pose

#: How far the TCP goes past the bar's centre (toward the face) when grasping it: the
#: Panda's TCP lies ~4 mm beyond its fingertips, so this puts the bar between the pads.
HANDLE_GRASP_DEPTH = 0.014
#: Pre-grasp stand-off along the approach axis.
PRE_GRASP = 0.07
#: The hand approaches faces pitched this far below the horizontal (radians). Measured:
#: horizontal approaches below ~0.2 m are reachable; pitched ones (0.3-0.6 rad) often
#: are not (IK fails) and slip more when pulling, so the default is horizontal.
APPROACH_PITCH = 0.0


def face_grasp(env: Any, center: np.ndarray, inward: np.ndarray, closing: np.ndarray,
               pitch: float = APPROACH_PITCH) -> sapien.Pose:
    """A TCP pose at ``center`` approaching along the horizontal ``inward`` pitched down by
    ``pitch``, closing along ``closing`` (its sign chosen nearest the current TCP closing
    axis)."""
    a = np.asarray(inward, dtype=np.float64).copy()
    a[2] = 0.0
    a /= np.linalg.norm(a)
    a = np.cos(pitch) * a - np.sin(pitch) * np.array([0.0, 0.0, 1.0])
    c = np.asarray(closing, dtype=np.float64).copy()
    c -= a * (c @ a)
    c /= np.linalg.norm(c)
    if c @ tcp_closing_axis(env) < 0:
        c = -c
    return env.agent.build_grasp_pose(a, c, np.asarray(center, dtype=np.float64))


def handle_grasp(env: Any, link_pose: sapien.Pose, handle_local: np.ndarray, depth: float = HANDLE_GRASP_DEPTH,
                 pitch: float = APPROACH_PITCH) -> sapien.Pose:
    """The grasp pose of a vertical bar handle at ``handle_local`` of a link whose -x axis
    is the handle's outward normal (the container convention): the TCP ``depth`` past the
    bar's centre along the approach axis."""
    R = link_pose.to_transformation_matrix()[:3, :3]
    bar = np.asarray((link_pose * sapien.Pose(np.asarray(handle_local, dtype=np.float64))).p)
    pose = face_grasp(env, bar, R[:, 0], R[:, 1], pitch)
    return pose * sapien.Pose([0.0, 0.0, depth])


def reachable_variant(env: Any, pose: sapien.Pose, grasp: sapien.Pose | None = None) -> sapien.Pose:
    """``pose`` or, when IK finds no solution for it, the first reachable of: the hand
    turned half a turn about its approach axis, or stand-offs of 5 / 9 cm from ``grasp``."""
    from .common import first_reachable

    flip = sapien.Pose(q=[0.0, 0.0, 0.0, 1.0])
    cands = [pose, pose * flip]
    if grasp is not None:
        for d in (0.05, 0.09):
            cands += [back_along(grasp, d), back_along(grasp * flip, d)]
    return first_reachable(env, cands)


def shifted(pose: sapien.Pose, d: np.ndarray) -> sapien.Pose:
    """``pose`` translated by the world vector ``d``."""
    return sapien.Pose(np.asarray(pose.p) + np.asarray(d, dtype=np.float64), pose.q)


def back_along(pose: sapien.Pose, d: float) -> sapien.Pose:
    """``pose`` moved ``d`` back along its approach (z) axis."""
    return pose * sapien.Pose([0.0, 0.0, -d])


def turned_about(pose: sapien.Pose, point: np.ndarray, axis: np.ndarray, angle: float) -> sapien.Pose:
    """``pose`` turned by ``angle`` about the world line through ``point`` along ``axis``."""
    rot = sapien.Pose(q=axangle2quat(np.asarray(axis, dtype=np.float64), float(angle)))
    p = np.asarray(point, dtype=np.float64)
    return sapien.Pose(p) * rot * sapien.Pose(-p) * pose


def current_tcp(env: Any) -> sapien.Pose:
    """The TCP pose now."""
    return tcp_pose(env)


def dist(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(np_vec(a) - np_vec(b)))

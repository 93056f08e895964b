"""Scripted expert for PutMoneyInSafe-v1: a top-down grasp at the bundle's rear end, a
lift to the named compartment's height, a slide in through the safe's open front with
the bundle aligned to the safe (the hand stays outside), a short lowering and release
(the transport family's generic pick and place)."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import np_vec, unwrap
from .parts_transport import actor_yaw, aligned_q, closing_for_yaw, grasp_candidates, pick, place

#: Grasp depth below the bundle's top and distance from its rear (robot-side) end.
BELOW_TOP = 0.012
FROM_END = 0.015
#: Where the bundle's centre ends up, in the safe's frame (x behind its front plane).
INSIDE = 0.02
#: Height above the shelf at which the bundle slides in.
SLIDE_GAP = 0.012


def _rear_sign(env: Any) -> float:
    """+1 or -1: which end of the bundle's local x axis is nearer the robot."""
    R = sapien.Pose(q=np_vec(env.money.pose.q)).to_transformation_matrix()[:3, :3]
    return -1.0 if R[0, 0] > 0 else 1.0


def grasp_center(env: Any) -> np.ndarray:
    hx, _, hz = env.MONEY_HALF
    pose = env.money.pose.sp
    local = np.array([_rear_sign(env) * (hx - FROM_END), 0.0, 2 * hz - BELOW_TOP])
    return np.asarray((pose * sapien.Pose(local)).p, dtype=np.float64)


def shelf_target(env: Any) -> np.ndarray:
    """Where the bundle's origin (bottom centre) goes on the named shelf."""
    local = np.array([INSIDE, 0.0, env.SHELF_Z[env.target]])
    return np.asarray((env.safe.pose.sp * sapien.Pose(local)).p, dtype=np.float64)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> place."""
    env = unwrap(sim)
    closing = closing_for_yaw(actor_yaw(env.money) + np.pi / 2)  # across the bundle's width
    target = shelf_target(env)
    lift = max(0.04, target[2] + SLIDE_GAP + 0.01)
    yield from pick(env, "money", grasp_center(env), grasp_candidates(closing, 2), lift=lift)
    q = aligned_q(env, env.money, actor_yaw(env.safe), target)
    yield from place(env, env.money, "money", target, "safe", clearance=SLIDE_GAP, q=q)

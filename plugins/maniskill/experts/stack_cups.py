"""Scripted expert for StackCups-v1: the middle cup into the base cup, then the small cup
into the middle one, each picked around its body from above."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from ..tasks.base import ExpertKeyframe
from .common import np_vec, unwrap
from .parts_transport import RETREAT, closing_for_yaw, actor_yaw, grasp_candidates, origin, pick, place, retreat

#: The grasp point's depth under a held cup's rim: shallow, so that the fingertips stay
#: above the rim of the cup it is lowered into.
BELOW_RIM = 0.015
#: How far above the highest rim of the other cups the held cup's bottom is lifted and
#: carried: a lower carry swept the tall small cup over (2 of 50 episodes, measured).
RIM_CLEARANCE = 0.03


def grasp_center(env: Any, k: int) -> np.ndarray:
    """The top-down grasp point of cup ``k``: on its axis, ``BELOW_RIM`` under its rim."""
    return origin(env.cups[k]) + np.array([0.0, 0.0, env.SIZES[k][1] - BELOW_RIM])


def seat(env: Any, k: int) -> np.ndarray:
    """Where cup ``k``'s origin (bottom centre) stands when nested: on the floor of cup
    ``k - 1``, on its axis."""
    return origin(env.cups[k - 1]) + np.array([0.0, 0.0, env.FLOOR])


def retreated(env: Any, k: int) -> bool:
    """The open hand is at least 3 cm above cup ``k``'s rim, over it, holding no cup."""
    top = origin(env.cups[k]) + np.array([0.0, 0.0, env.SIZES[k][1]])
    p = np_vec(env.agent.tcp.pose.p)
    return (p[2] > top[2] + 0.03 and float(np.linalg.norm(p[:2] - top[:2])) < 0.04
            and not any(bool(env.agent.is_grasping(c)[0]) for c in env.cups))


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """(approach -> grasp -> lift -> transfer -> place) for the middle cup, then
    approach (up off it) and the same for the small cup."""
    env = unwrap(sim)
    names = ("base cup", "middle cup", "small cup")
    for k in (1, 2):
        if k == 2:
            yield retreat(env, names[1])
        cup = env.cups[k]
        closings = grasp_candidates(closing_for_yaw(actor_yaw(cup)), 12)
        # the carry height: above every other cup's rim (the held one's bottom starts at its origin)
        carry = max(float(origin(c)[2]) + h for j, (c, (_, h)) in enumerate(zip(env.cups, env.SIZES)) if j != k)
        carry += RIM_CLEARANCE
        yield from pick(env, names[k], grasp_center(env, k), closings, lift=carry - float(origin(cup)[2]))
        target = seat(env, k)
        yield from place(env, cup, names[k], target, names[k - 1], clearance=carry - float(target[2]))


__all__ = ["expert", "grasp_center", "seat", "retreated", "BELOW_RIM", "RETREAT"]

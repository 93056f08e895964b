"""Scripted expert for PhoneOnBase-v1: grasp the phone across its width, carry it over
the cradle, turn it to the cradle's yaw and lower it in between the lips."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from ..tasks.base import ExpertKeyframe
from .common import np_vec, unwrap
from .parts_transport import actor_yaw, aligned_q, closing_for_yaw, grasp_candidates, pick, place

#: Grasp height below the phone's top face (the pads hold its upper sides, clear of the table).
BELOW_TOP = 0.008


def grasp_center(env: Any) -> np.ndarray:
    return np_vec(env.phone.pose.p) + np.array([0.0, 0.0, 2 * env.PHONE_HALF[2] - BELOW_TOP])


def slot_target(env: Any) -> np.ndarray:
    """Where the phone's origin (bottom centre) goes: the plate's top at the cradle's centre."""
    return np_vec(env.base.pose.p) + np.array([0.0, 0.0, env.PLATE_THICKNESS])


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> place."""
    env = unwrap(sim)
    # close across the phone's width: its local y axis
    closing = closing_for_yaw(actor_yaw(env.phone) + np.pi / 2)
    target = slot_target(env)
    lift = 0.05 + env.PLATE_THICKNESS + env.LIP_HEIGHT + 0.03
    yield from pick(env, "phone", grasp_center(env), grasp_candidates(closing, 2), lift=lift)
    yield from place(env, env.phone, "phone", target, "base", q=aligned_q(env, env.phone, actor_yaw(env.base), target))

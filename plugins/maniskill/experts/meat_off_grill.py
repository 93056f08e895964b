"""Scripted expert for MeatOffGrill-v1: grasp the named meat across its short side, lift
it off the grate, carry it over the plate and put it down."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from ..tasks.base import ExpertKeyframe
from .common import np_vec, unwrap
from .parts_transport import actor_yaw, closing_for_yaw, grasp_candidates, pick, place

#: Grasp height below the meat's top face.
BELOW_TOP = 0.008


def meat_half(env: Any) -> tuple[float, float, float]:
    return env.CHICKEN_HALF if env.meat == "chicken" else env.STEAK_HALF


def grasp_center(env: Any) -> np.ndarray:
    return np_vec(env.target().pose.p) + np.array([0.0, 0.0, 2 * meat_half(env)[2] - BELOW_TOP])


def plate_target(env: Any) -> np.ndarray:
    """Where the meat's origin (bottom centre) goes: the plate's centre on the table."""
    p = np_vec(env.plate.pose.p)
    return np.array([p[0], p[1], 0.0])


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> place."""
    env = unwrap(sim)
    meat = env.target()
    # both meats are long along their y axis: close along x
    closing = closing_for_yaw(actor_yaw(meat))
    yield from pick(env, env.meat, grasp_center(env), grasp_candidates(closing, 2), lift=0.08)
    yield from place(env, meat, env.meat, plate_target(env), "plate")

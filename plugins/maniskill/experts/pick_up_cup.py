"""Scripted expert for PickUpCup-v1: grasp the named cup around its body from above, lift it."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from ..tasks.base import ExpertKeyframe
from .common import unwrap
from .parts_transport import actor_yaw, closing_for_yaw, grasp_candidates, origin, pick

#: Grasp height below the rim (the finger pads straddle the upper body, the palm clears the rim).
BELOW_RIM = 0.04


def grasp_center(env: Any) -> np.ndarray:
    """The top-down grasp point: on the cup's axis, ``BELOW_RIM`` under its rim."""
    return origin(env.cup) + np.array([0.0, 0.0, env.CUP_HEIGHT - BELOW_RIM])


def wall_closings(actor: Any, n_walls: int = 12) -> list[np.ndarray]:
    """The closing directions normal to a pair of opposite walls (``pick`` takes the
    reachable one needing the least wrist turn)."""
    return grasp_candidates(closing_for_yaw(actor_yaw(actor)), n_walls)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift."""
    env = unwrap(sim)
    yield from pick(env, "cup", grasp_center(env), wall_closings(env.cup))

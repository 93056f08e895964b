"""Scripted expert for PutGroceriesInCupboard-v1: a top-down pick of the named item, a
lift over the cupboard's walls, and a vertical place onto the shelf (the transport
family's generic pick and place)."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from ..tasks.base import ExpertKeyframe
from .common import np_vec, unwrap
from .parts_transport import actor_yaw, closing_for_yaw, grasp_candidates, pick, place

#: Grasp depth below the item's top face.
BELOW_TOP = 0.015
#: Height the item's bottom clears the cupboard's wall tops by during the transfer.
WALL_CLEARANCE = 0.035


def grasp_center(env: Any) -> np.ndarray:
    from ..tasks.put_groceries_in_cupboard import item_height

    return np_vec(env.item().pose.p) + np.array([0.0, 0.0, item_height(env.item_name()) - BELOW_TOP])


def shelf_target(env: Any) -> np.ndarray:
    """Where the item's origin (bottom centre) goes: the shelf's top, mid-depth, mid-width."""
    pose = env.cupboard.pose.sp
    c = env.CUPBOARD
    local = np.array([(c.depth - c.wall) / 2, 0.0, env.SHELF_Z])
    return np.asarray((pose * __import__("sapien").Pose(local)).p, dtype=np.float64)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> place."""
    from ..tasks.put_groceries_in_cupboard import ITEMS

    env = unwrap(sim)
    kind = ITEMS[env.item_name()][0]
    closing = closing_for_yaw(actor_yaw(env.item()))  # boxes: across the short local x side
    closings = grasp_candidates(closing, 4 if kind == "can" else 2)
    target = shelf_target(env)
    clearance = env.CUPBOARD.height - env.SHELF_Z + WALL_CLEARANCE
    lift = env.CUPBOARD.height + WALL_CLEARANCE + 0.01
    yield from pick(env, "item", grasp_center(env), closings, lift=lift)
    yield from place(env, env.item(), "item", target, "cupboard", clearance=clearance)

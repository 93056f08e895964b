"""Scripted expert for PlaceWineAtRackLocation-v1: pick the bottle by its body, carry it
over the named slot and lower it in upright."""

from __future__ import annotations

from typing import Any, Iterator

from ..tasks.base import ExpertKeyframe
from .common import tcp_closing_axis, unwrap
from .parts_insertion import align_insert, approach_grasp_lift

#: Height of the bottle's bottom above the slot walls while it is carried over (m).
CLEARANCE = 0.02
#: Height of the bottle's bottom above the rack's board when it is released (m).
RELEASE_GAP = 0.005


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> place."""
    env = unwrap(sim)
    b = env.BODY_HALF
    floor = env.slot_floor()
    pre = floor + [0.0, 0.0, env.slot_top_z() - 2 * env.BOARD_HALF[2] + CLEARANCE + b]
    final = floor + [0.0, 0.0, RELEASE_GAP + b]
    # a round body: any closing direction; keep the hand's current one
    yield from approach_grasp_lift(env, env.bottle, "wine bottle", env.grasp_point(), tcp_closing_axis(env),
                                   lift_z=pre[2] + 0.01)
    yield from align_insert(env, env.bottle, "wine bottle", "wine rack", pre, final, level=True,
                            final_phase="place", adjust=False)

"""Scripted expert for PutItemInDrawer-v1: open the named drawer (open_drawer's handle
grasp and pull, releasing the handle at the end of the pull), back the open hand off the
handle, turn it top-down over the item on its stand beside the cabinet, pick the item and
put it down inside the open drawer.

The turn from the horizontal handle grasp to the top-down item grasp is planned by RRT
(too large for a screw motion), with the scene's collision shapes. Its goal, the hover
above the item, lies beside the cabinet, so the path need not pass over the cabinet or
the open drawer. The hand first backs straight off the handle (a screw motion), so the
open fingers leave the bar without dragging the drawer back in.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import keyframe, np_vec, tcp_pose, top_down_grasp, unwrap
from .open_drawer import open_drawer
from .parts_containers import back_along
from .parts_transport import actor_yaw, closing_for_yaw, grasp_candidates, pick, place

#: How far the expert pulls the drawer (m; travel 0.18, success of OpenDrawer needs 0.1):
#: far enough that the hand, top-down over the drawer's front part, keeps clear of the
#: handle of the drawer above.
PULL_DISTANCE = 0.16
#: How far the open hand backs off the handle along its approach axis after the pull.
BACK_OFF = 0.08
#: Hover of the TCP above the item's grasp point before the grasp.
PRE_GRASP = 0.08
#: Where the item's origin (bottom centre) goes: in the drawer's frame, this far behind the
#: drawer's front panel (the inner floor starts at x = 0), on its centre line.
PLACE_X = 0.05
#: Height of the item's bottom above the drawer floor when the transfer ends / at release.
PLACE_CLEARANCE = 0.05
RELEASE_GAP = 0.004
#: The carried item's bottom clears the open drawer's walls (and the stand) by this much.
CARRY_MARGIN = 0.04


def back_off_pose(env: Any) -> sapien.Pose:
    """The open hand backed off the named drawer's handle, from the hand as it is now."""
    return back_along(tcp_pose(env), BACK_OFF)


def item_grasp_center(env: Any) -> np.ndarray:
    """The item's grasp point: its centre."""
    return np_vec(env.item.pose.p) + np.array([0.0, 0.0, env.ITEM_HALF])


def drawer_target(env: Any) -> np.ndarray:
    """Where the item's origin (bottom centre) is put down: on the named drawer's floor."""
    floor, _ = env.CABINET.drawer_inner(env.target)
    local = np.array([PLACE_X, 0.0, floor[2]])
    return np.asarray((env.drawer_links[env.target].pose.sp * sapien.Pose(local)).p, dtype=np.float64)


def carry_height(env: Any) -> float:
    """The lift (m) that takes the item's bottom over the open drawer's walls and the stand."""
    wall_top = env.drawer_wall_top()
    return float(max(wall_top, env.STAND_HEIGHT) + CARRY_MARGIN - env.STAND_HEIGHT)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> pull (drawer; release) -> approach (back off) -> approach (hover
    over the item) -> grasp -> lift -> transfer -> place."""
    env = unwrap(sim)
    yield from open_drawer(env, env.target, PULL_DISTANCE, release=True)
    yield keyframe(back_off_pose(env), True, "approach", "item", ignore_collisions=True)
    # the block's face pair needing the least wrist turn from the handle grasp, whose
    # fingers closed across the cabinet's width
    yield from pick(env, "item", item_grasp_center(env), grasp_candidates(closing_for_yaw(actor_yaw(env.item)), 4),
                    lift=carry_height(env), pre=PRE_GRASP)
    # over the drawer the hand is squared with the cabinet (its 20 cm long side along the
    # drawer's width, its thin side between the drawer front and the handle above)
    q = top_down_grasp(env, tcp_pose(env).p, closing_for_yaw(actor_yaw(env.cabinet) + np.pi / 2)).q
    target = drawer_target(env)
    yield from place(env, env.item, "item", target, "drawer", clearance=PLACE_CLEARANCE, release_gap=RELEASE_GAP,
                     q=q)

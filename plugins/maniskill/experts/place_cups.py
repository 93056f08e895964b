"""Scripted expert for PlaceCups-v1: per cup, hang_mug_on_rack's routine (grasp the cup
across its body clear of the handle, turn the handle's opening to face along the peg,
bring it just beyond the peg's tip, slide it on and let go), pegs filled bottom-up so
each carried cup passes above the cups already hung; between cups the open hand rises
straight up off the hung cup (an extra approach keyframe)."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import keyframe, np_vec, pose_of, reachable, tcp_pose, unwrap
from .hang_mug_on_rack import BELOW_RIM, HANG_DROP, TIP_GAP, hole_local, origin_for_hole
from .parts_transport import actor_yaw, closing_for_yaw, grasp_candidates, pick, retreat, tcp_for_origin

#: The least height (metres) the cup's bottom is lifted to before the transfer.
MIN_LIFT = 0.15


def grasp_center(env: Any, cup: Any) -> np.ndarray:
    return np_vec(cup.pose.p) + np.array([0.0, 0.0, env.CUP_HEIGHT - BELOW_RIM])


def hole_center(env: Any, cup: Any) -> np.ndarray:
    """The centre of ``cup``'s handle opening (world)."""
    return np.asarray((pose_of(cup) * sapien.Pose(hole_local(env))).p, dtype=np.float64)


def tip_target(env: Any, k: int) -> np.ndarray:
    """Peg ``k``'s tip target: the opening's centre just beyond the tip, on its axis."""
    return env.peg_root(k) + np.array([env.PEG_LENGTH + TIP_GAP, 0.0, 0.0])


def hang_yaw(env: Any) -> float:
    """The cup yaw that turns its handle towards the holder's side (its y axis along the pegs)."""
    return -np.pi / 2 if env.peg_root(0)[1] > 0.0 else np.pi / 2


def hang_one(env: Any, k: int) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> hang for cup ``k`` onto peg ``k``."""
    cup = env.cups[k]
    closing = closing_for_yaw(actor_yaw(cup) + np.pi / 2)  # across the body, clear of the handle
    # at least high enough that the carried cup clears the cups still on the table
    lift = max(env.PEG_HEIGHTS[k] - 0.55 * env.CUP_HEIGHT + 0.02, MIN_LIFT)
    yield from pick(env, "cup", grasp_center(env, cup), grasp_candidates(closing, 2), lift=lift)
    tcp = tcp_pose(env)
    cur = float(np.arctan2(*tcp.to_transformation_matrix()[:3, 1][[1, 0]]))
    yaw_t = hang_yaw(env)
    err = (((yaw_t - actor_yaw(cup)) + np.pi) % (2 * np.pi)) - np.pi
    down = np.array([0.0, 0.0, -1.0])
    target = origin_for_hole(env, tip_target(env, k), yaw_t)
    q = None
    for d in (0.0, 2 * np.pi, -2 * np.pi):
        cand = env.agent.build_grasp_pose(down, closing_for_yaw(cur + err + d), np.asarray(tcp.p)).q
        if reachable(env, tcp_for_origin(env, cup, target, cand)):
            q = cand
            break
    if q is None:
        q = env.agent.build_grasp_pose(down, closing_for_yaw(cur + err), np.asarray(tcp.p)).q
    yield keyframe(tcp_for_origin(env, cup, target, q), False, "transfer", "cup", ignore_collisions=True)
    on_peg = env.peg_root(k) + np.array([env.PEG_LENGTH / 2, 0.0, -HANG_DROP])
    yield keyframe(tcp_for_origin(env, cup, origin_for_hole(env, on_peg, yaw_t), q), True, "hang",
                   "cup_holder", ignore_collisions=True)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """Per cup (bottom peg first): [approach (rise off the last hung cup)] approach, grasp,
    lift, transfer, hang."""
    env = unwrap(sim)
    for k in range(env.n):
        if k:
            yield retreat(env, "cup")
        yield from hang_one(env, k)

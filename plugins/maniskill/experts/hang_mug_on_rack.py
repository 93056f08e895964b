"""Scripted expert for HangMugOnRack-v1: grasp the mug across its body (fingers clear of
the handle), turn it so the handle's opening faces along the peg, bring the opening just
beyond the peg's tip, slide it onto the peg and let go."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from ..tasks.parts_transport import HANDLE_REACH
from .common import keyframe, np_vec, pose_of, reachable, tcp_pose, unwrap
from .parts_transport import actor_yaw, closing_for_yaw, grasp_candidates, pick, tcp_for_origin

BELOW_RIM = 0.04
#: How far beyond the peg's tip the handle's opening is brought before sliding on.
TIP_GAP = 0.04
#: How far below the peg's axis the opening's centre is released (0: on the axis; its top bar
#: then drops about 1.4 cm onto the peg).
HANG_DROP = 0.0


def grasp_center(env: Any) -> np.ndarray:
    return np_vec(env.mug.pose.p) + np.array([0.0, 0.0, env.CUP_HEIGHT - BELOW_RIM])


def hole_local(env: Any) -> np.ndarray:
    """The handle opening's centre in the mug's frame."""
    return np.array([-(env.CUP_RADIUS + HANDLE_REACH / 2), 0.0, 0.55 * env.CUP_HEIGHT])


def hole_center(env: Any) -> np.ndarray:
    return np.asarray((pose_of(env.mug) * sapien.Pose(hole_local(env))).p, dtype=np.float64)


def tip_target(env: Any) -> np.ndarray:
    """The opening's centre just beyond the peg's tip, on its axis."""
    return env.peg_root() + np.array([env.PEG_LENGTH + TIP_GAP, 0.0, 0.0])


def origin_for_hole(env: Any, hole: np.ndarray, yaw: float) -> np.ndarray:
    """The mug origin that puts the opening's centre at ``hole`` with the mug at ``yaw``."""
    R = sapien.Pose(q=[np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]).to_transformation_matrix()[:3, :3]
    return np.asarray(hole) - R @ hole_local(env)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> hang."""
    env = unwrap(sim)
    closing = closing_for_yaw(actor_yaw(env.mug) + np.pi / 2)  # across the body, clear of the handle
    lift = env.PEG_HEIGHT - 0.55 * env.CUP_HEIGHT + 0.02
    yield from pick(env, "mug", grasp_center(env), grasp_candidates(closing, 2), lift=lift)
    # the mug's y axis along the peg (world x), handle towards the peg (the rack's side)
    tcp = tcp_pose(env)
    cur = float(np.arctan2(*tcp.to_transformation_matrix()[:3, 1][[1, 0]]))
    yaw_t = -np.pi / 2 if env.peg_root()[1] > np_vec(env.mug.pose.p)[1] else np.pi / 2
    err = (((yaw_t - actor_yaw(env.mug)) + np.pi) % (2 * np.pi)) - np.pi
    down = np.array([0.0, 0.0, -1.0])
    q = None
    for d in (0.0, 2 * np.pi, -2 * np.pi):
        cand = env.agent.build_grasp_pose(down, closing_for_yaw(cur + err + d), np.asarray(tcp.p)).q
        if reachable(env, tcp_for_origin(env, env.mug, origin_for_hole(env, tip_target(env), yaw_t), cand)):
            q = cand
            break
    if q is None:
        q = env.agent.build_grasp_pose(down, closing_for_yaw(cur + err), np.asarray(tcp.p)).q
    yield keyframe(tcp_for_origin(env, env.mug, origin_for_hole(env, tip_target(env), yaw_t), q), False,
                   "transfer", "mug", ignore_collisions=True)
    on_peg = env.peg_root() + np.array([env.PEG_LENGTH / 2, 0.0, -HANG_DROP])
    yield keyframe(tcp_for_origin(env, env.mug, origin_for_hole(env, on_peg, yaw_t), q), True, "hang", "rack",
                   ignore_collisions=True)

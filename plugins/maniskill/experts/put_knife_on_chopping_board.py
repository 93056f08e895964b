"""Scripted expert for PutKnifeOnChoppingBoard-v1: grasp the handle across its width,
lift the knife off the holder, carry it over the board turned along the board's long
axis (whichever of the two directions needs the least wrist turn) and lay it down."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from ..tasks.base import ExpertKeyframe
from .common import np_vec, reachable, unwrap
from .parts_transport import (CLEARANCE, actor_yaw, aligned_q, closing_for_yaw, grasp_candidates, pick, place,
                              tcp_for_origin)

#: Grasp height below the handle's top (the pads hold its upper sides, clear of the holder).
BELOW_TOP = 0.007


def grasp_center(env: Any) -> np.ndarray:
    return np_vec(env.knife.pose.p) + np.array([0.0, 0.0, 2 * env.HANDLE_HALF[2] - BELOW_TOP])


def knife_target(env: Any, yaw: float) -> np.ndarray:
    """The knife origin (handle's bottom centre) that centres the knife on the board at ``yaw``."""
    c = np_vec(env.board.pose.p)
    return c + np.array([-env.knife_mid_x * np.cos(yaw), -env.knife_mid_x * np.sin(yaw), env.board_top()])


def board_yaws(env: Any) -> list[float]:
    """The two knife yaws along the board's long axis, the one nearer the knife's yaw first."""
    b = actor_yaw(env.board)
    k = actor_yaw(env.knife)
    return sorted([b, b + np.pi], key=lambda y: abs(((y - k + np.pi) % (2 * np.pi)) - np.pi))


def knife_over_board_point(env: Any) -> np.ndarray:
    """The target of the knife's origin for its current yaw's nearer board direction."""
    return knife_target(env, board_yaws(env)[0])


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> place."""
    env = unwrap(sim)
    closing = closing_for_yaw(actor_yaw(env.knife) + np.pi / 2)
    yield from pick(env, "knife", grasp_center(env), grasp_candidates(closing, 2), lift=0.08)
    chosen = None
    for yaw in board_yaws(env):
        target = knife_target(env, yaw)
        q = aligned_q(env, env.knife, yaw, target, period=2 * np.pi)
        if reachable(env, tcp_for_origin(env, env.knife, target + [0, 0, CLEARANCE], q)):
            chosen = (target, q)
            break
    if chosen is None:
        yaw = board_yaws(env)[0]
        chosen = (knife_target(env, yaw), aligned_q(env, env.knife, yaw, knife_target(env, yaw), 2 * np.pi))
    yield from place(env, env.knife, "knife", chosen[0], "chopping board", q=chosen[1])

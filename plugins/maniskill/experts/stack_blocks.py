"""Scripted expert for StackBlocks-v1: pick N blocks of the named colour, nearest to the
platform first, and stack them on it (each squared with the world axes, so the tower's
faces line up)."""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from ..tasks.base import ExpertKeyframe
from .common import np_vec, unwrap
from .parts_transport import (CLEARANCE, aligned_q, actor_yaw, closing_for_yaw, grasp_candidates, pick, place, retreat)


def stack_order(env: Any) -> list[int]:
    """The indices of the N blocks the expert stacks, in order (nearest the platform first)."""
    c = np_vec(env.platform.pose.p)[:2]
    d = [float(np.linalg.norm(np_vec(b.pose.p)[:2] - c)) for b in env.blocks]
    return list(np.argsort(d)[: env.n])


def block_grasp_center(env: Any, block: Any) -> np.ndarray:
    """The block's centre (its grasp point)."""
    return np_vec(block.pose.p) + np.array([0.0, 0.0, env.BLOCK_HALF])


def stack_target(env: Any, level: int) -> np.ndarray:
    """Where the origin (bottom centre) of the ``level``-th stacked block goes."""
    return np_vec(env.platform.pose.p) + np.array([0.0, 0.0, env.PLATFORM_HEIGHT + 2 * env.BLOCK_HALF * level])


def retreated(env: Any, level: int) -> bool:
    """The open hand (its fingertips) is at least 2 cm above the tower's top (``level``
    blocks stacked), over the platform, holding nothing."""
    top = stack_target(env, level)
    p = np_vec(env.agent.tcp.pose.p)
    return (p[2] > top[2] + 0.02 and float(np.linalg.norm(p[:2] - top[:2])) < 0.04
            and not any(bool(env.agent.is_grasping(b)[0]) for b in env.blocks))


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """(approach -> grasp -> lift -> transfer -> place) for the first block, then
    (approach (up off the tower) -> approach -> grasp -> lift -> transfer -> place) for
    each further one."""
    env = unwrap(sim)
    order = stack_order(env)
    for level, i in enumerate(order):
        b = env.blocks[i]
        if level:
            yield retreat(env, "block")
        target = stack_target(env, level)
        # lift the block's bottom above the tower's top before it is carried over
        lift = max(0.1, target[2] + CLEARANCE + 0.02 - np_vec(b.pose.p)[2])
        yield from pick(env, "block", block_grasp_center(env, b), grasp_candidates(closing_for_yaw(actor_yaw(b)), 4),
                        lift=lift)
        yield from place(env, b, "block", target, "platform", q=aligned_q(env, b, 0.0, target, np.pi / 2))

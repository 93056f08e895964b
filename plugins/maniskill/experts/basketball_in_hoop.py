"""Scripted expert for BasketballInHoop-v1: pick the ball off its tee, carry it over the
hoop, lower it onto the ring's opening and let go."""

from __future__ import annotations

from typing import Any, Iterator

from ..tasks.base import ExpertKeyframe
from .common import tcp_closing_axis, unwrap
from .parts_insertion import align_insert, approach_grasp_lift

#: Height of the ball's bottom above the ring while it is carried over (m).
CLEARANCE = 0.04
#: Height of the ball's bottom above the ring when it is released (m).
RELEASE_GAP = 0.01


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> place."""
    env = unwrap(sim)
    r = env.BALL_RADIUS
    ring = env.ring_center()
    top = env.RING_HALF_H + r
    pre = ring + [0.0, 0.0, top + CLEARANCE]
    final = ring + [0.0, 0.0, top + RELEASE_GAP]
    yield from approach_grasp_lift(env, env.ball, "ball", env.grasp_point(), tcp_closing_axis(env),
                                   lift_z=pre[2] + 0.02)
    yield from align_insert(env, env.ball, "ball", "hoop", pre, final, final_phase="place", adjust=False)

"""Scripted expert for OpenJar-v1: grasp the named jar's lid, twist it counter-clockwise, lift it off."""

from __future__ import annotations

from typing import Any, Iterator

from ..tasks.base import ExpertKeyframe
from .close_jar import TWIST, pick_lid
from .common import above, keyframe, unwrap
from .parts_mechanisms import wrist_turned

#: How far the lid is lifted after the twist (its plug is 16 mm deep in the jar's mouth).
LIFT = 0.08


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> rotate -> lift."""
    env = unwrap(sim)
    yield from pick_lid(env, -TWIST)
    yield keyframe(wrist_turned(env, -TWIST), False, "rotate", "lid", ignore_collisions=True)
    yield keyframe(above(env.agent.tcp.pose.sp, LIFT), False, "lift", "lid", ignore_collisions=True)

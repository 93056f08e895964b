"""Scripted expert for InsertUsbInComputer-v1: pick the stick, bring its plug in front of
the port, align it with the port's axis and push it in."""

from __future__ import annotations

from typing import Any, Iterator

from ..tasks.base import ExpertKeyframe
from ..tasks.parts_insertion import yaw_of
from .common import pose_of, unwrap
from .parts_insertion import align_insert, approach_grasp_lift, nearest_yaw

#: Gap between the plug's tip and the computer's face before the push (m).
STANDOFF = 0.015
#: How far the tip goes into the socket (m; the socket is 3 cm deep, the plug 2.4 cm long).
DEPTH = 0.022
#: Height of the stick's centre while it is carried (m).
CARRY_Z = 0.08


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> pose-adjust -> insert."""
    env = unwrap(sim)
    R = pose_of(env.usb).to_transformation_matrix()[:3, :3]
    yield from approach_grasp_lift(env, env.usb, "usb stick", env.grasp_point(), R[:, 1], lift_z=CARRY_Z)
    pre, final = env.pre_point(STANDOFF), env.pre_point(-DEPTH)

    def yaw_delta(e):
        return nearest_yaw(yaw_of(pose_of(e.usb).q), [yaw_of(e.port_frame().q)])

    yield from align_insert(env, env.usb, "usb stick", "computer", pre, final, yaw_delta, level=True,
                            release=False)

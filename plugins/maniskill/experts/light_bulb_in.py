"""Scripted expert for LightBulbIn-v1: carry the named bulb into the socket and screw it in.

The bulb's sphere is round, so the grasp yaw is free: it is chosen so the wrist has room
for the screwing turn afterwards (``grasp_for_turn``, shared with close_jar). Transfer and
insert are closed loop: the TCP targets come from the bulb's pose in the hand as measured
after each keyframe.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from ..tasks.parts_mechanisms import yaw_of
from ..tasks.scene import yaw_quat
from .common import above, back_off, keyframe, np_vec, tcp_for_held, unwrap
from .parts_mechanisms import grasp_for_turn, wrist_turned

#: Distance of the pre-grasp pose above the grasp.
PRE = 0.05
#: The wrist turn of the screwing (radians of the last joint; positive turns the hand
#: clockwise seen from above).
TWIST = np.pi / 2
#: Heights of the bulb's centre above its seated height: after the lift, and over the socket.
LIFT_CLEARANCE = 0.07
TRANSFER_CLEARANCE = 0.04
#: The bulb is let down to this height above its seat: a little below it, so the hand
#: presses the base onto the socket's floor (the sphere slips up in the grasp the rest);
#: measured, aiming 2 mm above left one in six bulbs hanging 1 cm high on the tube's wall.
SEAT_GAP = -0.005


def pregrasp_pose(env: Any) -> sapien.Pose:
    """Where the approach ends (position only: what the approach phase check compares with)."""
    return sapien.Pose(np_vec(env.bulb.pose.p) + np.array([0.0, 0.0, PRE]))


def bulb_target(env: Any, dz: float) -> sapien.Pose:
    """The bulb upright over the socket's axis, ``dz`` above its seated height, its yaw kept."""
    c = np_vec(env.socket.pose.p)
    return sapien.Pose([c[0], c[1], c[2] + env.seated_z() + dz], yaw_quat(yaw_of(env.bulb.pose.sp)))


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> insert -> rotate."""
    env = unwrap(sim)
    grasp = grasp_for_turn(env, np_vec(env.bulb.pose.p), TWIST)
    yield keyframe(back_off(grasp, PRE), True, "approach", "bulb")
    yield keyframe(grasp, False, "grasp", "bulb", ignore_collisions=True)
    z = float(np_vec(env.bulb.pose.p)[2])
    tcp = env.agent.tcp.pose.sp
    yield keyframe(above(tcp, env.seated_z() + LIFT_CLEARANCE - z), False, "lift", "bulb", ignore_collisions=True)
    yield keyframe(tcp_for_held(env, env.bulb, bulb_target(env, TRANSFER_CLEARANCE)), False, "transfer", "bulb",
                   ignore_collisions=True)
    yield keyframe(tcp_for_held(env, env.bulb, bulb_target(env, SEAT_GAP)), False, "insert", "socket",
                   ignore_collisions=True)
    yield keyframe(wrist_turned(env, TWIST), False, "rotate", "bulb", ignore_collisions=True)

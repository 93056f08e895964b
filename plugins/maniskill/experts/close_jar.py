"""Scripted expert for CloseJar-v1: carry the lid onto the named jar and twist it.

The knob is round, so the grasp yaw is free: it is chosen so the wrist has room for the
twist afterwards (:func:`grasp_for_turn`). Transfer and place are closed loop: the TCP
targets come from the lid's pose in the hand as measured after each keyframe.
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
#: The wrist turn of the twist (radians of the last joint; positive turns the hand
#: clockwise seen from above).
TWIST = np.pi / 2
#: Heights of the lid's centre above its seated height: after the lift, and over the jar.
LIFT_CLEARANCE = 0.06
TRANSFER_CLEARANCE = 0.04
#: The lid is let down to this height above its seat (it settles the rest).
SEAT_GAP = 0.002


def knob_center(env: Any) -> np.ndarray:
    return np_vec(env.lid.pose.p) + np.array([0.0, 0.0, env.LID_HALF + env.KNOB_HALF])


def pregrasp_pose(env: Any) -> sapien.Pose:
    """Where the approach ends (position only: what the approach phase check compares with)."""
    return sapien.Pose(knob_center(env) + np.array([0.0, 0.0, PRE]))


def lid_target(env: Any, jar: Any, dz: float) -> sapien.Pose:
    """The lid upright over ``jar``'s axis, ``dz`` above its seated height, its yaw kept."""
    c = np_vec(jar.pose.p)
    return sapien.Pose([c[0], c[1], c[2] + env.seated_z() + dz], yaw_quat(yaw_of(env.lid.pose.sp)))


def pick_lid(env: Any, turn: float) -> Iterator[ExpertKeyframe]:
    """approach -> grasp (the knob, the wrist left room for ``turn``)."""
    grasp = grasp_for_turn(env, knob_center(env), turn)
    yield keyframe(back_off(grasp, PRE), True, "approach", "lid")
    yield keyframe(grasp, False, "grasp", "lid", ignore_collisions=True)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer -> place -> rotate."""
    env = unwrap(sim)
    yield from pick_lid(env, TWIST)
    lid_z = float(np_vec(env.lid.pose.p)[2])
    tcp = env.agent.tcp.pose.sp
    yield keyframe(above(tcp, env.seated_z() + LIFT_CLEARANCE - lid_z), False, "lift", "lid", ignore_collisions=True)
    jar = env.target_jar()
    yield keyframe(tcp_for_held(env, env.lid, lid_target(env, jar, TRANSFER_CLEARANCE)), False, "transfer", "lid",
                   ignore_collisions=True)
    yield keyframe(tcp_for_held(env, env.lid, lid_target(env, jar, SEAT_GAP)), False, "place", "jar",
                   ignore_collisions=True)
    yield keyframe(wrist_turned(env, TWIST), False, "rotate", "lid", ignore_collisions=True)

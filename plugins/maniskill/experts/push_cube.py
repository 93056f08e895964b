"""Scripted experts for PushCube-v1 and PullCube-v1: slide a cube along x to a target disc.

The gripper is closed first so the two fingers form one flat pusher; the TCP goes down
behind (push) or beyond (pull) the cube at its centre height and then moves along x
until the cube's centre is over the target's centre.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien
from transforms3d.quaternions import axangle2quat, qmult

from ..tasks.base import ExpertKeyframe
from .common import first_reachable, keyframe, np_vec, unwrap

#: Distance from the cube's centre to the TCP where the closed fingers start: the cube's
#: half size (2 cm) plus a 3 cm gap so the descent does not touch the cube.
STANDOFF = 0.05
#: Distance from the TCP to the cube's centre while in contact (the half size plus the
#: half thickness of the closed fingertips, about 1 cm); aiming with it puts the cube's
#: centre near the target's centre rather than at the edge of the 10 cm success disc.
CONTACT_OFFSET = 0.03
#: Height of the approach above the cube before descending beside it.
HOVER = 0.1
#: Pitches (rad) of the hand toward the push direction tried when the vertical hand
#: cannot reach the end of the push.
PITCHES = (0.0, np.deg2rad(25), np.deg2rad(45))


def _slide(sim: Any, direction: float, phase: str) -> Iterator[ExpertKeyframe]:
    env = unwrap(sim)
    q0 = np_vec(env.agent.tcp.pose.q)  # the start orientation: fingers point down
    cube = np_vec(env.obj.pose.p)
    goal = np_vec(env.goal_region.pose.p)
    start = cube - np.array([direction * STANDOFF, 0.0, 0.0])
    # aim the cube's centre at the target's centre. Targets near the far end of their
    # range (0.3 m out) are beyond the vertical hand's reach at table height: then the hand
    # is pitched toward the push (which extends the reach) and, failing that, the push
    # stops short (the success disc has a 10 cm radius). The pitch is chosen for the end
    # of the push and kept for the whole keyframe sequence, so the pusher does not turn
    # while in contact.
    candidates = []
    for short in (0.0, 0.03, 0.06):
        for pitch in PITCHES:
            q = qmult(axangle2quat([0.0, 1.0, 0.0], -direction * pitch), q0)
            end = np.array([goal[0] - direction * (CONTACT_OFFSET + short), cube[1], start[2]])
            candidates.append(sapien.Pose(end, q))
    end_pose = first_reachable(env, candidates)
    q = end_pose.q
    # gripper_open=False: the fingers close at the hover pose, before any contact
    yield keyframe(sapien.Pose(start + [0, 0, HOVER], q), False, "approach", "cube")
    yield keyframe(sapien.Pose(start, q), False, "approach", "cube", ignore_collisions=True)
    cube = np_vec(env.obj.pose.p)
    end_pose = sapien.Pose([end_pose.p[0], cube[1], end_pose.p[2]], q)
    yield keyframe(end_pose, False, phase, "cube", ignore_collisions=True)


def push_expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach (hover) -> approach (behind the cube) -> push (to the target)."""
    yield from _slide(sim, +1.0, "push")


def pull_expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach (hover) -> approach (beyond the cube) -> pull (to the target)."""
    yield from _slide(sim, -1.0, "pull")

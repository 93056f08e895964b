"""Scripted expert for PokeCube-v1: grasp a peg and poke a cube with it onto a target.

The peg lies along +x with the cube ahead of it (in x; the y offset is random). The
peg is grasped behind its centre so its head sticks out, carried level to just behind
the cube (closed loop: the head's position is computed from the peg's actual pose in
the hand), and pushed along +x until the cube's centre is over the target's centre.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import first_reachable, keyframe, np_vec, pick, pose_of, tcp_pose, unwrap

#: Where the peg is grasped, along its axis from its centre (negative: toward its tail).
GRASP_OFFSET = -0.06
#: Height of the peg's centre while carried and pushing: its half width (2.5 cm) plus 5 mm
#: so it does not drag on the table.
CARRY_Z = 0.03
#: Gap between the peg's head and the cube's near face before the push.
GAP = 0.02


def _head_in_tcp(env: Any) -> np.ndarray:
    """The peg head's position in the TCP frame (as it is held now)."""
    head = pose_of(env.peg) * sapien.Pose([env.peg_half_length, 0.0, 0.0])
    return np.asarray((tcp_pose(env).inv() * head).p)


def _tcp_for_head(env: Any, head_target: np.ndarray) -> sapien.Pose:
    tcp = tcp_pose(env)
    R = tcp.to_transformation_matrix()[:3, :3]
    return sapien.Pose(np.asarray(head_target) - R @ _head_in_tcp(env), tcp.q)


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift (peg) -> transfer (peg, behind the cube) -> push (cube)."""
    env = unwrap(sim)
    peg = pose_of(env.peg)
    axis = peg.to_transformation_matrix()[:3, 0]
    closing = np.cross([0.0, 0.0, 1.0], axis)
    center = np.asarray(peg.p) + GRASP_OFFSET * axis
    yield from pick(env, env.peg, "peg", closing, grasp_center=center, lift=0.05)

    cube = np_vec(env.cube.pose.p)
    head_z = CARRY_Z
    behind = np.array([cube[0] - env.cube_half_size - GAP, cube[1], head_z])
    # come in at the carry height from above-behind, then lower: the peg never sweeps the cube
    yield keyframe(_tcp_for_head(env, behind + [0.0, 0.0, 0.05]), False, "transfer", "peg", ignore_collisions=True)
    yield keyframe(_tcp_for_head(env, behind), False, "transfer", "peg", ignore_collisions=True)
    goal = np_vec(env.goal_region.pose.p)
    cube = np_vec(env.cube.pose.p)
    # the head ends where the cube's near face must be when its centre is on the target
    # the success disc has a 5 cm radius: where the arm cannot reach the full push at table
    # height, stopping up to 3 cm short still lands the cube inside it
    candidates = [_tcp_for_head(env, np.array([goal[0] - env.cube_half_size - short, cube[1], head_z]))
                  for short in (0.0, 0.01, 0.02, 0.03)]
    yield keyframe(first_reachable(env, candidates), False, "push", "cube", ignore_collisions=True)

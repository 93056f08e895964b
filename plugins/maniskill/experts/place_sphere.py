"""Scripted expert for PlaceSphere-v1: put a 2 cm sphere into a tiny square bin.

The bin's inner square is exactly the sphere's diameter (4 cm) and success needs the
sphere within 5 mm of the bin's centre, so ManiSkill's open-loop solution (8/20 here)
misses often. This expert closes the fingers diagonally across the bin (at 45 degrees to
its walls, so the fingertips go down inside the square instead of onto a wall) and
places closed loop: the sphere's position in the hand is re-read before the carry and
before the final descent.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from ..tasks.base import ExpertKeyframe
from .common import np_vec, pick, place_at, unwrap


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer (over the bin) -> place (in the bin)."""
    env = unwrap(sim)
    bin_R = env.bin.pose.sp.to_transformation_matrix()[:3, :3]
    diagonal = (bin_R[:, 0] + bin_R[:, 1]) / np.sqrt(2.0)
    yield from pick(env, env.obj, "sphere", diagonal, lift=0.08)
    # the sphere rests on the bin floor: its centre one radius above the floor's top face
    floor_top = np_vec(env.bin.pose.p)[2] + env.block_half_size[0]
    target = np_vec(env.bin.pose.p)
    target[2] = floor_top + env.radius
    yield from place_at(env, env.obj, "sphere", target, "bin", closing=diagonal, clearance=0.04,
                        release_gap=0.002)

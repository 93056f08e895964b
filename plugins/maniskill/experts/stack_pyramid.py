"""Scripted expert for StackPyramid-v1: set the red cube beside the green one, then the
blue cube on top of both.

ManiSkill's solution (17/20 here) drops the first cube at 0.8 x the second's position
and stacks open loop. This one squares each cube with the green cube (so the top cube
rests on two parallel faces), places the red cube 2 mm from the green one along the
green cube's face normal that is nearest the red cube's side, and places the blue cube
over the midpoint of the two cubes as they actually ended up. Every grasp closes along
the axis that keeps the fingers off neighbouring cubes (measured: fingers landing on a
neighbour or in the 2 mm gap were the failures).
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np

from ..tasks.base import ExpertKeyframe
from .common import box_grasp_closing, np_vec, pick, place_at, unwrap

#: Gap left between the two base cubes (their faces), metres.
SIDE_GAP = 0.002
#: Cubes closer than this (m, centre to centre) constrain which way a grasp may close.
NEIGHBOUR = 0.12


def _clear_closing(env: Any, cube: Any, others: list[Any]) -> np.ndarray:
    """A closing direction for a top-down grasp of ``cube`` whose fingers do not come down
    on a neighbouring cube: of the cube's two face normals, the one most perpendicular to
    the directions to the cubes within NEIGHBOUR m (the open fingers reach 5 cm out)."""
    R = cube.pose.sp.to_transformation_matrix()[:3, :3]
    p = np_vec(cube.pose.p)
    dirs = []
    for o in others:
        d = (np_vec(o.pose.p) - p)[:2]
        if np.linalg.norm(d) < NEIGHBOUR:
            dirs.append(d / np.linalg.norm(d))
    if not dirs:
        return box_grasp_closing(env, cube)
    return min((R[:, 0], R[:, 1]), key=lambda u: max(abs(float(u[:2] @ d)) / np.linalg.norm(u[:2]) for d in dirs))


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """pick and place the red cube next to the green one, then the blue one on top."""
    env = unwrap(sim)
    a, b, c = env.cubeA, env.cubeB, env.cubeC
    h = float(np_vec(env.cube_half_size)[2])
    Rb = b.pose.sp.to_transformation_matrix()[:3, :3]
    pb, pa = np_vec(b.pose.p), np_vec(a.pose.p)
    # of the green cube's four side normals, the one pointing most toward the red cube
    normals = [Rb[:, 0], -Rb[:, 0], Rb[:, 1], -Rb[:, 1]]
    side = max(normals, key=lambda n: float(n[:2] @ (pa - pb)[:2]))
    side = side / np.linalg.norm(side)
    # the held cubes are squared with the green one and held across the pyramid's long
    # axis: fingers closing along `side` would come down in the 2 mm gap between the red
    # and green cubes (placing the red one) or on their tops (placing the blue one)
    square = Rb[:, 1] if abs(float(side @ Rb[:, 0])) > 0.5 else Rb[:, 0]

    yield from pick(env, a, "red cube", _clear_closing(env, a, [b, c]))
    target = pb + side * (2 * h + SIDE_GAP)
    target[2] = h
    yield from place_at(env, a, "red cube", target, "table", closing=square, clearance=0.04)

    yield from pick(env, c, "blue cube", _clear_closing(env, c, [a, b]))
    top = (np_vec(a.pose.p) + np_vec(b.pose.p)) / 2.0
    top[2] = max(np_vec(a.pose.p)[2], np_vec(b.pose.p)[2]) + 2 * h
    yield from place_at(env, c, "blue cube", top, "red and green cubes", closing=square, clearance=0.04)

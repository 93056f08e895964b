"""Scripted expert for PullCubeTool-v1: use an L-shaped tool to pull a far cube closer.

The grasp and hook placement follow ManiSkill's motion-planning solution (its offsets
put the hook's inner face behind the cube); the tool is held at its handle's near end.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien
from mani_skill.examples.motionplanning.base_motionplanner.utils import compute_grasp_info_by_obb, get_actor_obb

from ..tasks.base import ExpertKeyframe
from .common import back_off, first_reachable, keyframe, np_vec, tcp_closing_axis, tcp_pose, unwrap

#: Height the tool is carried at, clear of the cube.
CARRY_HEIGHT = 0.35
#: The success test: the cube within this distance (m) of the robot base (xy).
SUCCESS_DISTANCE = 0.6
#: Where a pull aims to leave the cube (m from the base): 8 cm inside the success radius.
TARGET_DISTANCE = 0.52
#: The longest pull (m), ManiSkill's value.
MAX_PULL = 0.35
#: Extra hook-and-pull attempts when the cube is still too far after a pull.
RETRIES = 1


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift -> transfer (over the cube) -> approach (hook behind the
    cube) -> pull (cube); then, if the cube is still too far, lift -> transfer -> approach
    -> pull once more."""
    env = unwrap(sim)
    grasp = tool_grasp_pose(env)
    yield keyframe(back_off(grasp, 0.05), True, "approach", "tool")
    yield keyframe(grasp, False, "grasp", "tool", ignore_collisions=True)
    yield keyframe(sapien.Pose(grasp.p + [0, 0, CARRY_HEIGHT], grasp.q), False, "lift", "tool",
                   ignore_collisions=True)

    # closed loop: if the cube is still too far after a pull (the hook slipped off it, or
    # a sampled path swung the tool), lift the tool and hook the cube again
    for attempt in range(1 + RETRIES):
        if attempt and _pulled_close(env):
            return
        if attempt:
            tcp = tcp_pose(env)
            yield keyframe(sapien.Pose(np.asarray(tcp.p) + [0, 0, CARRY_HEIGHT - 0.05], grasp.q), False,
                           "lift", "tool", ignore_collisions=True)
        yield keyframe(sapien.Pose(over_cube_point(env), grasp.q), False, "transfer", "tool", ignore_collisions=True)
        hook = first_reachable(env, [sapien.Pose(p, grasp.q) for p in hook_points(env)])
        yield keyframe(hook, False, "approach", "cube", ignore_collisions=True)
        yield keyframe(hook * sapien.Pose([-_pull_distance(env), 0, 0]), False, "pull", "cube",
                       ignore_collisions=True)


def tool_grasp_pose(env: Any) -> sapien.Pose:
    """The top-down grasp of the tool's handle (ManiSkill's grasp, 2 cm toward its near end),
    closing along the tool's short side with the sign nearest the current TCP closing axis."""
    tool = env.l_shape_tool
    info = compute_grasp_info_by_obb(get_actor_obb(tool), approaching=np.array([0.0, 0.0, -1.0]),
                                     target_closing=tcp_closing_axis(env), depth=0.03)
    grasp = env.agent.build_grasp_pose(np.array([0.0, 0.0, -1.0]), info["closing"], tool.pose.sp.p)
    return grasp * sapien.Pose([0.02, 0, 0])


def over_cube_point(env: Any) -> np.ndarray:
    """Where a transfer takes the TCP: beyond the cube's far side at carry height."""
    cube = np_vec(env.cube.pose.p)
    return cube + np.array([-(env.hook_length + env.cube_half_size + 0.08), 0.0, CARRY_HEIGHT - 0.05])


def hook_points(env: Any) -> list[np.ndarray]:
    """The TCP positions that lower the hook behind the cube, most clearance first.

    ManiSkill's offset leaves 4 cm between the cube's far face and the hook; for cubes
    near the far end of their range the arm cannot stretch that far at table height, so
    closer settings (2 cm, 1 cm clearance) are tried next. The TCP is held at the tool's
    centre height, so the tool's underside just clears the table.
    """
    cube = np_vec(env.cube.pose.p)
    points = []
    for behind in (env.hook_length + env.cube_half_size, 0.09, 0.1):
        p = cube + np.array([-behind, -0.067, 0.0])
        p[2] = env.height / 2 + 0.002
        points.append(p)
    return points


def _base_xy(env: Any) -> np.ndarray:
    return np_vec(env.agent.robot.get_links()[0].pose.p)[:2]


def _pulled_close(env: Any) -> bool:
    """The task's success test (cube within 0.6 m of the base), with a 2 cm margin."""
    return float(np.linalg.norm(np_vec(env.cube.pose.p)[:2] - _base_xy(env))) < SUCCESS_DISTANCE - 0.02


def _pull_distance(env: Any) -> float:
    """How far to drag the cube along -x so it ends TARGET_DISTANCE from the base: no
    further, since the end of a long pull is close to the base, where straight-line
    (screw) motions run out of reach and the planner falls back to sampled paths."""
    cube = np_vec(env.cube.pose.p)[:2] - _base_xy(env)
    reach = np.sqrt(max(TARGET_DISTANCE ** 2 - cube[1] ** 2, 0.0))
    return float(np.clip(cube[0] - reach, 0.05, MAX_PULL))

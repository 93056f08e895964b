"""OpenDoor: grasp the door's handle and swing the door open.

**Task Description**
A door frame (two posts and a lintel, made of boxes) faces the robot, with a door hung
on a vertical hinge along the frame's right edge (the family's ``Container`` door, see
docs/tasks/containers.md) and a vertical bar handle near its free edge. The Panda
grasps the handle horizontally and swings the door outward (toward itself) about its
hinge, the hand following the handle's arc.

**Randomizations**
- the frame's front plane at world x uniform in [0.10, 0.14], its centre at y uniform in
  [-0.12, -0.04], its yaw uniform in [-0.2, 0.2] rad (RLBench's open_door has no
  variations either); the arm starts from the containers family's start pose with the
  table scene's joint noise

**Success Conditions**
- the door has swung open by at least ``OPEN_ANGLE`` (of its 1.6 rad range)

**Atomic-Action Sequence**
approach (handle) -> grasp (handle) -> revolve-out (door)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from mani_skill.utils.registration import register_env

from ..experts.open_door import expert, pre_grasp_pose
from .base import MSTask, register_task
from .parts_containers import tcp_near
from .parts_mechanisms2 import DoorEnv


@register_env("OpenDoor-v1", max_episode_steps=300)
class OpenDoorEnv(DoorEnv):
    """A closed door in a frame; open it."""

    OPEN_ANGLE = np.deg2rad(45)

    def _init_objects(self, rng) -> None:
        self._place_frame(rng, 0.0)

    def _success(self) -> bool:
        return self.door_q() >= self.OPEN_ANGLE

    def debug_state(self) -> str:
        return f"q={np.degrees(self.door_q()):.1f} held={bool(self.agent.is_grasping(self.door)[0])}"


def phase_checks(env: Any) -> list:
    return [
        lambda env: tcp_near(env.unwrapped, pre_grasp_pose(env.unwrapped)),
        lambda env: bool(env.unwrapped.agent.is_grasping(env.unwrapped.door)[0]),
        lambda env: env.unwrapped.door_q() >= env.unwrapped.OPEN_ANGLE,
    ]


TASK = register_task(MSTask(
    sim_task="OpenDoor-v1",
    env_id="OpenDoor-v1",
    instruction="open the door",
    variations=(
        "grip the door handle and swing the door open",
        "pull the door open by its handle",
        "open the door in the frame",
    ),
    expert=expert,
    phases=("approach", "grasp", "revolve-out"),
    phase_objects=("door handle", "door handle", "door"),
    phase_checks=phase_checks,
))

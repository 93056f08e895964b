"""CloseMicrowave: push a microwave's open door shut.

**Task Description**
A microwave oven stands on the table facing the robot with its door (on a vertical hinge
along its left edge, seen from the robot) standing open. The Panda closes its gripper,
lowers the fingers beside the door's outer face and pushes the door shut along its arc
(RLBench's ``close_microwave``, the paper's example of revolve-in: "contact may be
maintained without a grasp when pushing is sufficient").

Deviations from RLBench: the microwave is 22 x 16 cm; the door starts 60-90 degrees open.

**Randomizations**
- the microwave's bottom centre: x uniform in [0.16, 0.2], y uniform in [0.05, 0.1]
  (left of the centre line: the open door swings toward the robot and must be clear of
  the hand's start pose), yaw uniform in [-0.15, 0.15] rad
- the door's start angle: uniform in [60, 90] degrees

**Success Conditions**
- the door's joint angle is below ``CLOSED`` (0.1 rad, about 6 degrees)

**Atomic-Action Sequence**
approach (door, hover with the gripper closed) -> approach (door, the fingers beside its
outer face) -> revolve-in (door, pushed shut along its arc)
"""

from __future__ import annotations

from mani_skill.utils.registration import register_env

from ..experts.close_door import expert
from .base import MSTask, register_task
from .close_door import CloseDoorEnv, phase_checks
from .open_microwave import MICROWAVE


@register_env("CloseMicrowave-v1", max_episode_steps=200)
class CloseMicrowaveEnv(CloseDoorEnv):
    SPEC = MICROWAVE
    NAME = "microwave"
    Y = (0.05, 0.1)
    PUSH_RADIUS = 0.13


TASK = register_task(MSTask(
    sim_task="CloseMicrowave-v1",
    env_id="CloseMicrowave-v1",
    instruction="close microwave",
    variations=(
        "shut the microwave door",
        "push the microwave's door closed",
        "close the microwave",
    ),
    expert=expert,
    phases=("approach", "approach", "revolve-in"),
    phase_objects=("door", "door", "door"),
    phase_checks=phase_checks,
))

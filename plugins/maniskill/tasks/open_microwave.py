"""OpenMicrowave: swing a microwave's door open by its handle.

**Task Description**
A microwave oven (a dark block with a black door) stands on the table facing the robot,
its door closed. The door hangs on a vertical hinge along its left edge (seen from the
robot) and has a vertical bar handle near its right edge. The Panda grasps the bar from
above and swings the door outward about its hinge (RLBench's ``open_microwave``;
revolve-out).

Deviations from RLBench: the handle is a bar standing off the door with a free top, so
it is grasped from above (see ``open_door``); the microwave is 22 x 16 cm, low enough for
the Panda's reach.

**Randomizations**
- the microwave's bottom centre: x uniform in [0.16, 0.2], y uniform in [-0.06, 0.06],
  yaw uniform in [-0.15, 0.15] rad

**Success Conditions**
- the door's joint angle is at least ``OPEN`` (1.05 rad, 60 degrees)

**Atomic-Action Sequence**
approach (handle, from above) -> grasp (handle) -> revolve-out (door, swung out about its hinge)
"""

from __future__ import annotations

from mani_skill.utils.registration import register_env

from .base import MSTask, register_task
from .open_door import OpenDoorEnv, phase_checks
from .parts_hinges import DoorSpec
from ..experts.open_door import expert

#: the microwave: a dark body, a black (glass) door hinged on the robot's left
MICROWAVE = DoorSpec(body=(0.09, 0.11, 0.08), hinge_side=1.0, body_color="gray", door_color="black")


@register_env("OpenMicrowave-v1", max_episode_steps=200)
class OpenMicrowaveEnv(OpenDoorEnv):
    SPEC = MICROWAVE
    NAME = "microwave"


TASK = register_task(MSTask(
    sim_task="OpenMicrowave-v1",
    env_id="OpenMicrowave-v1",
    instruction="open microwave",
    variations=(
        "open the microwave door",
        "swing the microwave's door open",
        "pull the microwave open by its handle",
    ),
    expert=expert,
    phases=("approach", "grasp", "revolve-out"),
    phase_objects=("handle", "handle", "door"),
    phase_checks=phase_checks,
))

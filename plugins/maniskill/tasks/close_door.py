"""CloseDoor: push a cabinet's open door shut.

**Task Description**
A wooden cabinet stands on the table facing the robot with its door (on a vertical
hinge along its right edge, seen from the robot) standing open. The Panda closes its
gripper, lowers the fingers beside the door's outer face and pushes the door shut,
following the door's arc about its hinge (RLBench's ``close_door``; revolve-in, the
paper's "contact may be maintained without a grasp when pushing is sufficient").

Deviations from RLBench: a 20 x 20 cm cabinet door rather than a room door (see
``open_door``); the door starts 60-90 degrees open.

**Randomizations**
- the cabinet's bottom centre: x uniform in [0.16, 0.2], y uniform in [-0.1, -0.05] (right of the centre line: the
  open door swings toward the robot and must be clear of the hand's start pose),
  yaw uniform in [-0.15, 0.15] rad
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
from ..experts.common import above
from ..experts.parts_hinges import door_push_start
from .base import MSTask, register_task
from .parts_hinges import DoorSpec, HingedDoorEnv
from .parts_surface import tcp_near


@register_env("CloseDoor-v1", max_episode_steps=200)
class CloseDoorEnv(HingedDoorEnv):
    SPEC = DoorSpec(body=(0.08, 0.1, 0.1), hinge_side=-1.0)
    #: the cabinet stands right of the centre line, so that the open door (which swings
    #: toward the robot) stays clear of the hand's start pose
    Y = (-0.1, -0.05)
    START_DEG = (60.0, 90.0)
    CLOSED = 0.1
    #: where the fingers push: this far from the hinge along the door
    PUSH_RADIUS = 0.12
    HOVER = 0.08
    STEPS = 1

    def _success(self):
        return self.door_angle() < self.CLOSED


def phase_checks(env):
    env = env.unwrapped

    # the pre-push pose is a function of the door's current angle: the approach checks
    # are evaluated while the door is still where it started
    def pose():
        return door_push_start(env, env.cabinet, env.SPEC, env.PUSH_RADIUS)

    return [
        lambda e: tcp_near(env, above(pose(), env.HOVER).p),
        lambda e: tcp_near(env, pose().p),
        lambda e: env._success(),
    ]


TASK = register_task(MSTask(
    sim_task="CloseDoor-v1",
    env_id="CloseDoor-v1",
    instruction="close the door",
    variations=(
        "shut the cabinet door",
        "push the open door closed",
        "close the cabinet's door",
    ),
    expert=expert,
    phases=("approach", "approach", "revolve-in"),
    phase_objects=("door", "door", "door"),
    phase_checks=phase_checks,
))

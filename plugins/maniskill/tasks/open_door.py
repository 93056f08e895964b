"""OpenDoor: swing a cabinet's door open by its handle.

**Task Description**
A wooden cabinet stands on the table facing the robot, its door closed. The door hangs on
a vertical hinge along its right edge (seen from the robot) and has a vertical bar handle
near its left edge. The Panda grasps the bar from above and swings the door outward
about its hinge (RLBench's ``open_door``: revolve-out, a hinged part turned away from its
closed configuration).

Deviations from RLBench: RLBench's door is a full-height room door with a lever handle;
here it is a 20 x 20 cm cabinet door (the Panda reaches horizontal poses only below about
0.2 m), and the bar's top is free so it can be grasped from above: the swing is then a
turn of the downward-pointing hand about a vertical line, which the screw planner follows
(the earlier horizontal-grasp attempt failed, see docs/tasks/bulbs-doors.md).

**Randomizations**
- the cabinet's bottom centre: x uniform in [0.16, 0.2], y uniform in [-0.06, 0.06],
  yaw uniform in [-0.15, 0.15] rad

**Success Conditions**
- the door's joint angle is at least ``OPEN`` (1.05 rad, 60 degrees)

**Atomic-Action Sequence**
approach (handle, from above) -> grasp (handle) -> revolve-out (door, swung out about its hinge)
"""

from __future__ import annotations

from mani_skill.utils.registration import register_env

from ..experts.open_door import expert
from ..experts.parts_hinges import PRE_GRASP, door_grasp_pose
from ..experts.common import above
from .base import MSTask, register_task
from .parts_hinges import DoorSpec, HingedDoorEnv
from .parts_surface import grasping, tcp_near


@register_env("OpenDoor-v1", max_episode_steps=200)
class OpenDoorEnv(HingedDoorEnv):
    SPEC = DoorSpec(body=(0.08, 0.1, 0.1), hinge_side=-1.0)
    OPEN = 1.05
    #: where the expert swings the door to
    TARGET = 1.4
    STEPS = 1

    def _success(self):
        return self.door_angle() >= self.OPEN


def approach_pose(env):
    """The pre-grasp the expert aims at (over the handle bar's top)."""
    return above(door_grasp_pose(env, env.cabinet, env.SPEC, turn=env.TARGET - env.door_angle()), PRE_GRASP)


def door_link(env):
    return env.cabinet.links_map["door"]


def phase_checks(env):
    env = env.unwrapped
    return [
        lambda e: tcp_near(env, approach_pose(env).p),
        lambda e: grasping(env, door_link(env)),
        lambda e: env._success(),
    ]


TASK = register_task(MSTask(
    sim_task="OpenDoor-v1",
    env_id="OpenDoor-v1",
    instruction="open the door",
    variations=(
        "swing the cabinet door open",
        "pull the door open by its handle",
        "open the cabinet's door",
    ),
    expert=expert,
    phases=("approach", "grasp", "revolve-out"),
    phase_objects=("handle", "handle", "door"),
    phase_checks=phase_checks,
))

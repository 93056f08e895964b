"""PressSwitch: toggle a rocker switch on a switch box by pressing its raised end.

**Task Description**
A white switch box stands on the table with a rocker switch on its top: a silver rocker
on a revolute joint (about a horizontal axis through its centre) with joint friction, so
it stays where it is left. It starts off, its red-marked end raised; the Panda closes its
gripper and presses the raised end down, which turns the rocker over to "on". RLBench's
``press_switch`` mounts the switch on the front of a box and flips it with a
sideways push; here the box faces up so the press is along the vertical contact normal,
the same atomic action (press) with a more robust contact.

**Randomizations**
- the box's xy uniform in x in [-0.1, 0.15], y in [-0.2, 0.2]; its yaw uniform in [-pi, pi]
  (so the raised end can face any way)

**Success Conditions**
- the rocker's angle is past ``ON_FRACTION`` of the way from off to on (past its centre,
  where friction keeps it)

**Atomic-Action Sequence**
approach (hover over the raised end, the gripper closes) -> press (the raised end down)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.press_switch import expert, hover_pose
from .base import MSTask, register_task
from .parts_mechanisms import rocker_links, tcp_near
from .scene import LexiTableEnv, build_articulation, joint, link, set_pose, yaw_quat


@register_env("PressSwitch-v1", max_episode_steps=100)
class PressSwitchEnv(LexiTableEnv):
    """A rocker switch on a box; press its raised end to turn it on."""

    HOUSING_HALF = (0.05, 0.04, 0.03)
    ROCKER_HALF = (0.035, 0.025, 0.006)
    ANGLE = 0.3  # rad: the rocker turns between -ANGLE (off) and +ANGLE (on)
    #: Where along the rocker (its frame's x, metres) the expert presses.
    PRESS_X = 0.024
    X_RANGE = (-0.1, 0.15)
    Y_RANGE = (-0.2, 0.2)
    ON_FRACTION = 0.75  # of the way from -ANGLE to +ANGLE

    def _load_objects(self, options: dict):
        self.switch = build_articulation(self.scene, "switch", rocker_links(self.HOUSING_HALF, self.ROCKER_HALF,
                                                                           self.ANGLE))
        self.rocker = link(self.switch, "rocker")
        self.rocker_joint = joint(self.switch, "rocker")

    def _init_objects(self, rng: np.random.Generator):
        xy = [rng.uniform(*self.X_RANGE), rng.uniform(*self.Y_RANGE)]
        set_pose(self.switch, [xy[0], xy[1], 0.0], yaw_quat(float(rng.uniform(-np.pi, np.pi))))
        self.switch.set_qpos(np.array([-self.ANGLE]))
        self.switch.set_qvel(np.zeros(1))

    def angle(self) -> float:
        return float(self.switch.get_qpos()[0, 0])

    def is_on(self) -> bool:
        return self.angle() > -self.ANGLE + 2 * self.ANGLE * self.ON_FRACTION

    def press_point(self, angle: float) -> np.ndarray:
        """World position of the press point on the rocker's top when it is at ``angle``."""
        j = self.rocker_joint
        frame = self.switch.pose.sp * j.get_pose_in_parent().sp  # the joint frame (x = pivot axis)
        # turning by `angle` about the joint's x axis, back into the rocker's own axes
        turn = sapien.Pose(q=[np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0])
        rocker = frame * turn * j.get_pose_in_child().sp.inv()
        return np.asarray((rocker * sapien.Pose([self.PRESS_X, 0.0, self.ROCKER_HALF[2]])).p)

    def yaw(self) -> float:
        R = self.switch.pose.sp.to_transformation_matrix()
        return float(np.arctan2(R[1, 0], R[0, 0]))

    def _success(self) -> bool:
        return self.is_on()

    def debug_state(self) -> str:
        return f"angle={self.angle():.3f}"


def phase_checks(env: Any) -> list:
    return [lambda env: tcp_near(env, hover_pose(env.unwrapped)),
            lambda env: env.unwrapped.is_on()]


TASK = register_task(MSTask(
    sim_task="PressSwitch-v1",
    env_id="PressSwitch-v1",
    instruction="press the switch",
    variations=(
        "turn the switch on",
        "flip the rocker switch on the box",
        "push the raised end of the switch down",
    ),
    expert=expert,
    phases=("approach", "press"),
    phase_objects=("switch", "switch"),
    phase_checks=phase_checks,
))

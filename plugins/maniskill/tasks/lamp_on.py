"""LampOn: switch a desk lamp on by pressing the push button on its base.

**Task Description**
A desk lamp made of primitives stands on the table: a wooden base, a pole with a shade
and a bulb on top, and a red push button on the base in front of the pole (a cap on a
spring-loaded prismatic joint, the family's button part). Pressing the button down past
its travel switches the lamp on: the bulb turns from grey to a glowing yellow and stays
lit when the button springs back (a click switch), as RLBench's ``lamp_on`` lights its
bulb.

**Randomizations**
- the lamp's xy uniform in x in [0.03, 0.15], y in [-0.2, 0.2] (in front of the robot's
  start pose, so the shade never meets the hand); its yaw uniform in
  [-pi/3, pi/3] (the pole stays on the far side of the button from the robot, so it
  never stands between the hand and the button)

**Success Conditions**
- the button has been pressed past ``PRESSED_FRACTION`` of its travel (the lamp is on;
  latched, since the spring pushes the cap back up afterwards)

**Atomic-Action Sequence**
approach (hover over the button, the gripper closes) -> press (the button)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.lamp_on import expert, hover_pose
from .base import MSTask, register_task
from .parts_mechanisms import BUTTON_TRAVEL, button_links, cap_rest_top_z, set_color, spring, tcp_near
from .scene import UPRIGHT, LexiTableEnv, LinkSpec, box, build_articulation, cylinder, joint, link, set_pose, sphere, yaw_quat


@register_env("LampOn-v1", max_episode_steps=100)
class LampOnEnv(LexiTableEnv):
    """A lamp with a push button on its base."""

    BASE_HALF = (0.1, 0.06, 0.015)
    BUTTON_AT = -0.045  # the button's x on the base (the robot's side at yaw 0)
    POLE_AT = 0.065
    #: Low enough that the shade stays under the wrist while the hand presses the button.
    POLE_HEIGHT = 0.10
    BULB_RADIUS = 0.03
    #: The lamp stays in front of the robot's start pose, so its shade never meets the hand.
    X_RANGE = (0.03, 0.15)
    Y_RANGE = (-0.2, 0.2)
    YAW_RANGE = (-np.pi / 3, np.pi / 3)
    PRESSED_FRACTION = 0.6
    SPRING_STIFFNESS = 300.0
    SPRING_DAMPING = 5.0
    BULB_OFF = (0.6, 0.6, 0.6)
    BULB_ON = (1.0, 0.95, 0.3)

    def _load_objects(self, options: dict):
        bx, by, bz = self.BASE_HALF
        top = 2 * bz
        ph = self.POLE_HEIGHT
        base = LinkSpec("base", [
            box((bx, by, bz), (0, 0, bz), "wood"),
            cylinder(0.012, ph / 2, (self.POLE_AT, 0, top + ph / 2), "silver", q=UPRIGHT),
            # a conical-looking shade: two stacked discs over the bulb
            cylinder(0.045, 0.012, (self.POLE_AT, 0, top + ph + 0.012), "green", q=UPRIGHT),
            cylinder(0.035, 0.015, (self.POLE_AT, 0, top + ph + 0.036), "green", q=UPRIGHT),
        ])
        bulb = LinkSpec("bulb", [sphere(self.BULB_RADIUS, (self.POLE_AT, 0, top + ph - 0.01), "white")],
                        parent="base")
        links = [base, bulb, *button_links("button_", "red", parent="base", at=(self.BUTTON_AT, 0.0, top),
                                            housing_color="black")]
        self.lamp = build_articulation(self.scene, "lamp", links)
        self.bulb = link(self.lamp, "bulb")
        spring(joint(self.lamp, "button_cap"), self.SPRING_STIFFNESS, self.SPRING_DAMPING)
        self.lit = False

    def _init_objects(self, rng: np.random.Generator):
        xy = [rng.uniform(*self.X_RANGE), rng.uniform(*self.Y_RANGE)]
        set_pose(self.lamp, [xy[0], xy[1], 0.0], yaw_quat(float(rng.uniform(*self.YAW_RANGE))))
        self.lamp.set_qpos(np.zeros(1))
        self.lamp.set_qvel(np.zeros(1))
        self.lit = False
        set_color(self.bulb, self.BULB_OFF, emission=(0.0, 0.0, 0.0))

    def depression(self) -> float:
        return float(self.lamp.get_qpos()[0, 0])

    def cap_top(self) -> np.ndarray:
        """World position of the button cap's top centre at rest."""
        local = [self.BUTTON_AT, 0.0, 2 * self.BASE_HALF[2] + cap_rest_top_z()]
        return np.asarray((self.lamp.pose.sp * sapien.Pose(local)).p)

    def yaw(self) -> float:
        R = self.lamp.pose.sp.to_transformation_matrix()
        return float(np.arctan2(R[1, 0], R[0, 0]))

    def evaluate(self):
        if not self.lit and self.depression() > self.PRESSED_FRACTION * BUTTON_TRAVEL:
            self.lit = True
            set_color(self.bulb, self.BULB_ON, emission=self.BULB_ON)
        return super().evaluate()

    def _success(self) -> bool:
        return self.lit

    def debug_state(self) -> str:
        return f"depression={self.depression():.4f} lit={self.lit}"


def phase_checks(env: Any) -> list:
    return [lambda env: tcp_near(env, hover_pose(env.unwrapped)),
            lambda env: env.unwrapped.lit]


TASK = register_task(MSTask(
    sim_task="LampOn-v1",
    env_id="LampOn-v1",
    instruction="turn on the lamp",
    variations=(
        "switch the lamp on",
        "press the button on the lamp's base to turn it on",
        "light the lamp",
    ),
    expert=expert,
    phases=("approach", "press"),
    phase_objects=("lamp button", "lamp button"),
    phase_checks=phase_checks,
))

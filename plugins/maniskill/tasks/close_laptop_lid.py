"""CloseLaptopLid: push an open laptop's screen down until the laptop is closed.

**Task Description**
A laptop (a flat base with a screen on a horizontal hinge along the base's back edge)
stands open on the table. The Panda closes its gripper, brings the fingertips over the
screen's back and presses straight down: the screen turns about the hinge under the
fingertips until it lies shut on the base (RLBench's ``close_laptop_lid``; flip-close is
the paper's own example for this task).

Deviations from RLBench: the screen starts 40-55 degrees open (RLBench's laptop is open
about 100 degrees, which could only be closed by reaching behind the screen and pulling
it toward the robot); the hinge holds its angle (the screen's weight is compensated,
see ``hold_lid``); the laptop is a compact 14 x 14 cm one, off the table's centre line,
so the open screen is clear of the robot's start pose.

**Randomizations**
- the laptop's xy: x uniform in [-0.06, 0.02], |y| in [0.16, 0.21] on a random side
- the screen's start angle: uniform in [40, 55] degrees

**Success Conditions**
- the screen's joint angle is below 0.12 rad (about 7 degrees)

**Atomic-Action Sequence**
approach (screen, the closed fingertips over it) -> flip-close (screen, pressed down shut)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.close_laptop_lid import expert
from ..experts.parts_surface import FINGERTIP, press_point
from .base import MSTask, register_task
from .parts_surface import LidSpec, build_hinged_lid, hold_lid, lid_angle, set_lid_angle, tcp_near
from .scene import LexiTableEnv


@register_env("CloseLaptopLid-v1", max_episode_steps=200)
class CloseLaptopLidEnv(LexiTableEnv):
    SPEC = LidSpec(body=(0.07, 0.07, 0.01), hollow=False, lid_half=(0.07, 0.07, 0.005), friction=0.0,
                   damping=0.3, body_color="gray", lid_color="black")
    X = (-0.06, 0.02)
    Y = (0.16, 0.21)
    START_DEG = (40.0, 55.0)
    CLOSED = 0.12
    PRESS_INSET = 0.06
    APPROACH_CLEARANCE = 0.05

    def _load_objects(self, options):
        self.laptop = build_hinged_lid(self.scene, "laptop", self.SPEC)

    def _init_objects(self, rng):
        side = 1.0 if rng.randint(2) else -1.0
        self.laptop.set_pose(sapien.Pose([rng.uniform(*self.X), side * rng.uniform(*self.Y), 0.0]))
        set_lid_angle(self.laptop, float(np.deg2rad(rng.uniform(*self.START_DEG))))

    def _before_simulation_step(self):
        hold_lid(self.laptop)

    def lid_angle(self) -> float:
        return lid_angle(self.laptop)

    def _success(self):
        return self.lid_angle() < self.CLOSED


def _phase_checks(env):
    def approached(e):
        p = press_point(env.laptop, env.SPEC, env.PRESS_INSET)
        return tcp_near(env, p + [0, 0, env.APPROACH_CLEARANCE + FINGERTIP])

    return [approached, lambda e: env._success()]


TASK = register_task(MSTask(
    sim_task="CloseLaptopLid-v1",
    env_id="CloseLaptopLid-v1",
    instruction="close laptop lid",
    variations=(
        "close the laptop",
        "push the laptop's screen down until it is shut",
        "fold the laptop screen closed",
    ),
    expert=expert,
    phases=("approach", "flip-close"),
    phase_objects=("screen", "screen"),
    phase_checks=_phase_checks,
))

"""CloseBox: push a box's open lid down until the box is closed.

**Task Description**
A wooden box stands on the table with its lid, hinged along the box's back top edge,
standing partly open. The Panda closes its gripper, brings the fingertips over the lid
and presses straight down: the lid turns about its horizontal hinge under the fingertips
(which slide along its outer face toward the hinge) until it lies shut on the box
(RLBench's ``close_box``).

Deviation from RLBench: the lid starts 35-50 degrees open (RLBench's stands about upright);
the hinge is a friction hinge (the lid's weight is compensated, see ``hold_lid``), so the
lid stays where it is put. A lid past about 60 degrees could only be closed from
behind it (pushing its inner face toward the robot), which puts the hand beyond the
Panda's comfortable reach and pointing back at its own base.

**Randomizations**
- the box (14 x 12 x 7 cm, a 17 cm lid with a front flap): x uniform in [-0.06, 0.02],
  |y| in [0.15, 0.2] on a random side (yaw fixed: hinge at the back); off the centre line
  so that the open lid is clear of the robot's start pose
- the lid's start angle: uniform in [35, 50] degrees

**Success Conditions**
- the lid's joint angle is below 0.12 rad (about 7 degrees)

**Atomic-Action Sequence**
approach (lid, the closed fingertips over it) -> flip-close (lid, pressed down shut)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.close_box import expert
from ..experts.parts_surface import FINGERTIP, press_point
from .base import MSTask, register_task
from .parts_surface import LidSpec, build_hinged_lid, hold_lid, lid_angle, set_lid_angle, tcp_near
from .scene import LexiTableEnv


@register_env("CloseBox-v1", max_episode_steps=200)
class CloseBoxEnv(LexiTableEnv):
    SPEC = LidSpec(body=(0.07, 0.06, 0.035), hollow=True, lid_half=(0.085, 0.06, 0.005),
                   grip=(0.0, 0.0225, 0.0225, 0.004, -0.0175), friction=0.0, damping=0.3)
    BOX_X = (-0.06, 0.02)
    #: |y| of the box's centre (its side is random): the open lid stays clear of the
    #: fingers of the robot's start pose, which hang over the table's centre line
    BOX_Y = (0.15, 0.2)
    START_DEG = (35.0, 50.0)
    CLOSED = 0.12
    #: where the expert presses: this far in front of the hinge
    PRESS_INSET = 0.07
    APPROACH_CLEARANCE = 0.05

    def _load_objects(self, options):
        self.box = build_hinged_lid(self.scene, "box", self.SPEC)

    def _init_objects(self, rng):
        side = 1.0 if rng.randint(2) else -1.0
        self.box.set_pose(sapien.Pose([rng.uniform(*self.BOX_X), side * rng.uniform(*self.BOX_Y), 0.0]))
        self.start_angle = float(np.deg2rad(rng.uniform(*self.START_DEG)))
        set_lid_angle(self.box, self.start_angle)

    def _before_simulation_step(self):
        hold_lid(self.box)

    def lid_angle(self) -> float:
        return lid_angle(self.box)

    def _success(self):
        return self.lid_angle() < self.CLOSED


def _phase_checks(env):
    def approached(e):
        p = press_point(env.box, env.SPEC, env.PRESS_INSET)
        return tcp_near(env, p + [0, 0, env.APPROACH_CLEARANCE + FINGERTIP])

    return [approached, lambda e: env._success()]


TASK = register_task(MSTask(
    sim_task="CloseBox-v1",
    env_id="CloseBox-v1",
    instruction="close box",
    variations=(
        "close the lid of the box",
        "push the box's lid down until it is shut",
        "shut the wooden box",
    ),
    expert=expert,
    phases=("approach", "flip-close"),
    phase_objects=("lid", "lid"),
    phase_checks=_phase_checks,
))

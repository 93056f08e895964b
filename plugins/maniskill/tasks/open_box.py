"""OpenBox: grasp a closed box's front flap and swing the lid open about its hinge.

**Task Description**
A wooden box stands closed on the table; its lid is hinged along the box's back top edge
and has a small flap (a 4.5 cm wide tab) hanging down from the middle of its front edge.
The Panda brings its hand, horizontal and pointing away from itself, in front of the
flap, closes its fingers on the flap's sides and turns the hand about the hinge line, so the lid swings up and back until it stands
past upright (RLBench's ``open_box``).

**Randomizations**
- the box's xy: x uniform in [-0.06, 0.02], y in [-0.1, 0.1] (yaw fixed: hinge at the back)

**Success Conditions**
- the lid's joint angle exceeds 1.4 rad (80 degrees)

**Atomic-Action Sequence**
approach (lid, in front of the flap) -> grasp (lid, by the flap) -> flip-open (lid, swung
up about the hinge)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.open_box import expert
from ..experts.parts_surface import front_grip_pose
from .base import MSTask, register_task
from .parts_surface import LidSpec, build_hinged_lid, grasping, hold_lid, lid_angle, set_lid_angle, tcp_near
from .scene import LexiTableEnv, link


@register_env("OpenBox-v1", max_episode_steps=200)
class OpenBoxEnv(LexiTableEnv):
    SPEC = LidSpec(body=(0.07, 0.06, 0.035), hollow=True, lid_half=(0.085, 0.06, 0.005),
                   grip=(0.0, 0.0225, 0.0225, 0.004, -0.0175), friction=0.0, damping=0.3)
    X = (-0.06, 0.02)
    Y = (-0.1, 0.1)
    OPEN = 1.4
    #: the angle the expert swings the lid to
    TARGET = float(np.deg2rad(95))

    def _load_objects(self, options):
        self.box = build_hinged_lid(self.scene, "box", self.SPEC)
        self.lid = link(self.box, "lid")

    def _init_objects(self, rng):
        self.box.set_pose(sapien.Pose([rng.uniform(*self.X), rng.uniform(*self.Y), 0.0]))
        set_lid_angle(self.box, 0.0)

    def _before_simulation_step(self):
        hold_lid(self.box)

    def lid_angle(self) -> float:
        return lid_angle(self.box)

    def _success(self):
        return self.lid_angle() > self.OPEN


def lid_phase_checks(env, art, pre=0.05):
    """approach / grasp / flip-open predicates of a front-grip lid task."""
    from ..experts.common import back_off

    def approached(e):
        return tcp_near(env, back_off(front_grip_pose(env, art, env.SPEC), pre).p)

    return [approached, lambda e: grasping(env, env.lid), lambda e: env._success()]


TASK = register_task(MSTask(
    sim_task="OpenBox-v1",
    env_id="OpenBox-v1",
    instruction="open box",
    variations=(
        "open the lid of the box",
        "lift the box's lid open by its front flap",
        "swing the wooden box's lid open",
    ),
    expert=expert,
    phases=("approach", "grasp", "flip-open"),
    phase_objects=("lid", "lid", "lid"),
    phase_checks=lambda env: lid_phase_checks(env, env.box),
))

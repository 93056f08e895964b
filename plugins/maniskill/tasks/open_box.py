"""OpenBox: lift a closed box's lid open by the tab on its edge.

**Task Description**
A box stands closed on the table, its lid on a horizontal hinge along one top
edge and a silver tab standing up on the lid's opposite edge. The Panda grasps the tab
from above and swings the lid up and over about its hinge (RLBench's ``open_box``;
flip-open: a lid rotated about a horizontal hinge from closed to open).

Deviations from RLBench: the box lies sideways, its hinge along the robot's reach
direction (the lid opens to the box's left or right), where RLBench's hinge is on the far
side. Lifting a lid hinged on the far side turns the hand to point back at the robot's
base, past the Panda's wrist range (the surface family's front-grip prototype,
``lid_flip_open``, reached 5/6); with the hinge toward the robot the wrist's joint 6 was at
3.5 of its 3.75 rad limit by 50 degrees (measured) and the planner fell back to RRT; about a hinge along the reach direction the
downward-pointing hand rolls sideways, which the screw planner follows along the arc in
two keyframes. The tab stands up on the lid's free edge (a top-down grasp, fingers
closing along the hinge); the hinge holds its angle (the lid's weight is compensated,
see ``hold_lid``); the lid is opened to 75 degrees, not RLBench's fully open.

**Randomizations**
- the box's bottom centre: x uniform in [0.0, 0.08], y uniform in [-0.06, 0.06]; its
  yaw +-90 degrees (random sign: which side the lid opens to) plus uniform [-0.2, 0.2] rad
- the box's colour (the lid a shade darker): one of wood, orange, olive, teal

**Success Conditions**
- the lid's joint angle is at least ``OPEN`` (1.05 rad, 60 degrees)

**Atomic-Action Sequence**
approach (tab, from above) -> grasp (tab) -> flip-open (lid, turned halfway up about its
hinge) -> flip-open (lid, the rest of the way to 75 degrees)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.common import back_off
from ..experts.open_box import expert
from ..experts.parts_hinges import PRE_GRASP, tab_grasp_pose
from .base import MSTask, register_task
from .parts_hinges import TabSpec, build_tab_lid, recolor
from .parts_mechanisms import set_color
from .parts_surface import LidSpec, grasping, hold_lid, lid_angle, set_lid_angle, tcp_near
from .scene import LexiTableEnv, yaw_quat

#: box colour -> lid colour (rgb)
BOX_COLORS = {"wood": (0.62, 0.45, 0.28), "orange": (0.9, 0.45, 0.1), "olive": (0.5, 0.5, 0.0),
              "teal": (0.0, 0.5, 0.5)}


@register_env("OpenBox-v1", max_episode_steps=200)
class OpenBoxEnv(LexiTableEnv):
    SPEC = LidSpec(body=(0.06, 0.06, 0.025), hollow=True, lid_half=(0.065, 0.06, 0.005), friction=0.0, damping=0.3)
    #: a narrow upright tab, grasped on its side faces (fingers closing along the hinge)
    TAB = TabSpec(half_width=0.01, half_height=0.0175, half_thickness=0.008)
    X = (0.0, 0.08)
    Y = (-0.06, 0.06)
    YAW = (-0.2, 0.2)
    #: the box's yaw about which YAW is drawn (of a random sign): +-pi/2 puts the hinge
    #: along the robot's reach direction, on the box's left or right side
    YAW_CENTER = float(np.pi / 2)
    OPEN = 1.05
    #: where the expert turns the lid to
    TARGET = 1.3
    #: how far below the tab's top the TCP grasps it
    GRASP_DEPTH = 0.015
    #: the hand starts pitched back this much (see ``tab_grasp_pose``); 0: the sideways
    #: hinge needs no pre-tilt
    PRETILT = 0.0
    STEPS = 2

    def _load_objects(self, options):
        self.box = build_tab_lid(self.scene, "box", self.SPEC, self.TAB)

    def _init_objects(self, rng):
        self.color = str(rng.choice(sorted(BOX_COLORS)))
        rgb = np.asarray(BOX_COLORS[self.color])
        set_color(self.box.links_map["body"], rgb)
        recolor(self.box.links_map["lid"], 0.75 * rgb, keep_last=1)  # the tab stays silver
        yaw = (1.0 if rng.randint(2) else -1.0) * self.YAW_CENTER + rng.uniform(*self.YAW)
        self.box.set_pose(sapien.Pose([rng.uniform(*self.X), rng.uniform(*self.Y), 0.0], yaw_quat(yaw)))
        set_lid_angle(self.box, 0.0)

    def _before_simulation_step(self):
        hold_lid(self.box)

    def lid_angle(self) -> float:
        return lid_angle(self.box)

    def instruction_fields(self):
        return {"color": self.color}

    def _success(self):
        return self.lid_angle() >= self.OPEN


def grasp_pose(env):
    return tab_grasp_pose(env, env.box, env.SPEC, env.TAB.top(env.SPEC), env.GRASP_DEPTH, env.PRETILT,
                          turn=env.TARGET - env.lid_angle())


def phase_checks(env):
    env = env.unwrapped
    return [
        lambda e: tcp_near(env, back_off(grasp_pose(env), PRE_GRASP).p),
        lambda e: grasping(env, env.box.links_map["lid"]),
        # the first of the two flip-open keyframes turns the lid halfway to the target
        lambda e: env.lid_angle() >= 0.4 * env.TARGET,
        lambda e: env._success(),
    ]


TASK = register_task(MSTask(
    sim_task="OpenBox-v1",
    env_id="OpenBox-v1",
    instruction="open box",
    variations=(
        "open the {color} box",
        "lift the lid of the {color} box open",
        "flip the box's lid open by its tab",
    ),
    expert=expert,
    phases=("approach", "grasp", "flip-open", "flip-open"),
    phase_objects=("tab", "tab", "lid", "lid"),
    phase_checks=phase_checks,
))

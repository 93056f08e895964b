"""OpenLaptopLid: lift a closed laptop's screen open by the tab on its edge.

**Task Description**
A closed laptop (a flat grey base with a black screen on a horizontal hinge along one
edge, a silver tab standing up on the screen's free edge) lies on the table. The Panda
grasps the tab from above and swings the screen up about the hinge (RLBench's
``open_laptop_lid``, the counterpart of ``close_laptop_lid``; flip-open).

Deviations from RLBench: as in ``open_box``, the hinge runs along the robot's reach
direction (the laptop lies sideways, the screen opening to its left or right), which
keeps the Panda's wrist inside its range over the arc; the screen has an upright tab
for a top-down grasp; the hinge holds its angle (``hold_lid``); the screen is opened to
about 75 degrees rather than RLBench's 100.

**Randomizations**
- the laptop's centre: x uniform in [0.0, 0.08], y uniform in [-0.06, 0.06]; its yaw
  +-90 degrees (random sign: which side it opens to) plus uniform [-0.2, 0.2] rad

**Success Conditions**
- the screen's joint angle is at least ``OPEN`` (1.05 rad, 60 degrees)

**Atomic-Action Sequence**
approach (tab, from above) -> grasp (tab) -> flip-open (screen, turned up about its hinge)
-> flip-open (screen, the rest of the way)
"""

from __future__ import annotations

import sapien
from mani_skill.utils.registration import register_env

from ..experts.open_box import expert
from .base import MSTask, register_task
from .open_box import OpenBoxEnv, phase_checks
from .parts_hinges import TabSpec
from .parts_surface import LidSpec, set_lid_angle
from .scene import yaw_quat


@register_env("OpenLaptopLid-v1", max_episode_steps=200)
class OpenLaptopLidEnv(OpenBoxEnv):
    SPEC = LidSpec(body=(0.065, 0.07, 0.01), hollow=False, lid_half=(0.065, 0.07, 0.005), friction=0.0,
                   damping=0.3, body_color="gray", lid_color="black")
    TAB = TabSpec(half_width=0.01, half_height=0.0175, half_thickness=0.008)

    def _init_objects(self, rng):
        self.color = "black"
        yaw = (1.0 if rng.randint(2) else -1.0) * self.YAW_CENTER + rng.uniform(*self.YAW)
        self.box.set_pose(sapien.Pose([rng.uniform(*self.X), rng.uniform(*self.Y), 0.0], yaw_quat(yaw)))
        set_lid_angle(self.box, 0.0)

    def instruction_fields(self):
        return {}


TASK = register_task(MSTask(
    sim_task="OpenLaptopLid-v1",
    env_id="OpenLaptopLid-v1",
    instruction="open laptop lid",
    variations=(
        "open the laptop",
        "lift the laptop's screen open by its tab",
        "flip the laptop screen up",
    ),
    expert=expert,
    phases=("approach", "grasp", "flip-open", "flip-open"),
    phase_objects=("tab", "tab", "screen", "screen"),
    phase_checks=phase_checks,
))

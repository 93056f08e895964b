"""OpenDrawer: open the named drawer of a three-drawer cabinet by its handle.

**Task Description**
A wooden cabinet with three stacked drawers (bottom, middle, top) stands on the table
facing the robot. Each drawer is a prismatic link with a vertical bar handle on its front
panel. The instruction names one drawer; the Panda grasps that drawer's handle from the
front and pulls it out, as in RLBench's ``open_drawer``.

**Randomizations**
- which drawer is named: uniform over bottom / middle / top (RLBench's 3 variations)
- the cabinet's front plane at world x uniform in [0.10, 0.13] (clear of the arm's start pose), lateral offset y uniform
  in [-0.08, 0.08], yaw uniform in [-0.2, 0.2] rad

**Success Conditions**
- the named drawer is pulled out by at least ``OPEN_DISTANCE`` (0.1 m of its 0.18 m travel)

**Atomic-Action Sequence**
approach (drawer handle) -> grasp (drawer handle) -> pull (drawer)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from mani_skill.utils.registration import register_env

from ..experts.open_drawer import expert, pre_grasp_pose
from .base import MSTask, register_task
from .parts_containers import DRAWER_NAMES, DrawerCabinetEnv, tcp_near


@register_env("OpenDrawer-v1", max_episode_steps=200)
class OpenDrawerEnv(DrawerCabinetEnv):
    """Open the named drawer."""

    OPEN_DISTANCE = 0.1

    def _init_objects(self, rng: np.random.RandomState) -> None:
        self.target = int(rng.randint(len(DRAWER_NAMES)))
        self._place_cabinet(rng)

    def _success(self) -> bool:
        return self.drawer_q() >= self.OPEN_DISTANCE


def phase_checks(env: Any) -> list:
    return [
        lambda env: tcp_near(env.unwrapped, pre_grasp_pose(env.unwrapped)),
        lambda env: bool(env.unwrapped.agent.is_grasping(env.unwrapped.drawer_links[env.unwrapped.target])[0]),
        lambda env: env.unwrapped.drawer_q() >= 0.8 * env.unwrapped.OPEN_DISTANCE,
    ]


TASK = register_task(MSTask(
    sim_task="OpenDrawer-v1",
    env_id="OpenDrawer-v1",
    instruction="open the {drawer} drawer",
    variations=(
        "pull the {drawer} drawer open",
        "grip the handle of the {drawer} drawer and slide it out",
        "open the cabinet's {drawer} drawer",
    ),
    expert=expert,
    phases=("approach", "grasp", "pull"),
    phase_objects=("drawer handle", "drawer handle", "drawer"),
    phase_checks=phase_checks,
))

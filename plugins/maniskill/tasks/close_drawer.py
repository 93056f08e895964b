"""CloseDrawer: push the open drawer of a three-drawer cabinet shut.

**Task Description**
The three-drawer cabinet of ``open_drawer`` (bottom, middle, top drawers with vertical
bar handles) stands facing the robot with one drawer pulled out. The Panda closes its
gripper above the front of that drawer's handle, goes down in front of the bar and pushes
the drawer back in, as in RLBench's
``close_drawer`` (policy-unseen; its atomic actions occur in seen tasks).

**Randomizations**
- which drawer is open (and named): uniform over bottom / middle / top
- how far it is open: uniform in [0.12, 0.17] m (of its 0.18 m travel)
- the cabinet's front plane at world x uniform in [0.10, 0.13], lateral offset y uniform
  in [-0.08, 0.08], yaw uniform in [-0.2, 0.2] rad

**Success Conditions**
- the named drawer is within ``CLOSED_DISTANCE`` (0.02 m) of fully closed

**Atomic-Action Sequence**
approach (hover in front of the drawer's handle; the gripper closes) -> approach (down in
front of the handle bar) -> push (drawer, shut: the closed fingers push the bar)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from mani_skill.utils.registration import register_env

from ..experts.close_drawer import expert, hover_pose, pre_push_pose
from .base import MSTask, register_task
from .parts_containers import DRAWER_NAMES, DrawerCabinetEnv, set_joint, tcp_near


@register_env("CloseDrawer-v1", max_episode_steps=200)
class CloseDrawerEnv(DrawerCabinetEnv):
    """Close the open drawer."""

    OPEN_RANGE = (0.12, 0.17)
    CLOSED_DISTANCE = 0.02

    def _init_objects(self, rng: np.random.RandomState) -> None:
        self.target = int(rng.randint(len(DRAWER_NAMES)))
        self._place_cabinet(rng)
        self.start_q = float(rng.uniform(*self.OPEN_RANGE))
        set_joint(self.cabinet, self.drawer_joints[self.target], self.start_q)

    def _success(self) -> bool:
        return self.drawer_q() <= self.CLOSED_DISTANCE


def phase_checks(env: Any) -> list:
    return [
        lambda env: tcp_near(env.unwrapped, hover_pose(env.unwrapped)),
        lambda env: tcp_near(env.unwrapped, pre_push_pose(env.unwrapped)),
        lambda env: env.unwrapped.drawer_q() <= 1.5 * env.unwrapped.CLOSED_DISTANCE,
    ]


TASK = register_task(MSTask(
    sim_task="CloseDrawer-v1",
    env_id="CloseDrawer-v1",
    instruction="close the {drawer} drawer",
    variations=(
        "push the {drawer} drawer shut",
        "slide the open {drawer} drawer back into the cabinet",
        "shut the cabinet's {drawer} drawer",
    ),
    expert=expert,
    phases=("approach", "approach", "push"),
    phase_objects=("drawer handle", "drawer handle", "drawer"),
    phase_checks=phase_checks,
))

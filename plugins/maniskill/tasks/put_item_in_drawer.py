"""PutItemInDrawer: open the named drawer, then put the block from the cabinet's top in it.

**Task Description**
The three-drawer cabinet of ``open_drawer`` (bottom, middle, top drawers with vertical
bar handles) stands facing the robot with a small block on its top, near the front edge.
The instruction names one drawer; the Panda grasps that drawer's handle, pulls it out and
lets go, then picks the block from the cabinet's top and places it in the opened drawer,
as in RLBench's ``put_item_in_drawer``.

**Randomizations**
- which drawer is named: uniform over bottom / middle / top (RLBench's 3 variations)
- the cabinet's front plane at world x uniform in [0.09, 0.11] (``open_drawer``: [0.10,
  0.13]; nearer, so the block on its top is within top-down reach), lateral offset y
  uniform in [-0.08, 0.08], yaw uniform in [-0.2, 0.2] rad
- the block on the cabinet's top: 0.03-0.04 m in from the front edge and lateral offset
  uniform in [-0.06, 0.06] m (cabinet frame); square with the cabinet

**Success Conditions**
- the block lies inside the named drawer (its centre within the drawer's inner floor
  area, below the drawer sides' top) and the gripper does not hold it

**Atomic-Action Sequence**
approach (drawer handle) -> grasp (drawer handle) -> pull (drawer; released at its end)
-> approach (block) -> grasp (block) -> lift (block) -> transfer (block, over the drawer)
-> place (block, in the drawer)
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.put_item_in_drawer import BLOCK_TARGET_X, LIFT, block_pre_grasp, expert
from ..experts.open_drawer import pre_grasp_pose
from .base import MSTask, register_task
from .parts_containers import DRAWER_CABINET, DRAWER_NAMES, DrawerCabinetEnv, in_frame, set_friction, tcp_near
from .scene import box, build_actor, set_pose, yaw_quat


@register_env("PutItemInDrawer-v1", max_episode_steps=400)
class PutItemInDrawerEnv(DrawerCabinetEnv):
    """Open the named drawer and put the block in it."""

    BLOCK_HALF = 0.0175
    #: The block's centre on the cabinet's top (cabinet frame: x in from the front plane).
    BLOCK_X = (0.03, 0.04)
    BLOCK_Y = (-0.06, 0.06)
    #: The cabinet stands a little nearer than in open_drawer (front plane at x in
    #: [0.09, 0.11]): a top-down grasp above the cabinet's top (z ~ 0.26-0.31) is reachable
    #: only up to world x ~ 0.16.
    FRONT_X = (0.09, 0.11)
    #: The drawer cabinet of open_drawer with stiffer drawer slides (joint friction 0.3
    #: instead of 0.05): the hand lets go of the handle and moves off to the block, and
    #: with light slides that motion could push the opened drawer back in.
    CABINET = dataclasses.replace(DRAWER_CABINET, joint_friction=0.3)
    BLOCK_FRICTION = 1.5
    #: The drawer counts as opened (pull phase) when out by this much (m).
    OPEN_DISTANCE = 0.1

    def _load_objects(self, options: dict) -> None:
        super()._load_objects(options)
        h = self.BLOCK_HALF
        self.block = build_actor(self.scene, "block", [box((h, h, h), color="red")])
        set_friction(self.block, self.BLOCK_FRICTION)

    def _init_objects(self, rng: np.random.RandomState) -> None:
        self.target = int(rng.randint(len(DRAWER_NAMES)))
        self._place_cabinet(rng)
        cab = self.cabinet_pose()
        local = [float(rng.uniform(*self.BLOCK_X)), float(rng.uniform(*self.BLOCK_Y)),
                 self.CABINET.height + self.BLOCK_HALF + 0.002]
        p = np.asarray((cab * sapien.Pose(local)).p)
        set_pose(self.block, p, cab.q)
        self.block_start_z = float(p[2])

    # ---- state -----------------------------------------------------------------
    def block_in_drawer(self, i: int | None = None) -> np.ndarray:
        """The block's centre in drawer ``i``'s frame (default: the named drawer)."""
        i = self.target if i is None else i
        return in_frame(self.drawer_links[i].pose.sp, self.block.pose.sp.p)

    def block_inside(self) -> bool:
        c, half = self.CABINET.drawer_inner(self.target)
        b = self.block_in_drawer()
        z0, z1 = self.CABINET.drawer_compartments()[self.target]
        return bool(abs(b[0] - c[0]) <= half[0] and abs(b[1]) <= half[1]
                    and c[2] < b[2] < (z1 - z0) - 0.01)

    def holding(self) -> bool:
        return bool(self.agent.is_grasping(self.block)[0])

    def _success(self) -> bool:
        return self.block_inside() and not self.holding()


def _over_target(env) -> bool:
    """The held block is above the opened part of the drawer, within 3 cm laterally."""
    b = env.block_in_drawer()
    return bool(env.holding() and abs(b[0] - BLOCK_TARGET_X) <= 0.03 and abs(b[1]) <= 0.03 and b[2] > 0.0)


def phase_checks(env: Any) -> list:
    return [
        lambda env: tcp_near(env.unwrapped, pre_grasp_pose(env.unwrapped)),
        lambda env: bool(env.unwrapped.agent.is_grasping(env.unwrapped.drawer_links[env.unwrapped.target])[0]),
        lambda env: env.unwrapped.drawer_q() >= 0.8 * env.unwrapped.OPEN_DISTANCE,
        lambda env: tcp_near(env.unwrapped, block_pre_grasp(env.unwrapped)),
        lambda env: env.unwrapped.holding(),
        lambda env: env.unwrapped.holding() and float(env.unwrapped.block.pose.sp.p[2])
        >= env.unwrapped.block_start_z + 0.5 * LIFT,
        lambda env: _over_target(env.unwrapped),
        lambda env: env.unwrapped._success(),
    ]


TASK = register_task(MSTask(
    sim_task="PutItemInDrawer-v1",
    env_id="PutItemInDrawer-v1",
    instruction="put the item in the {drawer} drawer",
    variations=(
        "open the {drawer} drawer and put the block inside it",
        "place the block from the top of the cabinet into the {drawer} drawer",
        "store the item in the cabinet's {drawer} drawer",
    ),
    expert=expert,
    phases=("approach", "grasp", "pull", "approach", "grasp", "lift", "transfer", "place"),
    phase_objects=("drawer handle", "drawer handle", "drawer", "block", "block", "block", "block", "drawer"),
    phase_checks=phase_checks,
))

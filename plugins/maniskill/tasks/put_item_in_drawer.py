"""PutItemInDrawer: open the named drawer of the cabinet and put the item inside it.

**Task Description**
The three-drawer cabinet of ``open_drawer`` (bottom, middle, top drawers with vertical bar
handles) stands on the table facing the robot; a red 3.5 cm block (the item) stands on a
grey 18 cm stand beside the cabinet, on the side of the robot's centre line (tall enough
that the front camera, on the far side of the table, sees the item over the cabinet's
top). The instruction
names one drawer; the Panda pulls that drawer out by its handle, lets go of the handle,
picks the item from the stand top-down, carries it over the open drawer and puts it down
inside, as in RLBench's ``put_item_in_drawer``.

**Randomizations**
- which drawer is named: uniform over bottom / middle / top (RLBench's 3 variations)
- the cabinet's front plane at world x uniform in [0.10, 0.13], lateral offset y uniform
  in [-0.08, 0.08], yaw uniform in [-0.2, 0.2] rad (open_drawer's placement)
- the stand (and the item on it), in the cabinet's frame: x (depth) uniform in
  [-0.13, -0.09] (in front of the cabinet, level with the opened drawer), lateral offset
  uniform in [0.26, 0.29] m from the cabinet's centre on the side facing the robot's
  centre line (opposite to the cabinet's offset); the item's yaw on the stand uniform in
  +-0.3 rad about the cabinet's

**Success Conditions**
- the item is released (not grasped) and its centre lies inside the named drawer's inner
  volume (between its side walls, front and back panels, above its floor and below the
  top of its walls)

**Atomic-Action Sequence**
approach (drawer handle) -> grasp (drawer handle) -> pull (drawer; the hand opens at the
end) -> approach (item: the open hand backs off the handle) -> approach (item: hover
above it, top-down) -> grasp (item) -> lift (item) -> transfer (item, over the drawer) ->
place (drawer)

Deviations from RLBench: the item stands on a stand beside the cabinet rather than on its
top (a top-down grasp above the 24 cm cabinet is reachable only with the cabinet nearer the
robot, where the handle grasp is not; see docs/tasks/containers.md); the item is a block;
the cabinet and handles are open_drawer's (lower, vertical bars).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.parts_containers import handle_grasp
from ..experts.put_item_in_drawer import BACK_OFF, PRE_GRASP, drawer_target, expert, item_grasp_center
from .base import MSTask, register_task
from .parts_containers import DRAWER_NAMES, DrawerCabinetEnv, in_frame
from .parts_transport import block_shapes, carried_over, held, lifted, p_of, set_friction, tcp_p
from .scene import box, build_actor, set_pose, yaw_quat


@register_env("PutItemInDrawer-v1", max_episode_steps=400)
class PutItemInDrawerEnv(DrawerCabinetEnv):
    """Open the named drawer and put the item in it."""

    ITEM_HALF = 0.0175
    STAND_HALF = (0.04, 0.04)
    STAND_HEIGHT = 0.18
    #: The stand's centre in the cabinet's frame: depth x, lateral distance from the centre.
    STAND_X = (-0.13, -0.09)
    STAND_LATERAL = (0.26, 0.29)
    ITEM_YAW = 0.3

    def _load_objects(self, options: dict) -> None:
        super()._load_objects(options)
        hx, hy = self.STAND_HALF
        h = self.STAND_HEIGHT
        self.stand = build_actor(self.scene, "stand", [box((hx, hy, h / 2), (0, 0, h / 2), "gray")],
                                 body_type="static")
        self.item = set_friction(build_actor(self.scene, "item", block_shapes(self.ITEM_HALF, "red")))

    def _init_objects(self, rng: np.random.RandomState) -> None:
        self.target = int(rng.randint(len(DRAWER_NAMES)))
        self._place_cabinet(rng)
        cab = self.cabinet_pose()
        y_cab = float(cab.p[1])
        side = -1.0 if y_cab >= 0 else 1.0
        sx = float(rng.uniform(*self.STAND_X))
        sy = side * float(rng.uniform(*self.STAND_LATERAL))
        yaw = float(np.arctan2(cab.to_transformation_matrix()[1, 0], cab.to_transformation_matrix()[0, 0]))
        p = np.asarray((cab * sapien.Pose([sx, sy, 0.0])).p, dtype=np.float64)
        set_pose(self.stand, [p[0], p[1], 0.0], yaw_quat(yaw))
        item_yaw = yaw + float(rng.uniform(-self.ITEM_YAW, self.ITEM_YAW))
        set_pose(self.item, [p[0], p[1], self.STAND_HEIGHT + 1e-4], yaw_quat(item_yaw))

    def drawer_wall_top(self, i: int | None = None) -> float:
        """World height of the top of drawer ``i``'s walls (default: the named drawer)."""
        i = self.target if i is None else i
        z0, z1 = self.CABINET.drawer_compartments()[i]
        return float(self.cabinet_pose().p[2] + z1 - 0.02 - 0.005)

    def in_drawer(self, i: int | None = None) -> bool:
        """The item's centre lies inside drawer ``i``'s inner volume."""
        i = self.target if i is None else i
        floor, half = self.CABINET.drawer_inner(i)
        centre = p_of(self.item) + np.array([0.0, 0.0, self.ITEM_HALF])
        local = in_frame(self.drawer_links[i].pose.sp, centre)
        z0, z1 = self.CABINET.drawer_compartments()[i]
        return bool(abs(local[0] - floor[0]) < half[0] and abs(local[1]) < half[1]
                    and floor[2] < local[2] < (z1 - z0) - 0.02)

    def _success(self) -> bool:
        return self.in_drawer() and not held(self, self.item)


def _near(env: Any, p: np.ndarray, tol: float = 0.03) -> bool:
    return float(np.linalg.norm(tcp_p(env) - np.asarray(p))) <= tol


def _on_handle_axis(env: Any) -> bool:
    """The open hand is on the named handle's approach axis, 3-12 cm in front of the bar
    (the pre-grasp, or one of its reachable variants), holding nothing."""
    e = env.unwrapped
    g = handle_grasp(e, e.drawer_links[e.target].pose.sp, e.CABINET.drawer_handle(e.target))
    local = in_frame(g, tcp_p(e))  # TCP in the grasp frame: z along the approach
    return bool(np.hypot(local[0], local[1]) < 0.02 and -0.12 < local[2] < -0.03
                and not held(e, e.drawer_links[e.target]))


def _backed_off(env: Any) -> bool:
    """The open hand is clear of the handle: ``BACK_OFF`` (+-3 cm) back along its approach
    axis from the bar, holding nothing."""
    e = env.unwrapped
    g = handle_grasp(e, e.drawer_links[e.target].pose.sp, e.CABINET.drawer_handle(e.target))
    local = in_frame(g, tcp_p(e))
    return bool(np.hypot(local[0], local[1]) < 0.03 and abs(local[2] + BACK_OFF) < 0.03
                and not held(e, e.drawer_links[e.target]))


def phase_checks(env: Any) -> list:
    """One predicate per phase (see the module doc's atomic-action sequence)."""
    stand_top = env.unwrapped.STAND_HEIGHT
    return [
        _on_handle_axis,
        lambda env: bool(env.unwrapped.agent.is_grasping(env.unwrapped.drawer_links[env.unwrapped.target])[0]),
        lambda env: env.unwrapped.drawer_q() >= 0.12,
        _backed_off,
        lambda env: _near(env.unwrapped, item_grasp_center(env.unwrapped) + [0.0, 0.0, PRE_GRASP])
        and not held(env.unwrapped, env.unwrapped.item),
        lambda env: held(env.unwrapped, env.unwrapped.item),
        lambda env: lifted(env.unwrapped, env.unwrapped.item, stand_top, 0.03),
        lambda env: carried_over(env.unwrapped, env.unwrapped.item, drawer_target, 0.03, 0.02),
        lambda env: env.unwrapped._success(),
    ]


TASK = register_task(MSTask(
    sim_task="PutItemInDrawer-v1",
    env_id="PutItemInDrawer-v1",
    instruction="put the item in the {drawer} drawer",
    variations=(
        "open the {drawer} drawer and put the item inside",
        "place the block in the {drawer} drawer of the cabinet",
        "pull out the {drawer} drawer and drop the item into it",
    ),
    expert=expert,
    phases=("approach", "grasp", "pull", "approach", "approach", "grasp", "lift", "transfer", "place"),
    phase_objects=("drawer handle", "drawer handle", "drawer", "item", "item", "item", "item", "item", "drawer"),
    phase_checks=phase_checks,
))

"""TurnTap: grasp the left or the right handle of a tap and turn it by 90 degrees.

**Task Description**
A tap stands on the table: a base plate, a central pipe with a spout and, on two pillars
left and right of it, two bar handles (a red one on the left, a blue one on the right
seen from the robot), each on a revolute joint about its vertical axis with joint
friction (a handle stays where it is turned). The instruction names a side; the Panda
grasps that handle's bar (pointing sideways) from above, across its narrow side, and turns it by 90 degrees
with its wrist (about the handle's own axis, which passes through the grasp): the left
handle counter-clockwise, the right one clockwise seen from above, as taps open.

**Randomizations**
- which handle, left or right (RLBench's two variations)
- the tap's xy uniform in x in [-0.05, 0.15], y in [-0.15, 0.15]; its yaw uniform in
  [-pi/6, pi/6] (it faces the robot)

**Success Conditions**
- the named handle has turned in its opening direction by at least ``MIN_TURN``
  (60 degrees) and the other handle by less than ``OTHER_TOL``

**Atomic-Action Sequence**
approach (handle) -> grasp (handle) -> rotate (handle, 90 degrees)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.turn_tap import expert, pregrasp_pose
from .base import MSTask, register_task
from .parts_mechanisms import moving_part, tcp_near
from .scene import UPRIGHT, LexiTableEnv, LinkSpec, box, build_articulation, cylinder, link, set_pose, yaw_quat


@register_env("TurnTap-v1", max_episode_steps=200)
class TurnTapEnv(LexiTableEnv):
    """A tap with two bar handles; turn the named one."""

    SIDES = ("left", "right")
    HANDLE_Y = 0.085  # the handles' offset from the pipe, along the tap's y axis
    #: The handles stand higher than the pipe, so the hand clears it while it turns, and
    #: low enough to stay well under the hand's start pose.
    PILLAR_TOP = 0.06
    BAR_HALF = (0.01, 0.035, 0.012)  # the bar points sideways (along the tap's y) at rest
    STEM_HALF = 0.008  # half height of the stem between the pillar and the bar
    X_RANGE = (-0.05, 0.15)
    Y_RANGE = (-0.15, 0.15)
    YAW_RANGE = (-np.pi / 6, np.pi / 6)
    MIN_TURN = np.deg2rad(60)
    OTHER_TOL = np.deg2rad(20)
    JOINT_FRICTION = 0.05
    JOINT_DAMPING = 0.5

    def _load_objects(self, options: dict):
        base = LinkSpec("base", [
            box((0.05, 0.12, 0.008), (0, 0, 0.008), "silver"),
            cylinder(0.018, 0.03, (0, 0, 0.046), "silver", q=UPRIGHT),
            box((0.04, 0.012, 0.008), (-0.035, 0, 0.064), "silver"),  # the spout, toward the robot
            cylinder(0.016, (self.PILLAR_TOP - 0.016) / 2, (0, self.HANDLE_Y, 0.016 + (self.PILLAR_TOP - 0.016) / 2),
                     "gray", q=UPRIGHT),
            cylinder(0.016, (self.PILLAR_TOP - 0.016) / 2, (0, -self.HANDLE_Y, 0.016 + (self.PILLAR_TOP - 0.016) / 2),
                     "gray", q=UPRIGHT),
        ])
        links = [base]
        bx, by, bz = self.BAR_HALF
        for side, y, color in (("left", self.HANDLE_Y, "red"), ("right", -self.HANDLE_Y, "blue")):
            shapes = [cylinder(0.008, self.STEM_HALF, (0, 0, self.STEM_HALF), "gray", q=UPRIGHT),
                      box((bx, by, bz), (0, 0, 2 * self.STEM_HALF + bz), color)]
            links.append(moving_part(f"{side}_handle", shapes, "base", "revolute", (0.0, y, self.PILLAR_TOP + 0.002), "+z",
                                     (-np.pi, np.pi), friction=self.JOINT_FRICTION, damping=self.JOINT_DAMPING))
        self.tap = build_articulation(self.scene, "tap", links)
        self.handles = {s: link(self.tap, f"{s}_handle") for s in self.SIDES}
        self._joint_index = {s: [j.get_name() for j in self.tap.get_active_joints()].index(f"{s}_handle_joint")
                             for s in self.SIDES}
        self.side = "left"

    def _init_objects(self, rng: np.random.Generator):
        self.side = self.SIDES[int(rng.randint(0, 2))]
        xy = [rng.uniform(*self.X_RANGE), rng.uniform(*self.Y_RANGE)]
        set_pose(self.tap, [xy[0], xy[1], 0.0], yaw_quat(float(rng.uniform(*self.YAW_RANGE))))
        self.tap.set_qpos(np.zeros(2))
        self.tap.set_qvel(np.zeros(2))

    # ---- state
    def angle(self, side: str) -> float:
        return float(self.tap.get_qpos()[0, self._joint_index[side]])

    def opened(self, side: str) -> float:
        """How far ``side``'s handle has turned in its opening direction (radians)."""
        return self.angle(side) if side == "left" else -self.angle(side)

    def bar_center(self, side: str) -> np.ndarray:
        """World position of the handle bar's centre."""
        bz = self.BAR_HALF[2]
        return np.asarray((self.handles[side].pose.sp * sapien.Pose([0, 0, 2 * self.STEM_HALF + bz])).p)

    def handle_yaw(self, side: str) -> float:
        R = self.handles[side].pose.sp.to_transformation_matrix()
        return float(np.arctan2(R[1, 0], R[0, 0]))

    def handle_held(self) -> bool:
        return bool(self.agent.is_grasping(self.handles[self.side])[0])

    def _success(self) -> bool:
        other = "right" if self.side == "left" else "left"
        return self.opened(self.side) >= self.MIN_TURN and abs(self.angle(other)) < self.OTHER_TOL

    def instruction_fields(self) -> dict[str, str]:
        return {"side": self.side}

    def debug_state(self) -> str:
        return (f"side={self.side} left={np.degrees(self.angle('left')):.1f} "
                f"right={np.degrees(self.angle('right')):.1f} held={self.handle_held()}")


def phase_checks(env: Any) -> list:
    return [
        lambda env: tcp_near(env, pregrasp_pose(env.unwrapped)),
        lambda env: env.unwrapped.handle_held(),
        lambda env: env.unwrapped.opened(env.unwrapped.side) >= env.unwrapped.MIN_TURN,
    ]


TASK = register_task(MSTask(
    sim_task="TurnTap-v1",
    env_id="TurnTap-v1",
    instruction="turn {side} tap",
    variations=(
        "rotate the {side} tap handle",
        "grasp the {side} handle of the tap and turn it",
        "open the {side} tap",
    ),
    expert=expert,
    phases=("approach", "grasp", "rotate"),
    phase_objects=("tap handle", "tap handle", "tap handle"),
    phase_checks=phase_checks,
))

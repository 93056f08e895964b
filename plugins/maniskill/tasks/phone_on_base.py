"""PhoneOnBase: pick up the phone and put it on its base.

**Task Description**
Counterpart of RLBench's ``phone_on_base``: a phone (a 12 x 5.5 x 2 cm box, black with a
gray screen) lies on the table; its base is a cradle, a gray plate with a raised white
lip at each end that holds the phone lengthwise. The Panda grasps the phone across its
width from above, lifts it, carries it over the cradle, turns it to the cradle's yaw and
lowers it in between the lips.

**Randomizations**
- the phone's and the base's xy positions uniform in x [-0.12, 0.15], y [-0.22, 0.22]
  (within 0.76 m of the robot's base), at least 20 cm apart; both yaws uniform

**Success Conditions**
- the phone is released and lies flat on the cradle's plate: its centre within 1.5 cm
  (xy) of the cradle's centre, its bottom within 1 cm of the plate's top, its long axis
  within 15 degrees of the cradle's

**Atomic-Action Sequence**
approach (phone) -> grasp (phone) -> lift (phone) -> transfer (phone) -> place (base)

Deviation from RLBench: the phone lies flat in the cradle rather than standing upright in
a slot, so the top-down grasp that picks it also places it (no regrasp).
"""

from __future__ import annotations

import numpy as np
from mani_skill.utils.registration import register_env

from ..experts.parts_transport import actor_yaw, pregrasp_point
from ..experts.phone_on_base import expert, grasp_center, slot_target
from .base import MSTask, register_task
from .parts_transport import (carried_over, held, lifted, resting_at, sample_positions, set_friction,
                              tcp_near)
from .scene import LexiTableEnv, box, build_actor, set_pose, yaw_quat


@register_env("PhoneOnBase-v1", max_episode_steps=300)
class PhoneOnBaseEnv(LexiTableEnv):
    PHONE_HALF = (0.06, 0.0275, 0.01)
    #: The cradle: plate half sizes, plate thickness, lip height above the plate, and the
    #: free length between the lips beyond the phone's (1 cm each end).
    PLATE_HALF = (0.085, 0.045)
    PLATE_THICKNESS = 0.012
    LIP_HEIGHT = 0.02
    LIP_WIDTH = 0.012
    END_CLEARANCE = 0.01
    XY_LOW = (-0.12, -0.22)
    XY_HIGH = (0.15, 0.22)
    MIN_DIST = 0.2
    XY_TOL = 0.015
    YAW_TOL = np.deg2rad(15)

    def _load_objects(self, options: dict) -> None:
        hx, hy, hz = self.PHONE_HALF
        self.phone = set_friction(build_actor(self.scene, "phone", [
            box((hx, hy, hz), (0, 0, hz), "black"),
            box((hx - 0.006, hy - 0.004, 0.0005), (0, 0, 2 * hz + 0.0005), "gray", collision=False),
        ]))
        px, py = self.PLATE_HALF
        t = self.PLATE_THICKNESS
        lip_x = hx + self.END_CLEARANCE + self.LIP_WIDTH / 2
        lip = (self.LIP_WIDTH / 2, py, (t + self.LIP_HEIGHT) / 2)
        self.base = build_actor(self.scene, "phone_base", [
            box((px, py, t / 2), (0, 0, t / 2), "gray"),
            box(lip, (lip_x, 0, (t + self.LIP_HEIGHT) / 2), "white"),
            box(lip, (-lip_x, 0, (t + self.LIP_HEIGHT) / 2), "white"),
        ], body_type="static")

    def _init_objects(self, rng: np.random.Generator) -> None:
        xy = sample_positions(rng, 2, self.XY_LOW, self.XY_HIGH, self.MIN_DIST)
        set_pose(self.phone, [xy[0, 0], xy[0, 1], 0.0], yaw_quat(rng.uniform(-np.pi, np.pi)))
        set_pose(self.base, [xy[1, 0], xy[1, 1], 0.0], yaw_quat(rng.uniform(-np.pi, np.pi)))

    def on_base(self) -> bool:
        d = (actor_yaw(self.phone) - actor_yaw(self.base)) % np.pi
        aligned = min(d, np.pi - d) < self.YAW_TOL
        return aligned and resting_at(self, self.phone, slot_target, self.XY_TOL, 0.01)

    def _success(self) -> bool:
        return self.on_base()


def _phase_checks(env):
    return [
        lambda e: tcp_near(e, lambda e2: pregrasp_point(grasp_center(e2)), 0.03, (e.phone,)),
        lambda e: held(e, e.phone),
        lambda e: lifted(e, e.phone, 0.0, 0.03),
        lambda e: carried_over(e, e.phone, slot_target, 0.02),
        lambda e: e.on_base(),
    ]


TASK = register_task(MSTask(
    sim_task="PhoneOnBase-v1",
    env_id="PhoneOnBase-v1",
    instruction="put the phone on the base",
    variations=(
        "put the phone back on its base",
        "pick up the phone and place it on the stand",
        "put the phone in its cradle",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "place"),
    phase_objects=("phone", "phone", "phone", "phone", "base"),
    phase_checks=_phase_checks,
))

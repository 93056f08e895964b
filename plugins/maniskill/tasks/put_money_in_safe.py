"""PutMoneyInSafe: put the stack of money on the named shelf of the safe.

**Task Description**
Counterpart of RLBench's ``put_money_in_safe``: a green bundle of banknotes (a 16 x 5.5 x
3 cm box) lies on the table in front of a safe (the family's ``Container`` builder: a
closed box open at the front, with one shelf splitting it into a bottom and a top
compartment; its door is left out, i.e. already open). The Panda grasps the bundle from
above at its rear end, lifts it to the named compartment's height, slides it in through
the front (the hand stays in front of the safe, the bundle reaches in) and lowers it onto
the compartment's floor.

**Randomizations**
- which shelf is named: bottom / top
- the safe's front face at world x in [0.05, 0.08], y in [-0.08, 0.08], yaw in [-0.15, 0.15]
- the bundle's position x in [-0.22, -0.12], y within 6 cm of the safe's centre line,
  its long axis within 0.35 rad of the safe's depth axis

**Success Conditions**
- the bundle is released and lies flat on the named shelf: its bottom within 1.5 cm of
  the shelf's top, its centre inside the safe's footprint (behind its front plane)

**Atomic-Action Sequence**
approach (money) -> grasp (money) -> lift (money) -> transfer (money) -> place (safe)

Deviations from RLBench: no door (RLBench's safe door starts open too); the money is a
thick bundle lying flat rather than a thin stack on a stand, so a top-down grasp holds it;
its yaw is limited so the grasped end faces the robot and the hand needs no large turn.
"""

from __future__ import annotations

import numpy as np
from mani_skill.utils.registration import register_env

from ..experts.parts_transport import pregrasp_point
from ..experts.put_money_in_safe import expert, grasp_center, shelf_target
from .base import MSTask, register_task
from .parts_containers import Container, in_frame
from .parts_transport import carried_over, held, lifted, p_of, set_friction, tcp_near, up_z, randint
from .scene import LexiTableEnv, box, build_actor, set_pose, yaw_quat

SHELF_NAMES = ("bottom", "top")


@register_env("PutMoneyInSafe-v1", max_episode_steps=300)
class PutMoneyInSafeEnv(LexiTableEnv):
    SAFE = Container(width=0.22, depth=0.18, height=0.24, shelves=(0.12,), color="gray", front_color="gray")
    #: Heights of the two shelves' top surfaces (safe frame): the floor and the shelf.
    SHELF_Z = (0.01, 0.12)
    MONEY_HALF = (0.08, 0.0275, 0.015)
    FRONT_X = (0.05, 0.08)
    Y_RANGE = (-0.08, 0.08)
    YAW_RANGE = (-0.15, 0.15)
    MONEY_X = (-0.22, -0.12)
    MONEY_DY = 0.06
    MONEY_YAW = 0.35
    Z_TOL = 0.015

    def _load_objects(self, options: dict) -> None:
        self.safe = build_actor(self.scene, "safe", self.SAFE.body_shapes(), body_type="static")
        hx, hy, hz = self.MONEY_HALF
        self.money = set_friction(build_actor(self.scene, "money", [
            box((hx, hy, hz), (0, 0, hz), "green"),
            box((0.006, hy + 0.0005, hz + 0.0005), (0, 0, hz), "white", collision=False),  # the band
        ]))
        self.target = 0

    def _init_objects(self, rng: np.random.RandomState) -> None:
        self.target = randint(rng, len(SHELF_NAMES))
        x = float(rng.uniform(*self.FRONT_X))
        y = float(rng.uniform(*self.Y_RANGE))
        yaw = float(rng.uniform(*self.YAW_RANGE))
        set_pose(self.safe, [x, y, 0.0], yaw_quat(yaw))
        mx = float(rng.uniform(*self.MONEY_X))
        my = y + float(rng.uniform(-self.MONEY_DY, self.MONEY_DY))
        set_pose(self.money, [mx, my, 0.0], yaw_quat(yaw + float(rng.uniform(-self.MONEY_YAW, self.MONEY_YAW))))

    def shelf_name(self) -> str:
        return SHELF_NAMES[self.target]

    def instruction_fields(self) -> dict[str, str]:
        return {"shelf": self.shelf_name()}

    def on_shelf(self, level: int | None = None) -> bool:
        level = self.target if level is None else level
        if held(self, self.money) or up_z(self.money) < 0.95:
            return False
        local = in_frame(self.safe.pose.sp, p_of(self.money))
        s = self.SAFE
        inside = 0.0 < local[0] < s.depth - s.wall and abs(local[1]) < s.width / 2 - s.wall
        return bool(inside and abs(local[2] - self.SHELF_Z[level]) < self.Z_TOL)

    def _success(self) -> bool:
        return self.on_shelf()


def _phase_checks(env):
    return [
        lambda e: tcp_near(e, lambda e2: pregrasp_point(grasp_center(e2)), 0.03, (e.money,)),
        lambda e: held(e, e.money),
        lambda e: lifted(e, e.money, 0.0, 0.02),
        lambda e: carried_over(e, e.money, shelf_target, 0.03, 0.003),
        lambda e: e.on_shelf(),
    ]


TASK = register_task(MSTask(
    sim_task="PutMoneyInSafe-v1",
    env_id="PutMoneyInSafe-v1",
    instruction="put the money away in the safe on the {shelf} shelf",
    variations=(
        "put the money away in the safe on the {shelf} shelf",
        "leave the money on the {shelf} shelf of the safe",
        "stash the money on the {shelf} shelf inside the safe",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "place"),
    phase_objects=("money", "money", "money", "money", "safe"),
    phase_checks=_phase_checks,
))

"""PutKnifeOnChoppingBoard: take the knife off its holder by the handle and lay it on the
chopping board.

**Task Description**
Counterpart of RLBench's ``put_knife_on_chopping_board``: a knife (a 10 cm black handle
and a 12 cm thin silver blade, lying flat) rests on a low wooden holder; a chopping board
(a flat light-wood box, 26 x 16 cm) lies elsewhere on the table. The Panda grasps the
knife by its handle from above, lifts it off the holder, carries it over the board, turns
it to lie along the board and lowers it onto it.

**Randomizations**
- which side (left or right) the holder stands on; the board is on the other side
- the holder's (and so the knife's) centre uniform in x [-0.15, -0.05], |y| in
  [0.1, 0.2], its yaw in [-30, 30] degrees (the blade points away from the robot)
- the board's centre uniform in x [-0.05, 0.1], |y| in [0.08, 0.18], its yaw uniform

**Success Conditions**
- the knife is released and lies flat on the board: the handle's and the blade tip's
  xy both inside the board's outline, the knife's bottom within 1 cm of the board's top

**Atomic-Action Sequence**
approach (knife) -> grasp (knife) -> lift (knife) -> transfer (knife) -> place (chopping board)

Deviation from RLBench: the knife lies flat on a holder (a knife rest) instead of
standing in a knife block, so it is grasped and placed top-down without a regrasp.
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.parts_transport import pregrasp_point
from ..experts.put_knife_on_chopping_board import expert, grasp_center, knife_over_board_point
from .base import MSTask, register_task
from .parts_transport import carried_over, held, lifted, p_of, set_friction, tcp_near, up_z
from .scene import LexiTableEnv, box, build_actor, set_pose, yaw_quat


@register_env("PutKnifeOnChoppingBoard-v1", max_episode_steps=300)
class PutKnifeOnChoppingBoardEnv(LexiTableEnv):
    HANDLE_HALF = (0.05, 0.012, 0.01)
    BLADE_HALF = (0.06, 0.015, 0.002)
    HOLDER_HALF = (0.13, 0.03, 0.01)  # the holder is 2 cm tall
    BOARD_HALF = (0.13, 0.08, 0.0075)
    #: The holder stands on one side (y sign drawn), the board on the other.
    HOLDER_X = (-0.15, -0.05)
    HOLDER_ABS_Y = (0.1, 0.2)
    HOLDER_YAW = np.deg2rad(30)
    BOARD_X = (-0.05, 0.1)
    BOARD_ABS_Y = (0.08, 0.18)

    @property
    def knife_mid_x(self) -> float:
        """The knife's midpoint along its length, in its frame (the handle's centre is 0)."""
        return (2 * self.BLADE_HALF[0]) / 2

    def _load_objects(self, options: dict) -> None:
        hx, hy, hz = self.HANDLE_HALF
        bx, by, bz = self.BLADE_HALF
        # origin: the handle's bottom centre; the blade is flush with the handle's bottom
        self.knife = set_friction(build_actor(self.scene, "knife", [
            box((hx, hy, hz), (0, 0, hz), "black"),
            box((bx, by, bz), (hx + bx, 0, bz), "silver"),
        ]))
        hh = self.HOLDER_HALF
        self.holder = build_actor(self.scene, "knife_holder", [box(hh, (0.04, 0, hh[2]), "brown")],
                                  body_type="static")
        b = self.BOARD_HALF
        self.board = build_actor(self.scene, "chopping_board", [box(b, (0, 0, b[2]), "wood")], body_type="static")

    def _init_objects(self, rng: np.random.Generator) -> None:
        side = 1.0 if rng.uniform() < 0.5 else -1.0
        hx, hy = rng.uniform(*self.HOLDER_X), side * rng.uniform(*self.HOLDER_ABS_Y)
        q = yaw_quat(rng.uniform(-self.HOLDER_YAW, self.HOLDER_YAW))
        set_pose(self.holder, [hx, hy, 0.0], q)
        # the knife lies on the holder, handle towards the robot, blade pointing away
        set_pose(self.knife, [hx, hy, 2 * self.HOLDER_HALF[2] + 1e-4], q)
        bx, by = rng.uniform(*self.BOARD_X), -side * rng.uniform(*self.BOARD_ABS_Y)
        set_pose(self.board, [bx, by, 0.0], yaw_quat(rng.uniform(-np.pi, np.pi)))

    def board_top(self) -> float:
        return 2 * self.BOARD_HALF[2]

    def on_board(self) -> bool:
        """The knife is released and lies flat on the board, handle and tip over it."""
        if held(self, self.knife) or up_z(self.knife) < 0.97:
            return False
        kp = self.knife.pose.sp
        inv = self.board.pose.sp.inv()
        tip = kp * sapien.Pose([self.HANDLE_HALF[0] + 2 * self.BLADE_HALF[0] - 0.01, 0, 0])
        for pt in (kp, tip):
            local = (inv * pt).p
            if abs(local[0]) > self.BOARD_HALF[0] or abs(local[1]) > self.BOARD_HALF[1]:
                return False
        return abs(p_of(self.knife)[2] - self.board_top()) < 0.01

    def _success(self) -> bool:
        return self.on_board()


def _phase_checks(env):
    return [
        lambda e: tcp_near(e, lambda e2: pregrasp_point(grasp_center(e2)), 0.03, (e.knife,)),
        lambda e: held(e, e.knife),
        lambda e: lifted(e, e.knife, 2 * e.HOLDER_HALF[2], 0.03),
        lambda e: carried_over(e, e.knife, knife_over_board_point, 0.03),
        lambda e: e.on_board(),
    ]


TASK = register_task(MSTask(
    sim_task="PutKnifeOnChoppingBoard-v1",
    env_id="PutKnifeOnChoppingBoard-v1",
    instruction="put the knife on the chopping board",
    variations=(
        "take the knife off its holder and lay it on the chopping board",
        "pick up the knife by the handle and put it on the board",
        "place the knife onto the chopping board",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "place"),
    phase_objects=("knife", "knife", "knife", "knife", "chopping board"),
    phase_checks=_phase_checks,
))

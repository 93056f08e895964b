"""PutGroceriesInCupboard: put the named grocery item in the cupboard.

**Task Description**
Counterpart of RLBench's ``put_groceries_in_cupboard``: three grocery items stand on the
table in front of a cupboard: a red soup can (cylinder), a yellow crackers box and a
blue spam box (boxes). The cupboard (the family's ``Container`` builder: bottom, side and
back walls, one shelf, no door) has an OPEN TOP: the item is placed top-down onto the
shelf, between the walls (an open-top box counts as a cupboard here: a sideways insertion
through the front needs a horizontal grasp at shelf height, which the Panda reaches only
unreliably, see docs/tasks/containers.md). The Panda grasps the named item from above,
lifts it over the cupboard's walls, carries it over the shelf and lowers it onto it.

**Randomizations**
- which item is named (soup can / crackers box / spam)
- the items' xy positions uniform in x [-0.22, -0.05], y [-0.25, 0.25], at least 9 cm
  apart; the boxes' yaws uniform
- the cupboard's front edge at world x in [0.0, 0.04], y in [-0.06, 0.06], yaw in
  [-0.2, 0.2] rad

**Success Conditions**
- the named item is released and stands upright on the shelf: its bottom within 1.5 cm
  of the shelf's top and its centre inside the shelf's footprint (1 cm margin)

**Atomic-Action Sequence**
approach (item) -> grasp (item) -> lift (item) -> transfer (item) -> place (cupboard)

Deviation from RLBench: RLBench's cupboard is a wall cabinet with a door already open and
the items go in through the front; here the cupboard is low and open at the top (see
above), and three items are always present (RLBench has nine, one named).
"""

from __future__ import annotations

import numpy as np
from mani_skill.utils.registration import register_env

from ..experts.parts_transport import pregrasp_point
from ..experts.put_groceries_in_cupboard import expert, grasp_center, shelf_target
from .base import MSTask, register_task
from .parts_containers import Container, in_frame
from .parts_transport import (carried_over, held, lifted, p_of, sample_positions, set_friction, tcp_near,
                              up_z, randint)
from .scene import LexiTableEnv, box, build_actor, cylinder, set_pose, yaw_quat, UPRIGHT

#: The grocery items: name -> (kind, size, colour). Boxes: half sizes (the grasp closes
#: along the short local x axis); cans: (radius, height).
ITEMS = {
    "soup can": ("can", (0.022, 0.085), "red"),
    "crackers box": ("box", (0.02, 0.034, 0.045), "yellow"),
    "spam": ("box", (0.021, 0.028, 0.035), "blue"),
}
ITEM_NAMES = tuple(ITEMS)


def item_height(name: str) -> float:
    kind, size, _ = ITEMS[name]
    return size[1] if kind == "can" else 2 * size[2]


@register_env("PutGroceriesInCupboard-v1", max_episode_steps=300)
class PutGroceriesInCupboardEnv(LexiTableEnv):
    #: The cupboard: open front and open top, one shelf halfway up.
    CUPBOARD = Container(width=0.26, depth=0.18, height=0.16, walls=("bottom", "left", "right", "back"),
                         shelves=(0.08,))
    SHELF_Z = 0.08
    FRONT_X = (0.0, 0.04)
    Y_RANGE = (-0.06, 0.06)
    YAW_RANGE = (-0.2, 0.2)
    XY_LOW = (-0.22, -0.25)
    XY_HIGH = (-0.05, 0.25)
    MIN_DIST = 0.09
    Z_TOL = 0.015
    MARGIN = 0.01

    def _load_objects(self, options: dict) -> None:
        self.cupboard = build_actor(self.scene, "cupboard", self.CUPBOARD.body_shapes(), body_type="static")
        self.items = []
        for name, (kind, size, color) in ITEMS.items():
            if kind == "can":
                shapes = [cylinder(size[0], size[1] / 2, (0, 0, size[1] / 2), color, q=UPRIGHT)]
            else:
                shapes = [box(size, (0, 0, size[2]), color)]
            self.items.append(set_friction(build_actor(self.scene, name.replace(" ", "_"), shapes)))
        self.target = 0

    def _init_objects(self, rng: np.random.RandomState) -> None:
        self.target = randint(rng, len(ITEMS))
        x = float(rng.uniform(*self.FRONT_X))
        y = float(rng.uniform(*self.Y_RANGE))
        set_pose(self.cupboard, [x, y, 0.0], yaw_quat(float(rng.uniform(*self.YAW_RANGE))))
        xy = sample_positions(rng, len(self.items), self.XY_LOW, self.XY_HIGH, self.MIN_DIST)
        for a, p in zip(self.items, xy):
            set_pose(a, [p[0], p[1], 0.0], yaw_quat(float(rng.uniform(-np.pi, np.pi))))

    def item(self):
        return self.items[self.target]

    def item_name(self) -> str:
        return ITEM_NAMES[self.target]

    def instruction_fields(self) -> dict[str, str]:
        return {"item": self.item_name()}

    def on_shelf(self, actor=None) -> bool:
        actor = self.item() if actor is None else actor
        if held(self, actor) or up_z(actor) < 0.9:
            return False
        local = in_frame(self.cupboard.pose.sp, p_of(actor))
        c, m = self.CUPBOARD, self.MARGIN
        inside = (c.wall + m < local[0] < c.depth - c.wall - m) and abs(local[1]) < c.width / 2 - c.wall - m
        return bool(inside and abs(local[2] - self.SHELF_Z) < self.Z_TOL)

    def _success(self) -> bool:
        return self.on_shelf()


def _phase_checks(env):
    return [
        lambda e: tcp_near(e, lambda e2: pregrasp_point(grasp_center(e2)), 0.03, (e.item(),)),
        lambda e: held(e, e.item()),
        lambda e: lifted(e, e.item(), 0.0, 0.03),
        lambda e: carried_over(e, e.item(), shelf_target, 0.03),
        lambda e: e.on_shelf(),
    ]


TASK = register_task(MSTask(
    sim_task="PutGroceriesInCupboard-v1",
    env_id="PutGroceriesInCupboard-v1",
    instruction="put the {item} in the cupboard",
    variations=(
        "put the {item} in the cupboard",
        "pick up the {item} and put it away in the cupboard",
        "place the {item} on the cupboard shelf",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "place"),
    phase_objects=("item", "item", "item", "item", "cupboard"),
    phase_checks=_phase_checks,
))

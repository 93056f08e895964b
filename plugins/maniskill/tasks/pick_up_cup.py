"""PickUpCup: pick up the cup of the named colour (a second cup is a distractor) and lift it.

**Task Description**
Counterpart of RLBench's ``pick_up_cup``: two hollow cups (a floor and a ring of twelve
box walls, 6 cm wide, 9 cm tall) stand on the table, one of the named colour and one of
another colour. The Panda grasps the named cup around its body from above and lifts it
off the table.

**Randomizations**
- the target cup's colour is drawn from ``CUP_COLORS`` (12), the distractor's from the rest
- both cups' xy positions are uniform in x [-0.1, 0.15], y [-0.2, 0.2], at least 15 cm
  apart; their yaw is uniform

**Success Conditions**
- the named cup is held by the gripper and its bottom is at least ``LIFT_HEIGHT`` (5 cm)
  above the table

**Atomic-Action Sequence**
approach (cup) -> grasp (cup) -> lift (cup)
"""

from __future__ import annotations

import numpy as np
from mani_skill.utils.registration import register_env

from ..experts.pick_up_cup import expert, grasp_center
from ..experts.parts_transport import pregrasp_point
from .base import MSTask, register_task
from .parts_transport import (CUP_COLORS, cup_shapes, held, lifted, randint, sample_positions, set_color, set_friction,
                              tcp_near)
from .scene import LexiTableEnv, build_actor, set_pose, yaw_quat


@register_env("PickUpCup-v1", max_episode_steps=200)
class PickUpCupEnv(LexiTableEnv):
    CUP_RADIUS = 0.03
    CUP_HEIGHT = 0.09
    #: How high the cup's bottom must be raised off the table.
    LIFT_HEIGHT = 0.05
    XY_LOW = (-0.1, -0.2)
    XY_HIGH = (0.15, 0.2)
    MIN_DIST = 0.15

    def _load_objects(self, options: dict) -> None:
        self.cup = set_friction(build_actor(self.scene, "cup", cup_shapes(self.CUP_RADIUS, self.CUP_HEIGHT)))
        self.distractor = set_friction(build_actor(self.scene, "distractor_cup",
                                                   cup_shapes(self.CUP_RADIUS, self.CUP_HEIGHT)))

    def _init_objects(self, rng: np.random.Generator) -> None:
        k = randint(rng, len(CUP_COLORS))
        others = [c for i, c in enumerate(CUP_COLORS) if i != k]
        self.color = CUP_COLORS[k]
        self.distractor_color = others[randint(rng, len(others))]
        set_color(self.cup, self.color)
        set_color(self.distractor, self.distractor_color)
        xy = sample_positions(rng, 2, self.XY_LOW, self.XY_HIGH, self.MIN_DIST)
        for actor, p in zip((self.cup, self.distractor), xy):
            set_pose(actor, [p[0], p[1], 0.0], yaw_quat(rng.uniform(-np.pi, np.pi)))

    def instruction_fields(self) -> dict[str, str]:
        return {"color": self.color}

    def _success(self) -> bool:
        return lifted(self, self.cup, 0.0, self.LIFT_HEIGHT)


def _phase_checks(env):
    return [
        lambda e: tcp_near(e, lambda e2: pregrasp_point(grasp_center(e2)), 0.03, (e.cup,)),
        lambda e: held(e, e.cup),
        lambda e: lifted(e, e.cup, 0.0, e.LIFT_HEIGHT),
    ]


TASK = register_task(MSTask(
    sim_task="PickUpCup-v1",
    env_id="PickUpCup-v1",
    instruction="pick up the {color} cup",
    variations=(
        "lift the {color} cup off the table",
        "grasp the {color} cup and raise it",
        "pick the {color} cup up",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift"),
    phase_objects=("cup", "cup", "cup"),
    phase_checks=_phase_checks,
))

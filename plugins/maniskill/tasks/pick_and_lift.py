"""PickAndLift: pick up the block of the named colour and lift it to the target marker.

**Task Description**
Counterpart of RLBench's ``pick_and_lift``: a 4 cm block of the named colour and two
distractor blocks of other colours lie on the table; a small green sphere (a visual-only
marker) floats above the named block at the height it must be lifted to. The Panda
grasps the named block from above and lifts it up into the marker.

**Randomizations**
- the target colour drawn from ``CUP_COLORS`` (12), the two distractors' from the rest
  (distinct)
- the three blocks' xy positions uniform in x [-0.12, 0.15], y [-0.2, 0.2] (within
  0.76 m of the robot's base), at least 10 cm apart; their yaw uniform
- the marker's height uniform in [0.12, 0.25] m, above the named block's start

**Success Conditions**
- the named block is held and its centre is within ``GOAL_TOL`` (3 cm) of the marker

**Atomic-Action Sequence**
approach (block) -> grasp (block) -> lift (block, up to the marker)

Deviation from RLBench: the marker stands right above the block (RLBench places it
anywhere over the table), so that reaching it is a pure lift, as the task's name says.
"""

from __future__ import annotations

import numpy as np
from mani_skill.utils.registration import register_env

from ..experts.parts_transport import pregrasp_point
from ..experts.pick_and_lift import expert, grasp_center
from .base import MSTask, register_task
from .parts_transport import (CUP_COLORS, block_shapes, held, lifted, p_of, randint, sample_positions, set_color,
                              set_friction, tcp_near)
from .scene import LexiTableEnv, build_actor, build_marker, set_pose, sphere, yaw_quat


@register_env("PickAndLift-v1", max_episode_steps=200)
class PickAndLiftEnv(LexiTableEnv):
    BLOCK_HALF = 0.02
    N_DISTRACTOR = 2
    GOAL_RADIUS = 0.02
    GOAL_HEIGHT = (0.12, 0.25)
    GOAL_TOL = 0.03
    XY_LOW = (-0.12, -0.2)
    XY_HIGH = (0.15, 0.2)
    MIN_DIST = 0.1

    def _load_objects(self, options: dict) -> None:
        self.block = set_friction(build_actor(self.scene, "block", block_shapes(self.BLOCK_HALF)))
        self.distractors = [set_friction(build_actor(self.scene, f"distractor_{i}", block_shapes(self.BLOCK_HALF)))
                            for i in range(self.N_DISTRACTOR)]
        self.goal = build_marker(self.scene, "goal", sphere(self.GOAL_RADIUS, color="lime"))

    def _init_objects(self, rng: np.random.Generator) -> None:
        colors = list(CUP_COLORS)
        self.color = colors.pop(randint(rng, len(colors)))
        self.distractor_colors = [colors.pop(randint(rng, len(colors))) for _ in self.distractors]
        set_color(self.block, self.color)
        for b, c in zip(self.distractors, self.distractor_colors):
            set_color(b, c)
        xy = sample_positions(rng, 1 + self.N_DISTRACTOR, self.XY_LOW, self.XY_HIGH, self.MIN_DIST)
        for actor, p in zip([self.block, *self.distractors], xy):
            set_pose(actor, [p[0], p[1], 0.0], yaw_quat(rng.uniform(-np.pi, np.pi)))
        set_pose(self.goal, [xy[0, 0], xy[0, 1], rng.uniform(*self.GOAL_HEIGHT)])

    def instruction_fields(self) -> dict[str, str]:
        return {"color": self.color}

    def at_goal(self) -> bool:
        centre = p_of(self.block) + np.array([0.0, 0.0, self.BLOCK_HALF])
        return held(self, self.block) and float(np.linalg.norm(centre - p_of(self.goal))) < self.GOAL_TOL

    def _success(self) -> bool:
        return self.at_goal()


def _phase_checks(env):
    return [
        lambda e: tcp_near(e, lambda e2: pregrasp_point(grasp_center(e2)), 0.03, (e.block,)),
        lambda e: held(e, e.block),
        lambda e: lifted(e, e.block, 0.0, 0.05) and e.at_goal(),
    ]


TASK = register_task(MSTask(
    sim_task="PickAndLift-v1",
    env_id="PickAndLift-v1",
    instruction="pick up the {color} block and lift it up to the target",
    variations=(
        "grasp the {color} block and raise it to the green sphere",
        "lift the {color} cube up to the target",
        "pick the {color} block up and hold it at the green ball",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift"),
    phase_objects=("block", "block", "block"),
    phase_checks=_phase_checks,
))

"""StackBlocks: stack N blocks of the named colour on the green platform.

**Task Description**
Counterpart of RLBench's ``stack_blocks``: four 4 cm blocks of one colour and two
distractor blocks of another colour lie on the table next to a flat green platform. The
Panda picks N of the named colour one after the other and stacks them on the platform
("stack {n} {color} blocks").

**Randomizations**
- N uniform in {2, 3, 4}; the target colour drawn from ``CUP_COLORS`` (12), the
  distractors' from the rest
- the platform's and the six blocks' xy positions uniform in x [-0.15, 0.15],
  y [-0.25, 0.25] (within 0.76 m of the robot's base), at least 10 cm apart; the blocks' yaw uniform

**Success Conditions**
- at least N blocks of the named colour are released and sit within 2.5 cm (xy) of the
  platform's centre (so they form one stack on it)

**Atomic-Action Sequence**
approach (block) -> grasp (block) -> lift (block) -> transfer (block) -> place (platform),
then N - 1 times: approach (block; the open hand first rises off the tower) -> approach
(block) -> grasp (block) -> lift (block) -> transfer (block) -> place (platform)

Deviation from RLBench: two distractor blocks instead of four, so that every block keeps
the open gripper's clearance within the Panda's comfortable reach.
"""

from __future__ import annotations

import numpy as np
from mani_skill.utils.registration import register_env

from ..experts.parts_transport import pregrasp_point
from ..experts.stack_blocks import block_grasp_center, expert, retreated, stack_order, stack_target
from .base import MSTask, register_task
from .parts_transport import (CUP_COLORS, block_shapes, carried_over, held, lifted, p_of, randint, resting_at,
                              sample_positions, set_color, set_friction, tcp_near)
from .scene import LexiTableEnv, box, build_actor, set_pose, yaw_quat

PHASES = ("approach", "grasp", "lift", "transfer", "place")


@register_env("StackBlocks-v1", max_episode_steps=800)
class StackBlocksEnv(LexiTableEnv):
    BLOCK_HALF = 0.02
    N_TARGET = 4
    N_DISTRACTOR = 2
    PLATFORM_HALF = 0.045
    PLATFORM_HEIGHT = 0.006
    XY_LOW = (-0.15, -0.25)
    XY_HIGH = (0.15, 0.25)
    MIN_DIST = 0.1
    #: xy distance from the platform's centre within which a block counts as stacked.
    STACK_TOL = 0.025

    def _load_objects(self, options: dict) -> None:
        self.platform = build_actor(
            self.scene, "platform",
            [box((self.PLATFORM_HALF, self.PLATFORM_HALF, self.PLATFORM_HEIGHT / 2), (0, 0, self.PLATFORM_HEIGHT / 2),
                 "green")], body_type="static")
        self.blocks = [set_friction(build_actor(self.scene, f"block_{i}", block_shapes(self.BLOCK_HALF)))
                       for i in range(self.N_TARGET)]
        self.distractors = [set_friction(build_actor(self.scene, f"distractor_{i}", block_shapes(self.BLOCK_HALF)))
                            for i in range(self.N_DISTRACTOR)]

    def _init_objects(self, rng: np.random.Generator) -> None:
        self.n = 2 + randint(rng, 3)
        k = randint(rng, len(CUP_COLORS))
        others = [c for i, c in enumerate(CUP_COLORS) if i != k]
        self.color = CUP_COLORS[k]
        self.distractor_color = others[randint(rng, len(others))]
        for b in self.blocks:
            set_color(b, self.color)
        for b in self.distractors:
            set_color(b, self.distractor_color)
        xy = sample_positions(rng, 1 + self.N_TARGET + self.N_DISTRACTOR, self.XY_LOW, self.XY_HIGH, self.MIN_DIST)
        # a static actor is placed once per reset too (set_pose moves it before the episode starts)
        set_pose(self.platform, [xy[0, 0], xy[0, 1], 0.0])
        for actor, p in zip(self.blocks + self.distractors, xy[1:]):
            set_pose(actor, [p[0], p[1], 0.0], yaw_quat(rng.uniform(-np.pi, np.pi)))

    def instruction_fields(self) -> dict[str, str]:
        return {"n": str(self.n), "color": self.color}

    def stacked(self) -> int:
        """How many blocks of the named colour are released on the platform's stack."""
        c = p_of(self.platform)[:2]
        return sum(1 for b in self.blocks
                   if np.linalg.norm(p_of(b)[:2] - c) < self.STACK_TOL and not held(self, b)
                   and p_of(b)[2] > self.PLATFORM_HEIGHT - 0.005)

    def _success(self) -> bool:
        return self.stacked() >= self.n


def phases(env) -> tuple[str, ...]:
    return PHASES + (("approach",) + PHASES) * (env.n - 1)


def _phase_checks(env):
    checks = []
    for level, i in enumerate(stack_order(env)):
        b = env.blocks[i]
        z0 = float(p_of(b)[2])
        if level:
            checks.append(lambda e, lv=level: retreated(e, lv))
        checks += [
            lambda e, b=b: tcp_near(e, lambda e2: pregrasp_point(block_grasp_center(e2, b)), 0.03, (b,)),
            lambda e, b=b: held(e, b),
            lambda e, b=b, z0=z0: lifted(e, b, z0, 0.03),
            lambda e, b=b, lv=level: carried_over(e, b, lambda e2: stack_target(e2, lv), 0.02),
            lambda e, b=b, lv=level: resting_at(e, b, lambda e2: stack_target(e2, lv), 0.02, 0.012),
        ]
    return checks


TASK = register_task(MSTask(
    sim_task="StackBlocks-v1",
    env_id="StackBlocks-v1",
    instruction="stack {n} {color} blocks",
    variations=(
        "place {n} of the {color} blocks on top of each other on the green platform",
        "build a tower of {n} {color} blocks on the green platform",
        "stack {n} {color} cubes on the green plate",
    ),
    expert=expert,
    phases=phases,
    # the longest episode (N = 4)
    phase_objects=("block", "block", "block", "block", "platform") + ("block",) * 5 + ("platform",)
    + (("block",) * 5 + ("platform",)) * 2,
    phase_checks=_phase_checks,
))

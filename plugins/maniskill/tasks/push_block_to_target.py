"""PushBlockToTarget: push a block away from the robot onto a target square.

**Task Description**
A block stands on the table and a flat target square lies further from the robot. The
Panda closes its gripper, goes down behind the block (on the robot's side) and pushes it
forward, away from itself, until it rests on the target (RLBench's push-style
``slide_block_to_target``: one target, the block pushed without being lifted).

**Randomizations**
- the block's xy is uniform in x [-0.12, -0.04], y [-0.12, 0.12], yaw fixed
- the target lies 0.10-0.16 m further out in x and up to +-0.04 m to the side
- the block's colour is one of red, blue, green, yellow (cosmetic; named in the instruction)

**Success Conditions**
- the block's centre lies within the target square (half size 0.04 m) and the block rests
  on the table

**Atomic-Action Sequence**
approach (block, hover behind it; the gripper closes) -> approach (block, down behind it)
-> push (block, onto the target)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.parts_surface import PUSH_HOVER, push_start
from ..experts.push_block_to_target import expert
from .base import MSTask, register_task
from .parts_surface import MaterialScene, flat_square, in_square, np3, on_table, put_marker, tcp_near
from .scene import LexiTableEnv, box, build_actor, rgba


@register_env("PushBlockToTarget-v1", max_episode_steps=200)
class PushBlockToTargetEnv(LexiTableEnv):
    BLOCK_HALF = 0.02
    TARGET_HALF = 0.04
    BLOCK_X = (-0.12, -0.04)
    BLOCK_Y = (-0.12, 0.12)
    DIST = (0.10, 0.16)
    SIDE = 0.04
    BLOCK_COLORS = ("red", "blue", "green", "yellow")

    def _load_objects(self, options):
        self.block = build_actor(MaterialScene(self.scene), "block",
                                 [box([self.BLOCK_HALF] * 3, color="white", friction=0.5)],
                                 initial_pose=sapien.Pose([0, 0, self.BLOCK_HALF]))
        self.target = flat_square(self.scene, "target", self.TARGET_HALF, "black")

    def _init_objects(self, rng):
        x, y = rng.uniform(*self.BLOCK_X), rng.uniform(*self.BLOCK_Y)
        self.block.set_pose(sapien.Pose([x, y, self.BLOCK_HALF]))
        self.goal = np.array([x + rng.uniform(*self.DIST), y + rng.uniform(-self.SIDE, self.SIDE), 0.0])
        put_marker(self.target, *self.goal[:2])
        self.block_color = self.BLOCK_COLORS[int(rng.randint(len(self.BLOCK_COLORS)))]
        _recolor(self.block, self.block_color)

    def instruction_fields(self):
        return {"color": self.block_color}

    def _success(self):
        return in_square(np3(self.block.pose.p), self.goal, self.TARGET_HALF) and on_table(self.block, self.BLOCK_HALF)


def _recolor(actor, color) -> None:
    """Set the base colour of every visual part of ``actor`` (a per-episode colour)."""
    import sapien.render as render

    for obj in actor._objs:
        comp = obj.find_component_by_type(render.RenderBodyComponent)
        for shape in comp.render_shapes:
            for part in shape.parts:
                part.material.set_base_color(rgba(color))


def _phase_checks(env):
    def start():
        return push_start(np3(env.block.pose.p), env.goal, env.BLOCK_HALF)

    return [
        lambda e: tcp_near(env, start() + [0, 0, PUSH_HOVER]),
        lambda e: tcp_near(env, start()),
        lambda e: env._success(),
    ]


TASK = register_task(MSTask(
    sim_task="PushBlockToTarget-v1",
    env_id="PushBlockToTarget-v1",
    instruction="push the {color} block onto the black target",
    variations=(
        "slide the {color} cube forward until it covers the black square",
        "push the {color} block away from you onto the target",
        "move the {color} block onto the black square by pushing it",
    ),
    expert=expert,
    phases=("approach", "approach", "push"),
    phase_objects=("block", "block", "block"),
    phase_checks=_phase_checks,
))

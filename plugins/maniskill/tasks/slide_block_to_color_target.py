"""SlideBlockToColorTarget: slide a block along the table onto the target of a named colour.

**Task Description**
A red 4 cm block stands on the table with four flat coloured target squares around it,
one on each side (in front of it, behind it, left and right). The Panda closes its
gripper, goes down beside the block on the side away from the named target and pushes
the block across the table, without lifting it, until it rests on that target. As in
RLBench's ``slide_block_to_color_target`` the variation is the target colour (green,
blue, pink or yellow); here the four colours are also shuffled over the four sides each
episode, so the colour, not the place, names the target.

**Randomizations**
- the block's xy is uniform in x [-0.08, -0.02], y [-0.04, 0.04] (yaw fixed, faces along x/y)
- the four colours are permuted over the four target positions (block xy + 0.13 m along
  +x, -x, +y, -y); the named colour is uniform over the four

**Success Conditions**
- the block's centre lies within the named target square (half size 0.04 m) and the block
  rests on the table

**Atomic-Action Sequence**
approach (block, hover on the far side from the target; the gripper closes) ->
approach (block, down beside it) -> push (block; target in front, away from the robot) or
slide (block; target to the left, right or toward the robot: contact-maintained sliding
along the table, which without a grasp is no "pull")
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.parts_surface import push_phase, push_start
from ..experts.slide_block_to_color_target import expert
from .base import MSTask, register_task
from .parts_surface import MaterialScene, flat_square, in_square, np3, on_table, put_marker, tcp_near
from .scene import LexiTableEnv, box, build_actor


@register_env("SlideBlockToColorTarget-v1", max_episode_steps=200)
class SlideBlockToColorTargetEnv(LexiTableEnv):
    BLOCK_HALF = 0.02
    TARGET_HALF = 0.04
    TARGET_OFFSET = 0.13
    BLOCK_X = (-0.08, -0.02)
    BLOCK_Y = (-0.04, 0.04)
    COLOR_NAMES = ("green", "blue", "pink", "yellow")
    COLOR_RGB = {"green": "lime", "blue": "blue", "pink": "magenta", "yellow": "yellow"}
    #: the four sides: +x (away from the robot), -x, +y, -y
    SIDES = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))

    def _load_objects(self, options):
        self.block = build_actor(MaterialScene(self.scene), "block", [box([self.BLOCK_HALF] * 3, color="red", friction=0.5)],
                                 initial_pose=sapien.Pose([0, 0, self.BLOCK_HALF]))
        self.targets = {c: flat_square(self.scene, f"target_{c}", self.TARGET_HALF, self.COLOR_RGB[c])
                        for c in self.COLOR_NAMES}

    def _init_objects(self, rng):
        x, y = rng.uniform(*self.BLOCK_X), rng.uniform(*self.BLOCK_Y)
        self.block.set_pose(sapien.Pose([x, y, self.BLOCK_HALF]))
        perm = rng.permutation(4)
        self.target_xy = {}
        for c, k in zip(self.COLOR_NAMES, perm):
            sx, sy = self.SIDES[k]
            self.target_xy[c] = np.array([x + sx * self.TARGET_OFFSET, y + sy * self.TARGET_OFFSET, 0.0])
            put_marker(self.targets[c], *self.target_xy[c][:2])
        self.color = self.COLOR_NAMES[int(rng.randint(4))]

    def instruction_fields(self):
        return {"color": self.color}

    @property
    def goal(self) -> np.ndarray:
        return self.target_xy[self.color]

    def _success(self):
        p = np3(self.block.pose.p)
        return in_square(p, self.goal, self.TARGET_HALF) and on_table(self.block, self.BLOCK_HALF)


def _phases(env):
    env = env.unwrapped if hasattr(env, "unwrapped") else env
    return ("approach", "approach", push_phase(env.goal - np3(env.block.pose.p)))


def _phase_checks(env):
    env = env.unwrapped if hasattr(env, "unwrapped") else env
    from ..experts.parts_surface import PUSH_HOVER

    def start():
        return push_start(np3(env.block.pose.p), env.goal, env.BLOCK_HALF)

    return [
        lambda e: tcp_near(env, start() + [0, 0, PUSH_HOVER]),
        lambda e: tcp_near(env, start()),
        lambda e: env._success(),
    ]


TASK = register_task(MSTask(
    sim_task="SlideBlockToColorTarget-v1",
    env_id="SlideBlockToColorTarget-v1",
    instruction="slide the block to the {color} target",
    variations=(
        "push the red block onto the {color} square",
        "slide the cube across the table until it sits on the {color} target",
        "move the block onto the {color} square without lifting it",
    ),
    expert=expert,
    phases=_phases,
    phase_objects=("block", "block", "block"),
    phase_checks=_phase_checks,
))

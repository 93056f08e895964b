"""PushCube and PullCube: slide a cube across the table onto a red-and-white target.

**Task Description**
PushCube: the Panda pushes a 4 cm cube forward (away from its base, +x) onto a target
disc. PullCube: it reaches beyond the cube and pulls it back toward its base (-x). The
targets are visible red/white discs (PushCube's source shows how to hide the disc, but
does not). ``PullCube-v1`` is used unchanged. ``LexiPushCube-v1`` is ``PushCube-v1`` with
the whole layout moved 0.15 m toward the robot: in the built-in layout the far third of
the target disc lies beyond x = 0.287 m, where the front camera's view of the table ends,
so no point cloud held it (``coverage.object_coverage``: 79% of the disc in view at
worst); moved, the disc is whole in view and the cube stays within reach.

**Randomizations**
- the cube's xy position is uniform in [-0.1, 0.1]^2 (pull) or [-0.25, -0.05] x
  [-0.1, 0.1] (push), on the table, yaw fixed
- the target's centre is the cube's xy + [0.2, 0] (push) or - [0.2, 0] (pull)

**Success Conditions**
- the cube's xy is within the target's radius (0.1 m) of its centre (PushCube also
  requires the cube to be on the table)

**Atomic-Action Sequence**
PushCube: approach (cube, hover behind it; the gripper closes) -> approach (cube, down
beside it) -> push (cube, onto the target)
PullCube: approach (cube, hover beyond it; the gripper closes) -> approach (cube, down
beside it) -> pull (cube, onto the target)
"""

from __future__ import annotations

import torch
from mani_skill.envs.tasks.tabletop.push_cube import PushCubeEnv
from mani_skill.utils.registration import register_env
from mani_skill.utils.structs.pose import Pose

from ..experts.push_cube import pull_expert, push_expert
from .base import MSTask, register_task
from .parts_builtins import pull_cube_checks, push_cube_checks

#: How far (metres, along x) LexiPushCube moves PushCube's cube and target toward the robot.
PUSH_LAYOUT_SHIFT_X = -0.15


def move_along_x(actors, env_idx: torch.Tensor, dx: torch.Tensor | float) -> None:
    """Move ManiSkill actors by ``dx`` metres along x in the sub-scenes ``env_idx``.

    Called at the end of ``_initialize_episode(env_idx, ...)``; ``dx`` is a float or one
    value per entry of ``env_idx``. ``set_pose`` there takes one pose per sub-scene being
    initialized, so only those rows are read and written (a partial reset on the GPU).
    """
    for actor in actors:
        pose = actor.pose
        p, q = pose.p[env_idx], pose.q[env_idx]
        shift = torch.zeros_like(p)
        shift[..., 0] = dx if not isinstance(dx, torch.Tensor) else dx.to(p)
        actor.set_pose(Pose.create_from_pq(p=p + shift, q=q))


@register_env("LexiPushCube-v1", max_episode_steps=50)
class LexiPushCubeEnv(PushCubeEnv):
    """PushCube-v1 with the cube and its target moved toward the robot, into the cameras' view."""

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        super()._initialize_episode(env_idx, options)
        move_along_x((self.obj, self.goal_region), env_idx, PUSH_LAYOUT_SHIFT_X)


PUSH = register_task(MSTask(
    sim_task="PushCube-v1",
    env_id="LexiPushCube-v1",
    instruction="push the cube onto the red and white target",
    variations=(
        "slide the block forward onto the target",
        "push the cube away from you until it sits on the target",
        "move the cube onto the red target by pushing it",
    ),
    expert=push_expert,
    phases=("approach", "approach", "push"),
    phase_objects=("cube", "cube", "cube"),
    phase_checks=push_cube_checks,
))

PULL = register_task(MSTask(
    sim_task="PullCube-v1",
    env_id="PullCube-v1",
    instruction="pull the cube back onto the red and white target",
    variations=(
        "drag the block toward you onto the target",
        "pull the cube toward the robot until it sits on the target",
        "bring the cube back onto the red target",
    ),
    expert=pull_expert,
    phases=("approach", "approach", "pull"),
    phase_objects=("cube", "cube", "cube"),
    phase_checks=pull_cube_checks,
))

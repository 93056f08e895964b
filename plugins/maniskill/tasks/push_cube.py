"""PushCube and PullCube: slide a cube across the table onto a red-and-white target.

**Task Description**
PushCube: the Panda pushes a 4 cm cube forward (away from its base, +x) onto a target
disc. PullCube: it reaches beyond the cube and pulls it back toward its base (-x). The
targets are visible red/white discs, so the built-in ``PushCube-v1`` and ``PullCube-v1``
are used unchanged (PushCube's source shows how to hide the disc, but does not).

**Randomizations**
- the cube's xy position is uniform in [-0.1, 0.1]^2, on the table, yaw fixed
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

from ..experts.push_cube import pull_expert, push_expert
from .base import MSTask, register_task
from .parts_builtins import pull_cube_checks, push_cube_checks

PUSH = register_task(MSTask(
    sim_task="PushCube-v1",
    env_id="PushCube-v1",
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

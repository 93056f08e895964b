"""StackCube: stack the red cube on top of the green cube.

**Task Description**
The Panda picks up a red 4 cm cube (``cubeA``) and stacks it on a green one (``cubeB``).
Both cubes are visible, so the built-in ``StackCube-v1`` is used unchanged.

**Randomizations**
- both cubes' xy positions are sampled in [-0.1, 0.1]^2 at least 5.7 cm apart, their
  yaws uniform

**Success Conditions**
- the red cube rests on the green one (xy within the cube's half-diagonal + 5 mm, height
  within 5 mm of one cube), is static, and is not grasped

**Atomic-Action Sequence**
approach (red cube) -> grasp (red cube) -> lift (red cube) -> transfer (red cube, over
the green cube) -> place (on the green cube)
"""

from __future__ import annotations

from ..experts.stack_cube import expert
from .base import MSTask, register_task
from .parts_builtins import stack_cube_checks

TASK = register_task(MSTask(
    sim_task="StackCube-v1",
    env_id="StackCube-v1",
    instruction="stack the red cube on top of the green cube",
    variations=(
        "put the red block on the green block",
        "place the red cube onto the green one",
        "pick up the red cube and set it on the green cube",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "place"),
    phase_objects=("red cube", "red cube", "red cube", "red cube", "green cube"),
    phase_checks=stack_cube_checks,
))

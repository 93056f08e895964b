"""StackPyramid: build a three-cube pyramid.

**Task Description**
Three 4 cm cubes (red ``cubeA``, green ``cubeB``, blue ``cubeC``) lie on the table. The
Panda puts the red cube next to the green one and the blue cube on top of both. All
cubes are visible, so the built-in ``StackPyramid-v1`` is used unchanged.

**Randomizations**
- the three cubes' xy positions are sampled in [-0.1, 0.1] x [-0.2, 0.2] without
  overlap, their yaws uniform

**Success Conditions**
- the red and green cubes are next to each other (xy within 2 x half-diagonal + 5 mm),
  the blue cube is on top of both (the same xy bound and higher by more than 2 cm), and
  every cube is static and not grasped

**Atomic-Action Sequence**
approach (red cube) -> grasp (red cube) -> lift (red cube) -> transfer (red cube) ->
place (next to the green cube) -> approach (blue cube) -> grasp (blue cube) -> lift
(blue cube) -> transfer (blue cube) -> place (on the red and green cubes)
"""

from __future__ import annotations

from ..experts.stack_pyramid import expert
from .base import MSTask, register_task
from .parts_builtins import stack_pyramid_checks

TASK = register_task(MSTask(
    sim_task="StackPyramid-v1",
    env_id="StackPyramid-v1",
    instruction="put the red cube next to the green cube, then stack the blue cube on top of both",
    variations=(
        "build a pyramid: red and green cubes side by side, blue cube on top",
        "place the red block beside the green block and the blue block across them",
        "stack the three cubes into a pyramid with the blue one on top",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "place",
            "approach", "grasp", "lift", "transfer", "place"),
    phase_objects=("red cube", "red cube", "red cube", "red cube", "table",
                   "blue cube", "blue cube", "blue cube", "blue cube", "red and green cubes"),
    phase_checks=stack_pyramid_checks,
))

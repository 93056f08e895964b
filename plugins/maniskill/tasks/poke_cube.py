"""PokeCube: use a peg to poke a cube onto a target.

**Task Description**
A blue peg (24 cm long) lies on the table with a red cube ahead of it; the Panda grasps
the peg and pushes the cube with the peg's head onto a red/white target. The target
disc is visible, so the built-in ``PokeCube-v1`` is used unchanged.

**Randomizations**
- the peg's xy position is uniform in [-0.1, 0.1]^2, along +x
- the cube is 0.22 m ahead of the peg's centre in x, its y uniform in [-0.1, 0.1], its
  yaw in +-30 degrees
- the target's centre is 0.1 m ahead of the cube in x

**Success Conditions**
- the cube's xy is within the target's radius (5 cm) of its centre and the robot is
  static

**Atomic-Action Sequence**
approach (peg) -> grasp (peg) -> lift (peg) -> transfer (peg, above and behind the cube)
-> transfer (peg, lowered behind the cube) -> push (cube, with the peg, onto the target)
"""

from __future__ import annotations

from ..experts.poke_cube import expert
from .base import MSTask, register_task
from .parts_builtins import poke_cube_checks

TASK = register_task(MSTask(
    sim_task="PokeCube-v1",
    env_id="PokeCube-v1",
    instruction="use the peg to push the red cube onto the target",
    variations=(
        "pick up the blue stick and poke the cube onto the red and white target",
        "grab the peg and shove the cube forward onto the target with it",
        "push the cube to the target using the peg as a tool",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "transfer", "push"),
    phase_objects=("peg", "peg", "peg", "peg", "peg", "cube"),
    phase_checks=poke_cube_checks,
))

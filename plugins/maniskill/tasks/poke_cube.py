"""PokeCube: use a peg to poke a cube onto a target.

**Task Description**
A blue peg (24 cm long) lies on the table with a red cube ahead of it; the Panda grasps
the peg and pushes the cube with the peg's head onto a red/white target (a visible disc).
``LexiPokeCube-v1`` is ``PokeCube-v1`` with the layout moved toward the robot and its x
range narrowed: in the built-in one the target's centre lies at x 0.22 to 0.42 m, so on
most seeds part or all of the disc is beyond the crop (x <= 0.35) and the front camera's
view of the table (x <= 0.287), and no point cloud holds it (``coverage.object_coverage``
0 on some seeds). Moved, the peg's back end stays inside the crop (x >= -0.35) and the
disc's far edge in view.

**Randomizations**
- the peg's x position is uniform in [-0.23, -0.09] (the built-in [-0.1, 0.1] mapped
  linearly), its y in [-0.1, 0.1], along +x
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

import torch
from mani_skill.envs.tasks.tabletop.poke_cube import PokeCubeEnv
from mani_skill.utils.registration import register_env

from ..experts.poke_cube import expert
from .base import MSTask, register_task
from .parts_builtins import poke_cube_checks
from .push_cube import move_along_x

#: The peg centre's x range of LexiPokeCube (the built-in draws it in [-0.1, 0.1]).
PEG_X_RANGE = (-0.23, -0.09)


@register_env("LexiPokeCube-v1", max_episode_steps=50)
class LexiPokeCubeEnv(PokeCubeEnv):
    """PokeCube-v1 with the peg, the cube and the target moved toward the robot, into view."""

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        super()._initialize_episode(env_idx, options)
        lo, hi = PEG_X_RANGE
        x = self.peg.pose.p[env_idx, 0]  # uniform in [-0.1, 0.1]
        target = lo + (x + 0.1) / 0.2 * (hi - lo)
        move_along_x((self.peg, self.cube, self.goal_region), env_idx, target - x)


TASK = register_task(MSTask(
    sim_task="PokeCube-v1",
    env_id="LexiPokeCube-v1",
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

"""PickCube: pick up a red cube and hold it at a visible green goal.

**Task Description**
A simple task where the Panda grasps a red 4 cm cube and moves it to a goal position in
the air. ManiSkill's ``PickCube-v1`` marks the goal with a green sphere that is a *hidden*
object (it appears in no camera, depth map, segmentation or point cloud), so a policy
that sees only cameras cannot know where to go. ``LexiPickCube-v1`` is the same task with
the goal sphere left visible: it is kinematic and has no collision shape, so it changes
nothing physically (the cube passes through it); it only renders.

**Randomizations**
- the cube's xy position is uniform in [-0.05, 0.05]^2 on the table, its yaw uniform
- the goal's xy position is uniform in [-0.05, 0.05]^2, its height in [0.02, 0.32] m

**Success Conditions**
- the cube's centre is within ``goal_thresh`` (0.025 m) of the goal and the robot is
  static (joint velocities < 0.2)

**Atomic-Action Sequence**
approach (cube) -> grasp (cube) -> lift (cube) -> transfer (cube, to the goal)
"""

from __future__ import annotations

from mani_skill.envs.tasks.tabletop.pick_cube import PickCubeEnv
from mani_skill.utils.registration import register_env

from ..experts.pick_cube import expert
from .base import MSTask, register_task
from .parts_builtins import pick_cube_checks


@register_env("LexiPickCube-v1", max_episode_steps=50)
class LexiPickCubeEnv(PickCubeEnv):
    """PickCube-v1 with its goal sphere visible to the cameras."""

    def _load_scene(self, options: dict):
        super()._load_scene(options)
        # the parent hides the goal from every sensor; a vision-only policy needs to see it
        self._hidden_objects.remove(self.goal_site)


TASK = register_task(MSTask(
    sim_task="PickCube-v1",
    env_id="LexiPickCube-v1",
    instruction="pick up the red cube and move it to the green sphere",
    variations=(
        "grasp the red block and bring it to the green ball",
        "lift the cube and hold it at the green target",
        "move the red cube to where the green sphere is",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer"),
    phase_objects=("cube", "cube", "cube", "cube"),
    phase_checks=pick_cube_checks,
))

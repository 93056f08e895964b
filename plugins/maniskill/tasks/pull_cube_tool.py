"""PullCubeTool: use an L-shaped tool to pull an out-of-reach cube closer.

**Task Description**
A blue cube lies beyond the Panda's comfortable reach; a red L-shaped tool (a 20 cm
handle with a 5 cm hook) lies near the robot. The Panda grasps the tool, hooks it behind
the cube and drags the cube toward its base. The goal is defined relative to the robot
(within 0.6 m of its base), which the cameras see, so the built-in ``PullCubeTool-v1`` is
used unchanged.

**Randomizations**
- the tool's xy position is uniform in [-0.3, -0.1]^2, its orientation fixed
- the cube's x is uniform in [0.05, 0.25], y in [-0.25, 0.05], its yaw in +-30 degrees

**Success Conditions**
- the cube's xy is within 0.6 m of the robot base's xy

**Atomic-Action Sequence**
approach (tool) -> grasp (tool) -> lift (tool) -> transfer (tool, over the far side of the
cube) -> approach (cube, the hook lowered behind it) -> pull (cube, toward the robot);
if the cube is still too far (closed loop), once more: lift (tool) -> transfer (tool) ->
approach (cube) -> pull (cube)
"""

from __future__ import annotations

from ..experts.pull_cube_tool import expert
from .base import MSTask, register_task

TASK = register_task(MSTask(
    sim_task="PullCubeTool-v1",
    env_id="PullCubeTool-v1",
    instruction="use the L-shaped tool to pull the cube toward you",
    variations=(
        "grab the hook and drag the blue cube closer",
        "hook the far cube with the red tool and pull it back",
        "pick up the tool and use it to bring the cube within reach",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "approach", "pull"),
    phase_objects=("tool", "tool", "tool", "tool", "cube", "cube"),
))

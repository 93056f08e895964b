"""RollBall: roll a ball across the table onto a distant target (registered, refused).

**Task Description**
The Panda, standing at the far end of the table, must push a 3.5 cm ball so that it
rolls about 1.4 m onto a red/white target disc (visible) near the other end.

**Randomizations**
- the ball's x is uniform in [-0.4, 0.2], y in [0.5, 0.7]
- the target's x is uniform in [-0.4, 0.2], y in [-0.9, -0.7]

**Success Conditions**
- the ball's xy is within the target's radius (0.1 m) of its centre

**Atomic-Action Sequence**
approach (ball, behind it on the line to the target) -> push (ball, toward the target)

Why it is refused: the target lies about a metre beyond the arm's reach, so the ball
must be struck and left to roll; where it stops is set by the speed at contact, which a
keyframe (a target pose executed by a time-optimal motion planner) does not control. No
keyframe expert can reach the >= 90% bar this library requires, so the simulator
refuses the task rather than report a floor that is the expert's, not the policy's.
"""

from __future__ import annotations

from .base import MSTask, register_task

TASK = register_task(MSTask(
    sim_task="RollBall-v1",
    env_id="RollBall-v1",
    instruction="roll the ball onto the red and white target",
    variations=("push the ball so it rolls to the far target", "send the blue ball rolling onto the target"),
    unavailable=("no reliable keyframe expert: the ball must be struck to roll ~1 m beyond the arm's reach, "
                 "and a keyframe does not control the strike speed"),
    phases=("approach", "push"),
))

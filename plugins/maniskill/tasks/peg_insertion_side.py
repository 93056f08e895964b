"""PegInsertionSide: insert a peg sideways into the hole of a box.

**Task Description**
The Panda picks up an orange-white peg and inserts its orange end horizontally into a
hole through a box lying on the table. The box and hole are visible, so the built-in
``PegInsertionSide-v1`` is used, with the plain ``panda`` (ManiSkill lists only
``panda_wristcam`` for it, whose camera mesh is slow to render on software Vulkan; the
simulator mounts its own wrist camera on the hand).

**Randomizations**
- peg half length in [0.085, 0.125] m (the box's half length is the same), peg radius in
  [0.015, 0.025] m, the hole 3 mm wider (the scene is rebuilt at every reset)
- the peg and the box lie flat with random xy positions and yaws

**Success Conditions**
- the peg's head is inside the hole's cross-section and at most 1.5 cm short of the
  box's centre along the hole

Left out: the expert (kept, for work on it) succeeds on too few seeds, so the task is
registered with ``unavailable`` and the simulator refuses it; see docs/maniskill-tasks.md.

**Atomic-Action Sequence**
approach (peg) -> grasp (peg) -> lift (peg) -> transfer (peg, in front of the hole) ->
pose-adjust (peg, up to three closed-loop corrections) -> insert (into the box)
"""

from __future__ import annotations

from ..experts.peg_insertion_side import expert
from .base import MSTask, register_task

#: Why the simulator refuses the task: its expert is below the library's 90% bar.
UNAVAILABLE = ("scripted expert below the 90% bar (measured 39/50 seeds): the peg jams at "
               "the hole's 3 mm clearance when the closed-loop alignment has not converged; see "
               "docs/maniskill-tasks.md")

TASK = register_task(MSTask(
    sim_task="PegInsertionSide-v1",
    env_id="PegInsertionSide-v1",
    instruction="insert the orange end of the peg into the hole in the box",
    variations=(
        "pick up the peg and push it sideways into the box's hole",
        "put the peg into the hole on the side of the box",
        "slide the peg's orange end into the box",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "pose-adjust", "insert"),
    phase_objects=("peg", "peg", "peg", "peg", "peg", "box"),
    unavailable=UNAVAILABLE,
))

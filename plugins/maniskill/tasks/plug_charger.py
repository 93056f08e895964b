"""PlugCharger: plug a two-pin charger into a receptacle on the wall.

**Task Description**
The Panda picks up a small charger (a 4 x 3 x 2.4 cm base with two pins) and plugs its
pins into a receptacle standing on the table (0.5 mm clearance a side). Everything is
visible, so the built-in ``PlugCharger-v1`` is used, with the plain ``panda`` (ManiSkill
lists only ``panda_wristcam``, whose camera mesh is slow to render on software Vulkan).

**Randomizations**
- the charger's xy position and yaw on the table
- the receptacle's xy position and yaw

**Success Conditions**
- the charger is within 5 mm and 0.2 rad of its fully plugged pose

Left out: the expert (kept, for work on it) succeeds on too few seeds, so the task is
registered with ``unavailable`` and the simulator refuses it; see docs/maniskill-tasks.md.

**Atomic-Action Sequence**
approach (charger) -> grasp (charger) -> lift (charger) -> transfer (charger, in front of
the receptacle) -> pose-adjust (charger, up to three closed-loop corrections) -> insert
(into the receptacle)
"""

from __future__ import annotations

from ..experts.plug_charger import expert
from .base import MSTask, register_task

#: Why the simulator refuses the task: its expert is below the library's 90% bar.
UNAVAILABLE = ("scripted expert below the 90% bar (measured 70% over 10 seeds): the pins' 0.5 mm clearance "
               "is finer than the position-controlled arm's settling error during the push; see "
               "docs/maniskill-tasks.md")

TASK = register_task(MSTask(
    sim_task="PlugCharger-v1",
    env_id="PlugCharger-v1",
    instruction="plug the charger into the receptacle",
    variations=(
        "pick up the charger and insert its pins into the socket",
        "push the charger's prongs into the wall outlet",
        "connect the charger to the receptacle",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "pose-adjust", "insert"),
    phase_objects=("charger", "charger", "charger", "charger", "charger", "receptacle"),
    unavailable=UNAVAILABLE,
))

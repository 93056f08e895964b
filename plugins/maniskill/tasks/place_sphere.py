"""PlaceSphere: put a small blue sphere into a shallow square bin.

**Task Description**
The Panda picks up a 2 cm-radius sphere and places it in a kinematic bin whose inner
square is exactly the sphere's diameter. The bin is visible, so the built-in
``PlaceSphere-v1`` is used unchanged.

**Randomizations**
- the sphere's x is uniform in [-0.1, -0.05], y in [-0.1, 0.1], on the table
- the bin's x is uniform in [0, 0.1], y in [-0.1, 0.1], axis-aligned

**Success Conditions**
- the sphere's centre is within 5 mm (xy) of the bin's centre and rests on its floor
  (height within 5 mm), the sphere is static and not grasped

**Atomic-Action Sequence**
approach (sphere) -> grasp (sphere) -> lift (sphere) -> transfer (sphere, over the bin)
-> place (in the bin)
"""

from __future__ import annotations

from ..experts.place_sphere import expert
from .base import MSTask, register_task
from .parts_builtins import place_sphere_checks

TASK = register_task(MSTask(
    sim_task="PlaceSphere-v1",
    env_id="PlaceSphere-v1",
    instruction="place the blue sphere into the bin",
    variations=(
        "put the ball in the small square bin",
        "pick up the sphere and drop it into the bin",
        "move the blue ball into the tray",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "place"),
    phase_objects=("sphere", "sphere", "sphere", "sphere", "bin"),
    phase_checks=place_sphere_checks,
))

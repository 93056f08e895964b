"""LiftPegUpright: stand a peg that lies on the table upright.

**Task Description**
A two-coloured peg (24 cm long, 5 cm square) lies on the table along the world x axis;
the Panda must stand it on one of its ends. The goal is an orientation, visible from the
peg itself, so the built-in ``LiftPegUpright-v1`` is used unchanged.

**Randomizations**
- the peg's xy position is uniform in [-0.1, 0.1]^2, lying along x

**Success Conditions**
- the peg is upright (its long axis within 0.08 rad of vertical) and its centre is within
  5 mm of its half length (0.12 m) above the table, i.e. it stands on the table

**Atomic-Action Sequence**
approach (peg) -> grasp (peg) -> lift (peg) -> rotate (peg, a quarter turn of the wrist,
which also carries it toward the robot) -> place (peg, on its end)
"""

from __future__ import annotations

from ..experts.lift_peg_upright import expert
from .base import MSTask, register_task
from .parts_builtins import lift_peg_upright_checks

TASK = register_task(MSTask(
    sim_task="LiftPegUpright-v1",
    env_id="LiftPegUpright-v1",
    instruction="stand the peg upright on the table",
    variations=(
        "pick up the lying peg and set it on its end",
        "make the peg stand vertically",
        "turn the peg upright and put it down",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "rotate", "place"),
    phase_objects=("peg", "peg", "peg", "peg", "peg"),
    phase_checks=lift_peg_upright_checks,
))

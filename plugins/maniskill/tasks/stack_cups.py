"""StackCups: nest the other two cups into the cup of the named colour.

**Task Description**
Counterpart of RLBench's ``stack_cups``: three hollow cups (a floor and a ring of twelve
box walls) of three distinct colours stand on the table. The instruction names the
colour of the base cup; the Panda picks the middle-sized cup around its body from
above, lowers it into the base cup, then picks the smallest cup and lowers it into the
middle one, so that the three stand nested.

Deviation from RLBench: RLBench's three cups are the same tapered cup, which nests in
itself; cups made of straight box walls cannot, so here they have three sizes (9.2, 6 and
3.6 cm wide, 4, 7 and 9.5 cm tall: 1 cm and 7 mm of play around a nested cup, since the
arm settles up to about 6 mm off a commanded pose) and the named cup is always the
largest (the base), which stands fixed (RLBench's base cup is never moved either).
Each held cup is taller than the one it goes into, so the fingers, around its upper
part, stay above the rim below. The sizes are visible to the cameras, and the
instruction names the base by its colour as RLBench does.

**Randomizations**
- the three cups' colours: three distinct colours of ``CUP_COLORS`` (12)
- their xy positions: uniform in x [-0.1, 0.15], y [-0.2, 0.2], at least 14 cm apart;
  their yaw uniform

**Success Conditions**
- the middle cup stands in the base cup (upright, released, its axis within 1.2 cm of the
  base's, its bottom within 1 cm of the base's floor) and the small cup stands in the
  middle cup the same way

**Atomic-Action Sequence**
approach (middle cup) -> grasp -> lift -> transfer (over the base cup) -> place (into it)
-> approach (the open hand up off it) -> approach (small cup) -> grasp -> lift ->
transfer (over the middle cup) -> place (into it)
"""

from __future__ import annotations

import numpy as np
from mani_skill.utils.registration import register_env

from ..experts.parts_transport import pregrasp_point
from ..experts.stack_cups import expert, grasp_center, retreated, seat
from .base import MSTask, register_task
from .parts_transport import (CUP_COLORS, carried_over, cup_shapes, held, lifted, resting_at,
                              sample_positions, set_color, set_friction, tcp_near)
from .scene import LexiTableEnv, build_actor, set_pose, yaw_quat


@register_env("StackCups-v1", max_episode_steps=400)
class StackCupsEnv(LexiTableEnv):
    #: (outer radius, height) of the base, middle and small cups
    SIZES = ((0.046, 0.04), (0.03, 0.07), (0.018, 0.095))
    WALL = 0.005
    FLOOR = 0.006
    XY_LOW = (-0.1, -0.2)
    XY_HIGH = (0.15, 0.2)
    MIN_DIST = 0.14
    #: how far a nested cup's axis may be from the one below
    NEST_TOL = 0.012

    def _load_objects(self, options):
        # the base cup is static: RLBench's base cup is never moved, and a light cup
        # dragged by a descending one would tip over
        self.cups = []
        for i, (r, h) in enumerate(self.SIZES):
            shapes = cup_shapes(radius=r, height=h, wall=self.WALL, floor=self.FLOOR)
            body = "static" if i == 0 else "dynamic"
            self.cups.append(set_friction(build_actor(self.scene, f"cup_{i}", shapes, body_type=body)))

    def _init_objects(self, rng):
        idx = [int(i) for i in rng.permutation(len(CUP_COLORS))[:3]]
        self.colors = [CUP_COLORS[i] for i in idx]
        for cup, c in zip(self.cups, self.colors):
            set_color(cup, c)
        xy = sample_positions(rng, 3, self.XY_LOW, self.XY_HIGH, self.MIN_DIST)
        for cup, p in zip(self.cups, xy):
            set_pose(cup, [p[0], p[1], 0.0], yaw_quat(rng.uniform(-np.pi, np.pi)))

    def instruction_fields(self):
        return {"color": self.colors[0]}

    def nested(self, k: int) -> bool:
        """Cup ``k`` (1 or 2) stands released and upright in cup ``k - 1``."""
        return resting_at(self, self.cups[k], lambda e: seat(e, k), xy_tol=self.NEST_TOL, z_tol=0.01)

    def _success(self):
        return self.nested(1) and self.nested(2)


def _phase_checks(env):
    env = env.unwrapped
    checks = []
    for k in (1, 2):
        cup = env.cups[k]
        if k == 2:
            checks.append(lambda e: retreated(e, 1))
        checks += [
            lambda e, c=cup, k=k: tcp_near(e, lambda e2: pregrasp_point(grasp_center(e2, k)), 0.03, (c,)),
            lambda e, c=cup: held(e, c),
            lambda e, c=cup: lifted(e, c, 0.0),
            lambda e, c=cup, k=k: carried_over(e, c, lambda e2: seat(e2, k), tol=0.02,
                                                 min_height=env.SIZES[k - 1][1]),
            lambda e, k=k: e.nested(k),
        ]
    return checks


PHASES = ("approach", "grasp", "lift", "transfer", "place")

TASK = register_task(MSTask(
    sim_task="StackCups-v1",
    env_id="StackCups-v1",
    instruction="stack the other cups on top of the {color} cup",
    variations=(
        "nest the two smaller cups inside the {color} cup",
        "put the other cups into the {color} cup, one inside the other",
        "stack the cups in the {color} one",
    ),
    expert=expert,
    phases=PHASES + ("approach",) + PHASES,
    phase_objects=("middle cup",) * 4 + ("base cup", "middle cup") + ("small cup",) * 4 + ("middle cup",),
    phase_checks=_phase_checks,
))

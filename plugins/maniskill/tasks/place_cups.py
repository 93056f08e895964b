"""PlaceCups: hang 1-3 cups on the cup holder's pegs by their handles.

**Task Description**
One to three handled cups (hollow cups of twelve box walls with a rectangular handle
loop, as hang_mug_on_rack's mug) stand on the table; a cup holder (a base plate with
three posts in a row, each with one horizontal peg ending in a small stopper, the pegs
rising in a staircase away from the cups) stands beside them. The Panda hangs each cup
on a free peg by its handle: per cup it grasps the cup around its body from above, lifts
it to the peg's height, brings the handle's opening in line with the peg just beyond its
tip, slides it on and lets go.

**Randomizations**
- how many cups (1, 2 or 3; the instruction names the number); unused cups are put away
  off the table, out of the cameras' view
- which side (left or right) the holder stands on; the cups are on the other side
- the holder's xy position uniform in x [-0.12, -0.04], |y| of its lowest peg in
  [0.09, 0.12] (the pegs point away from the robot, +x, at heights 0.15, 0.23 and
  0.31 m, each 7 cm further from the cups than the one below; the holder is mirrored
  for the other side, the unused mirror image is put away off the table)
- the cups' xy positions uniform in x [-0.1, 0.12], |y| in [0.06, 0.25] on their side,
  at least 13 cm apart, each cup's yaw uniform

**Success Conditions**
- every one of the n cups is released, off the table (bottom above 2 cm) and hangs on a
  peg of its own: its handle opening's centre within 2.5 cm of that peg's axis and
  between the peg's root and tip

**Atomic-Action Sequence**
approach (cup) -> grasp (cup) -> lift (cup) -> transfer (cup, beside a peg tip) ->
hang (cup holder), the pegs filled from the lowest up, then for each further cup
approach (the open hand rising off the hung cup) -> approach -> grasp -> lift ->
transfer -> hang
"""

from __future__ import annotations

import numpy as np
from mani_skill.utils.registration import register_env

from ..experts.parts_transport import pregrasp_point
from ..experts.place_cups import expert, grasp_center, hole_center, tip_target
from .base import MSTask, register_task
from .parts_transport import cup_shapes, held, lifted, p_of, randint, sample_positions, set_friction, tcp_near, \
    tcp_p
from .scene import LexiTableEnv, box, build_actor, set_pose, yaw_quat

PHASES = ("approach", "grasp", "lift", "transfer", "hang")


@register_env("PlaceCups-v1", max_episode_steps=900)
class PlaceCupsEnv(LexiTableEnv):
    N_CUPS = 3
    CUP_RADIUS = 0.03
    CUP_HEIGHT = 0.09
    CUP_COLOR = "azure"
    POST_HALF = 0.01
    PEG_HEIGHTS = (0.15, 0.23, 0.31)
    #: Each higher peg stands this much further from the cups (y), so the hand hanging a
    #: cup on a lower peg stays clear of the pegs above.
    PEG_STEP_Y = 0.07
    PEG_HALF = 0.005
    PEG_LENGTH = 0.12
    STOPPER_HALF_Z = 0.008
    HOLDER_X = (-0.12, -0.04)
    HOLDER_ABS_Y = (0.09, 0.12)
    CUP_X = (-0.1, 0.12)
    CUP_ABS_Y = (0.06, 0.25)
    MIN_DIST = 0.13
    #: Where unused cups are put (off the table, out of view).
    AWAY = (1.5, 1.5)

    def _load_objects(self, options: dict) -> None:
        self.cups = [set_friction(build_actor(self.scene, f"cup_{i}", cup_shapes(
            self.CUP_RADIUS, self.CUP_HEIGHT, color=self.CUP_COLOR, handle=True))) for i in range(self.N_CUPS)]
        self.holders = [self._build_holder(+1.0), self._build_holder(-1.0)]

    def _build_holder(self, side: float):
        """A holder whose pegs step away from the cups (towards ``side`` in y) as they rise."""
        ph, L, dy = self.POST_HALF, self.PEG_LENGTH, self.PEG_STEP_Y
        n = len(self.PEG_HEIGHTS)
        span = dy * (n - 1)
        shapes = [box((0.05, span / 2 + 0.04, 0.005), (0, side * span / 2, 0.005), "wood")]
        for k, zp in enumerate(self.PEG_HEIGHTS):
            y = side * dy * k
            top = zp + 0.03
            shapes += [
                box((ph, ph, top / 2), (0, y, top / 2), "wood"),
                box((L / 2, self.PEG_HALF, self.PEG_HALF), (ph + L / 2, y, zp), "wood"),
                box((0.003, self.PEG_HALF, self.STOPPER_HALF_Z),
                    (ph + L - 0.003, y, zp + self.STOPPER_HALF_Z - 0.005), "wood"),
            ]
        return build_actor(self.scene, "cup_holder_" + ("left" if side > 0 else "right"), shapes,
                           body_type="static")

    def _init_objects(self, rng) -> None:
        self.n = 1 + randint(rng, self.N_CUPS)
        side = 1.0 if rng.uniform() < 0.5 else -1.0
        self.side = side
        self.holder = self.holders[0] if side > 0 else self.holders[1]
        set_pose(self.holder, [rng.uniform(*self.HOLDER_X), side * rng.uniform(*self.HOLDER_ABS_Y), 0.0])
        spare = self.holders[1] if side > 0 else self.holders[0]
        set_pose(spare, [self.AWAY[0], -self.AWAY[1], 0.0])
        xy = sample_positions(rng, self.n, (self.CUP_X[0], self.CUP_ABS_Y[0]), (self.CUP_X[1], self.CUP_ABS_Y[1]),
                              self.MIN_DIST)
        for i, cup in enumerate(self.cups):
            if i < self.n:
                set_pose(cup, [xy[i, 0], -side * xy[i, 1], 0.0], yaw_quat(rng.uniform(-np.pi, np.pi)))
            else:
                set_pose(cup, [self.AWAY[0] + 0.2 * i, self.AWAY[1], 0.0])

    def instruction_fields(self) -> dict[str, str]:
        return {"n": str(self.n)}

    def peg_root(self, k: int) -> np.ndarray:
        return p_of(self.holder) + np.array([self.POST_HALF, self.side * self.PEG_STEP_Y * k, self.PEG_HEIGHTS[k]])

    def on_peg(self, cup, k: int) -> bool:
        """``cup`` is released, off the table, its handle opening around peg ``k``."""
        d = hole_center(self, cup) - self.peg_root(k)
        # the contact query (held) last: it costs ~50x the geometry and rarely decides
        return (p_of(cup)[2] > 0.02 and np.hypot(d[1], d[2]) < 0.025
                and 0.0 < d[0] < self.PEG_LENGTH - 0.006 and not held(self, cup))

    def hung(self) -> int:
        """How many of the n cups hang on pegs of their own."""
        used: set[int] = set()
        for cup in self.cups[:self.n]:
            for k in range(len(self.PEG_HEIGHTS)):
                if k not in used and self.on_peg(cup, k):
                    used.add(k)
                    break
        return len(used)

    def _success(self) -> bool:
        return self.hung() >= self.n


def phases(env) -> tuple[str, ...]:
    return PHASES + (("approach",) + PHASES) * (env.n - 1)


def _retreated(e, k: int) -> bool:
    """The open hand holds no cup and has risen above peg ``k``'s hung cup."""
    return not any(held(e, c) for c in e.cups) and tcp_p(e)[2] > e.PEG_HEIGHTS[k] + 0.04


def _phase_checks(env):
    checks = []
    for k in range(env.n):
        cup = env.cups[k]
        if k:
            checks.append(lambda e, k=k: _retreated(e, k - 1))
        checks += [
            lambda e, c=cup: tcp_near(e, lambda e2: pregrasp_point(grasp_center(e2, c)), 0.03, (c,)),
            lambda e, c=cup: held(e, c),
            lambda e, c=cup: lifted(e, c, 0.0, 0.03),
            lambda e, c=cup, k=k: held(e, c) and np.linalg.norm(hole_center(e, c) - tip_target(e, k)) < 0.03,
            lambda e, c=cup, k=k: e.on_peg(c, k),
        ]
    return checks


TASK = register_task(MSTask(
    sim_task="PlaceCups-v1",
    env_id="PlaceCups-v1",
    instruction="place {n} cups on the cup holder",
    variations=(
        "hang {n} cups on the pegs of the cup holder",
        "put {n} mugs on the mug tree by their handles",
        "pick up {n} cups and hang them on the holder",
    ),
    expert=expert,
    phases=phases,
    # the longest episode (3 cups)
    phase_objects=("cup",) * 4 + ("cup_holder",) + (("cup",) * 5 + ("cup_holder",)) * 2,
    phase_checks=_phase_checks,
))

"""InsertOntoSquarePeg: put the square ring onto the peg of the named colour.

**Task Description**
RLBench's ``insert_onto_square_peg``: a square ring lies on the table next to a base
carrying three square pegs (spokes) of different colours; the Panda picks up the ring
and slides it down onto the peg the instruction names. The ring is four boxes around a
6 cm square gap with a grip tab sticking out of one side (the Panda grasps the tab: a
finger inside the ring would fill the ring-peg clearance); the pegs are 4.4 cm square,
so the ring fits only when its yaw is within about 20 degrees of the peg's (modulo 90):
the expert aligns it over the peg before lowering it.

**Randomizations**
- the pegs' three colours are drawn without repetition from eight RLBench colours, and
  which of the three is the target is uniform (RLBench's variations: the target colour)
- the base's centre is uniform in x [-0.04, 0.06], y [-0.12, -0.08], its yaw in
  [-0.3, 0.3] rad; the ring's centre in x [-0.08, 0.04], y [0.16, 0.21], its yaw uniform

**Success Conditions**
- the ring's centre is within 1.2 cm (horizontally) of the target peg's axis and below
  the peg's top by at least the ring's half height (the peg passes through the ring),
  and the ring is not grasped

**Atomic-Action Sequence**
approach (ring, above its tab) -> grasp (ring) -> lift (ring) -> transfer (ring, over
the target peg) -> pose-adjust (ring: yaw turned to the peg's, centred on its axis) ->
insert (peg: the ring is lowered down the peg and released)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.insert_onto_square_peg import expert
from . import parts_insertion as parts
from .base import MSTask, register_task
from .scene import LexiTableEnv, box, build_actor, set_pose, yaw_quat

PEG_COLORS = ("red", "lime", "blue", "yellow", "cyan", "magenta", "orange", "purple")


@register_env("InsertOntoSquarePeg-v1", max_episode_steps=200)
class InsertOntoSquarePegEnv(LexiTableEnv):
    """A square ring with a grip tab and a base with three coloured square pegs."""

    RING_INNER = 0.030  # half size of the ring's gap
    RING_WALL = 0.016
    RING_HALF_H = 0.015
    TAB_HALF = (0.02, 0.009)  # half length (outward), half width
    PEG_HALF = 0.022
    PEG_HALF_H = 0.04
    PEG_SPACING = 0.12  # the tab (and the fingers on it) fit between two pegs
    BASE_HALF = (0.05, 0.155, 0.01)
    BASE_XY = ((-0.04, 0.06), (-0.12, -0.08))
    BASE_YAW = 0.3
    RING_XY = ((-0.08, 0.04), (0.16, 0.21))
    RING_MASS = 0.05  # kg

    def _load_objects(self, options: dict):
        shapes = parts.frame_shapes(self.RING_INNER, self.RING_INNER, self.RING_WALL, self.RING_HALF_H,
                                    color="silver")
        tab_x = self.RING_INNER + self.RING_WALL + self.TAB_HALF[0]
        shapes.append(box((self.TAB_HALF[0], self.TAB_HALF[1], self.RING_HALF_H), (tab_x, 0, 0), "silver"))
        self.ring = build_actor(self.scene, "ring", shapes,
                                initial_pose=sapien.Pose([0, 0.18, self.RING_HALF_H]))
        parts.set_friction(self.ring, 1.5)
        parts.set_mass(self.ring, self.RING_MASS)
        bx, by, bz = self.BASE_HALF
        base_shapes = [box(self.BASE_HALF, (0, 0, bz), "wood")]
        for k in (-1, 0, 1):
            base_shapes.append(box((self.PEG_HALF, self.PEG_HALF, self.PEG_HALF_H),
                                   (0, k * self.PEG_SPACING, 2 * bz + self.PEG_HALF_H), PEG_COLORS[k + 1]))
        self.base = build_actor(self.scene, "peg_base", base_shapes, body_type="kinematic",
                                initial_pose=sapien.Pose([0, -0.1, 0]))
        self.peg_colors = list(PEG_COLORS[:3])
        self.target = 0

    def _init_objects(self, rng: np.random.Generator):
        self.peg_colors = [PEG_COLORS[i] for i in rng.choice(len(PEG_COLORS), 3, replace=False)]
        self.target = int(rng.randint(3))
        parts.set_shape_colors(self.base, self.peg_colors, first=1)
        (x0, x1), (y0, y1) = self.BASE_XY
        set_pose(self.base, [rng.uniform(x0, x1), rng.uniform(y0, y1), 0.0],
                 yaw_quat(rng.uniform(-self.BASE_YAW, self.BASE_YAW)))
        (x0, x1), (y0, y1) = self.RING_XY
        set_pose(self.ring, [rng.uniform(x0, x1), rng.uniform(y0, y1), self.RING_HALF_H + 1e-4],
                 yaw_quat(rng.uniform(-np.pi, np.pi)))

    def instruction_fields(self) -> dict[str, str]:
        return {"color": self.peg_colors[self.target]}

    # ---- privileged geometry the expert and the phase predicates share
    def peg_top(self, k: int | None = None) -> np.ndarray:
        """World position of the centre of peg ``k``'s top face (the target's by default)."""
        k = self.target if k is None else k
        base = parts.pose1(self.base)
        local = [0.0, (k - 1) * self.PEG_SPACING, 2 * self.BASE_HALF[2] + 2 * self.PEG_HALF_H]
        return np.asarray((base * sapien.Pose(local)).p)

    def peg_yaw(self) -> float:
        return parts.yaw_of(parts.pose1(self.base).q)

    def base_top_z(self) -> float:
        return 2 * self.BASE_HALF[2]

    def grasp_point(self) -> np.ndarray:
        """World position of the tab's centre (where the expert grasps)."""
        tab_x = self.RING_INNER + self.RING_WALL + self.TAB_HALF[0]
        return np.asarray((parts.pose1(self.ring) * sapien.Pose([tab_x, 0, 0])).p)

    def ring_yaw_error(self) -> float:
        """The ring's yaw relative to the pegs', modulo the square's 90 degrees."""
        return parts.wrap(parts.yaw_of(parts.pose1(self.ring).q) - self.peg_yaw(), np.pi / 2)

    def ring_on_peg(self) -> bool:
        ring = parts.np1(self.ring.pose.p)
        top = self.peg_top()
        return (float(np.linalg.norm(ring[:2] - top[:2])) < 0.012
                and ring[2] < top[2] - self.RING_HALF_H
                and parts.tilt_of(parts.pose1(self.ring).q) < np.radians(25))

    def _success(self) -> bool:
        return self.ring_on_peg() and not parts.grasping(self, self.ring)


def _phase_checks(env):
    ring = lambda e: e.ring  # noqa: E731
    return [
        parts.approached(ring, lambda e: e.grasp_point(), dz=(0.02, 0.12)),
        parts.held(ring),
        parts.lifted(ring, lambda e: e.RING_HALF_H, margin=0.05),
        parts.carried_to(ring, lambda e: e.peg_top(), xy_tol=0.03, min_dz=0.01),
        parts.aligned(ring, lambda e: e.peg_top(), lambda e: e.ring_yaw_error(), xy_tol=0.006, min_dz=0.01),
        parts.released_and(ring, lambda e: e.ring_on_peg()),
    ]


TASK = register_task(MSTask(
    sim_task="InsertOntoSquarePeg-v1",
    env_id="InsertOntoSquarePeg-v1",
    instruction="put the ring on the {color} spoke",
    variations=(
        "slide the square ring onto the {color} peg",
        "place the ring around the {color} pole",
        "pick up the square ring and put it over the {color} spoke",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "pose-adjust", "insert"),
    phase_objects=("ring", "ring", "ring", "ring", "ring", "peg"),
    phase_checks=_phase_checks,
))

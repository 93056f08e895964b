"""InsertPegInHole: insert the peg into the matching hole of the block.

**Task Description**
An AtomAction extra in the spirit of RLBench's ``put_in_slot`` / peg-in-hole tasks: a
block on the table has a square and a round hole side by side (5 cm deep pockets made of
boxes: a plate with the two holes over a solid floor, the round one an octagon); a 10 cm
peg stands on the table, square or round. The Panda picks the peg up, carries it over the
matching hole, aligns it (re-centres it, and turns a square peg to the hole's yaw:
the square hole leaves 5 mm around the peg, so it fits only within about 15 degrees),
and pushes it down into the pocket.

**Randomizations**
- the peg's cross-section: square or round (the variation; it names the hole)
- the block's centre is uniform in x [0.0, 0.08], y [-0.13, -0.08], its yaw in
  [-0.4, 0.4] rad; the peg's centre in x [-0.1, 0.05], y [0.1, 0.2], its yaw uniform

**Success Conditions**
- the peg is upright (tilt < 12 degrees), its axis within 8 mm of the matching hole's
  centre, its bottom at least 2 cm below the block's top, and it is not grasped

**Atomic-Action Sequence**
approach (peg) -> grasp (peg) -> lift (peg) -> transfer (peg, over the hole) ->
pose-adjust (peg: turned to the hole's yaw, centred) -> insert (block: pushed down into
the hole and released)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.insert_peg_in_hole import expert
from . import parts_insertion as parts
from .base import MSTask, register_task
from .scene import UPRIGHT, LexiTableEnv, box, build_actor, cylinder, set_pose, yaw_quat

PEGS = ("square", "round")


@register_env("InsertPegInHole-v1", max_episode_steps=200)
class InsertPegInHoleEnv(LexiTableEnv):
    """A square or round peg and a block with a square and a round hole."""

    PEG_HALF = 0.015  # half width / radius
    PEG_HALF_H = 0.05
    PEG_MASS = 0.06
    CLEARANCE = 0.005
    BLOCK_HALF = (0.05, 0.1)
    BLOCK_TOP = 0.06
    FLOOR = 0.01  # the pockets' floor height
    HOLE_Y = (-0.05, 0.05)  # square, round (block frame)
    BLOCK_XY = ((0.0, 0.08), (-0.13, -0.08))
    BLOCK_YAW = 0.4
    PEG_XY = ((-0.1, 0.05), (0.1, 0.2))

    def _load_objects(self, options: dict):
        h = self.PEG_HALF_H
        self.pegs = {
            "square": build_actor(self.scene, "square_peg", [box((self.PEG_HALF, self.PEG_HALF, h), color="orange")],
                                  initial_pose=sapien.Pose([0, 0.15, h])),
            "round": build_actor(self.scene, "round_peg", [cylinder(self.PEG_HALF, h, color="cyan", q=UPRIGHT)],
                                 initial_pose=sapien.Pose([0, 0.3, h])),
        }
        for a in self.pegs.values():
            parts.set_friction(a, 1.5)
            parts.set_mass(a, self.PEG_MASS)
        hx, hy = self.BLOCK_HALF
        c = self.PEG_HALF + self.CLEARANCE
        ht = (self.BLOCK_TOP - self.FLOOR) / 2
        zc = self.FLOOR + ht
        holes = [(0.0, self.HOLE_Y[0], c, c), (0.0, self.HOLE_Y[1], c, c)]
        shapes = [box((hx, hy, self.FLOOR / 2), (0, 0, self.FLOOR / 2), "brown")]
        shapes += parts.plate_with_holes(hx, hy, ht, holes, z=zc, color="wood")
        shapes += parts.octagon_corners(0.0, self.HOLE_Y[1], c, ht, z=zc, color="wood")
        self.block = build_actor(self.scene, "hole_block", shapes, body_type="kinematic",
                                 initial_pose=sapien.Pose([0.04, -0.1, 0]))
        self.target = "square"

    def _init_objects(self, rng: np.random.Generator):
        self.target = PEGS[int(rng.randint(2))]
        (x0, x1), (y0, y1) = self.BLOCK_XY
        set_pose(self.block, [rng.uniform(x0, x1), rng.uniform(y0, y1), 0.0],
                 yaw_quat(rng.uniform(-self.BLOCK_YAW, self.BLOCK_YAW)))
        (x0, x1), (y0, y1) = self.PEG_XY
        for name, peg in self.pegs.items():
            if name == self.target:
                set_pose(peg, [rng.uniform(x0, x1), rng.uniform(y0, y1), self.PEG_HALF_H + 1e-4],
                         yaw_quat(rng.uniform(-np.pi, np.pi)))
            else:  # the other peg is parked out of the workspace, out of view
                set_pose(peg, [-0.5, 0.8 if name == "square" else -0.8, self.PEG_HALF_H])

    def instruction_fields(self) -> dict[str, str]:
        return {"shape": self.target}

    # ---- privileged geometry the expert and the phase predicates share
    @property
    def peg(self):
        return self.pegs[self.target]

    def hole_top(self) -> np.ndarray:
        k = PEGS.index(self.target)
        return np.asarray((parts.pose1(self.block) * sapien.Pose([0.0, self.HOLE_Y[k], self.BLOCK_TOP])).p)

    def yaw_error(self) -> float:
        if self.target == "round":
            return 0.0
        return parts.wrap(parts.yaw_of(parts.pose1(self.peg).q) - parts.yaw_of(parts.pose1(self.block).q), np.pi / 2)

    def grasp_point(self) -> np.ndarray:
        """Where the expert grasps: 2 cm below the peg's top."""
        return parts.np1(self.peg.pose.p) + [0.0, 0.0, self.PEG_HALF_H - 0.02]

    def inserted(self) -> bool:
        p = parts.np1(self.peg.pose.p)
        top = self.hole_top()
        return (float(np.linalg.norm(p[:2] - top[:2])) < 0.008
                and p[2] - self.PEG_HALF_H < top[2] - 0.02
                and parts.tilt_of(parts.pose1(self.peg).q) < np.radians(12))

    def _success(self) -> bool:
        return self.inserted() and not parts.grasping(self, self.peg)


def _phase_checks(env):
    peg = lambda e: e.peg  # noqa: E731
    return [
        parts.approached(peg, lambda e: e.grasp_point(), dz=(0.02, 0.12)),
        parts.held(peg),
        parts.lifted(peg, lambda e: e.PEG_HALF_H, margin=0.05),
        parts.carried_to(peg, lambda e: e.hole_top(), xy_tol=0.03, min_dz=env.PEG_HALF_H),
        parts.aligned(peg, lambda e: e.hole_top(), lambda e: e.yaw_error(), xy_tol=0.004, min_dz=env.PEG_HALF_H),
        parts.released_and(peg, lambda e: e.inserted()),
    ]


TASK = register_task(MSTask(
    sim_task="InsertPegInHole-v1",
    env_id="InsertPegInHole-v1",
    instruction="insert the {shape} peg into the {shape} hole",
    variations=(
        "put the peg into the matching {shape} hole of the block",
        "pick up the {shape} peg and push it into its hole",
        "fit the {shape} peg into the hole that matches it",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "pose-adjust", "insert"),
    phase_objects=("peg", "peg", "peg", "peg", "peg", "block"),
    phase_checks=_phase_checks,
))

"""PlaceShapeInShapeSorter: put the named shape through its hole into the shape sorter.

**Task Description**
RLBench's ``place_shape_in_shape_sorter``: three shapes lie on the table next to a
closed sorter box whose top has one hole per shape; the Panda picks up the shape the
instruction names and drops it through its hole. The sorter (kinematic, four walls and
a 1 cm top plate, built from boxes) has a square hole (7 mm clearance around the cube),
a round hole (a regular octagon made of boxes, 7 mm around the cylinder) and a
plus-shaped hole (5-6 mm around the cross). The cube and the cross fit only when their
yaw is within about 10-15 degrees of the hole's (modulo 90), so the expert turns them
over the hole before lowering them in; the cylinder needs only centring.
RLBench's five shapes (cube, cylinder, triangular prism, star, moon) are reduced to the
three whose holes are exact unions of boxes: the cross stands in for the star, and the
prism and the moon (non-box cross-sections) are left out.

**Randomizations**
- which shape is named (cube, cylinder or cross: RLBench's variation)
- the sorter's centre is uniform in x [0.0, 0.08], y [-0.13, -0.09], its yaw in
  [-0.3, 0.3] rad; the three shapes take the three x slots (-0.1, 0, 0.1) in a random
  order, with +-1.5 cm of jitter and y uniform in [0.12, 0.2], each with a uniform yaw

**Success Conditions**
- the named shape's centre lies inside the sorter's cavity (within its inner walls
  horizontally, below the top plate) and it is not grasped

**Atomic-Action Sequence**
approach (shape) -> grasp (shape) -> lift (shape) -> transfer (shape, over its hole) ->
pose-adjust (shape: yaw turned to the hole's, centred on it) -> insert (sorter: lowered
into the hole and released)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.place_shape_in_shape_sorter import expert
from . import parts_insertion as parts
from .base import MSTask, register_task
from .scene import UPRIGHT, LexiTableEnv, box, build_actor, cylinder, set_pose, yaw_quat

SHAPES = ("cube", "cylinder", "cross")


@register_env("PlaceShapeInShapeSorter-v1", max_episode_steps=200)
class PlaceShapeInShapeSorterEnv(LexiTableEnv):
    """A sorter box with a square, a round and a plus-shaped hole; a cube, a cylinder and a
    cross on the table."""

    SHAPE_HALF_H = 0.025  # every shape is 5 cm tall
    CUBE_HALF = 0.02
    CYL_RADIUS = 0.02
    CROSS_ARM = (0.025, 0.009)  # half length, half width
    HOLE_CLEARANCE = 0.007
    CROSS_CLEARANCE = (0.006, 0.005)
    SORTER_HALF = (0.06, 0.14)
    SORTER_TOP = 0.09  # height of the top plate's upper face
    PLATE_HALF_T = 0.005
    WALL = 0.01
    HOLE_Y = (-0.09, 0.0, 0.09)  # cube, cylinder, cross holes along the sorter's y axis
    SORTER_XY = ((0.0, 0.08), (-0.13, -0.09))
    SORTER_YAW = 0.3
    SHAPE_SLOTS_X = (-0.1, 0.0, 0.1)
    SHAPE_JITTER = 0.015
    SHAPE_Y = (0.12, 0.2)
    SHAPE_MASS = 0.05

    def _load_objects(self, options: dict):
        h = self.SHAPE_HALF_H
        self.shapes = {
            "cube": build_actor(self.scene, "cube", [box((self.CUBE_HALF, self.CUBE_HALF, h), color="red")],
                                initial_pose=sapien.Pose([-0.1, 0.15, h])),
            "cylinder": build_actor(self.scene, "cylinder", [cylinder(self.CYL_RADIUS, h, color="blue", q=UPRIGHT)],
                                    initial_pose=sapien.Pose([0.0, 0.15, h])),
            "cross": build_actor(self.scene, "cross", parts.cross_shapes(*self.CROSS_ARM, h, color="yellow"),
                                 initial_pose=sapien.Pose([0.1, 0.15, h])),
        }
        for a in self.shapes.values():
            parts.set_friction(a, 1.5)
            parts.set_mass(a, self.SHAPE_MASS)
        self.sorter = build_actor(self.scene, "shape_sorter", self._sorter_shapes(), body_type="kinematic",
                                  initial_pose=sapien.Pose([0.04, -0.11, 0]))
        self.target = "cube"

    def _sorter_shapes(self):
        hx, hy = self.SORTER_HALF
        w, t = self.WALL, self.PLATE_HALF_T
        zc = self.SORTER_TOP - t
        c = self.HOLE_CLEARANCE
        sq = self.CUBE_HALF + c
        ci = self.CYL_RADIUS + c
        (al, aw), (cl, cw) = self.CROSS_ARM, self.CROSS_CLEARANCE
        y0, y1, y2 = self.HOLE_Y
        holes = [(0.0, y0, sq, sq), (0.0, y1, ci, ci), *parts.cross_rects(0.0, y2, al + cl, aw + cw)]
        shapes = parts.plate_with_holes(hx, hy, t, holes, z=zc, color="wood")
        shapes += parts.octagon_corners(0.0, y1, ci, t, z=zc, color="wood")
        wall_h = (self.SORTER_TOP - 2 * t) / 2
        shapes += parts.frame_shapes(hx - w, hy - w, w, wall_h, center=(0, 0, wall_h), color="brown")
        return shapes

    def _init_objects(self, rng: np.random.Generator):
        self.target = SHAPES[int(rng.randint(3))]
        (x0, x1), (y0, y1) = self.SORTER_XY
        set_pose(self.sorter, [rng.uniform(x0, x1), rng.uniform(y0, y1), 0.0],
                 yaw_quat(rng.uniform(-self.SORTER_YAW, self.SORTER_YAW)))
        order = rng.permutation(3)
        j = self.SHAPE_JITTER
        for name, slot in zip(SHAPES, order):
            x = self.SHAPE_SLOTS_X[slot] + rng.uniform(-j, j)
            q = yaw_quat(rng.uniform(-np.pi, np.pi))  # every shape's actor frame is z-up
            set_pose(self.shapes[name], [x, rng.uniform(*self.SHAPE_Y), self.SHAPE_HALF_H + 1e-4], q)

    def instruction_fields(self) -> dict[str, str]:
        return {"shape": self.target}

    # ---- privileged geometry the expert and the phase predicates share
    @property
    def shape(self):
        """The named shape's actor."""
        return self.shapes[self.target]

    def hole_top(self) -> np.ndarray:
        """World position of the named shape's hole centre, on the plate's upper face."""
        k = SHAPES.index(self.target)
        return np.asarray((parts.pose1(self.sorter) * sapien.Pose([0.0, self.HOLE_Y[k], self.SORTER_TOP])).p)

    def hole_symmetry(self) -> int:
        """Rotational symmetry order of the named shape's hole (0: any yaw fits)."""
        return 0 if self.target == "cylinder" else 4

    def shape_yaw(self) -> float:
        """The named shape's yaw (each shape's actor frame is z-up; the cylinder primitive is
        turned upright inside it)."""
        return parts.yaw_of(parts.pose1(self.shape).q)

    def yaw_error(self) -> float:
        if self.hole_symmetry() == 0:
            return 0.0
        return parts.wrap(self.shape_yaw() - parts.yaw_of(parts.pose1(self.sorter).q), np.pi / 2)

    def grasp_point(self) -> np.ndarray:
        """Where the expert grasps: 1.2 cm below the shape's top (the fingers stay above the
        sorter's plate while the shape's bottom enters the hole)."""
        return parts.np1(self.shape.pose.p) + [0.0, 0.0, self.SHAPE_HALF_H - 0.012]

    def in_sorter(self) -> bool:
        local = parts.in_frame(parts.pose1(self.sorter), parts.np1(self.shape.pose.p))
        hx, hy = self.SORTER_HALF
        return (abs(local[0]) < hx - self.WALL and abs(local[1]) < hy - self.WALL
                and local[2] < self.SORTER_TOP - 2 * self.PLATE_HALF_T)

    def _success(self) -> bool:
        return self.in_sorter() and not parts.grasping(self, self.shape)


def _phase_checks(env):
    shape = lambda e: e.shape  # noqa: E731
    return [
        parts.approached(shape, lambda e: e.grasp_point(), dz=(0.02, 0.12)),
        parts.held(shape),
        parts.lifted(shape, lambda e: e.SHAPE_HALF_H, margin=0.05),
        parts.carried_to(shape, lambda e: e.hole_top(), xy_tol=0.03, min_dz=0.01),
        parts.aligned(shape, lambda e: e.hole_top(), lambda e: e.yaw_error(), xy_tol=0.006, min_dz=0.01),
        parts.released_and(shape, lambda e: e.in_sorter()),
    ]


TASK = register_task(MSTask(
    sim_task="PlaceShapeInShapeSorter-v1",
    env_id="PlaceShapeInShapeSorter-v1",
    instruction="put the {shape} in the shape sorter",
    variations=(
        "pick up the {shape} and put it in the shape sorter",
        "place the {shape} into its hole in the sorter",
        "drop the {shape} through the matching hole of the shape sorter",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "pose-adjust", "insert"),
    phase_objects=("shape", "shape", "shape", "shape", "shape", "shape sorter"),
    phase_checks=_phase_checks,
))

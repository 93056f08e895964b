"""PlaceWineAtRackLocation: put the wine bottle into the named slot of the rack.

**Task Description**
RLBench's ``place_wine_at_rack_location``: a wine bottle stands on the table next to a
wine rack with three slots; the Panda picks the bottle up and puts it into the slot the
instruction names (left, middle or right). The bottle is two cylinders (a 5.6 cm body
and a 2.8 cm neck, 21 cm tall, grasped by the neck); the rack is a base board carrying three square slots (box walls
around an 8 cm gap) side by side.
Deviation from RLBench: RLBench lays the bottle down on its side into a horizontal rack;
here the bottle is stood upright into a vertical slot. Laying a round bottle into a
cradle needs a grasp change (pick upright, turn 90 degrees, set down along a curved
support) that a primitive-built rack makes fragile; the upright slot keeps the task's
structure (pick the bottle, carry it to one of three named locations, place it) with a
robust seat.

**Randomizations**
- which slot is named (left, middle, right: RLBench's variation; left and right as the
  robot sees them, i.e. +y is left)
- the rack's centre is uniform in x [0.0, 0.08], y [-0.12, -0.08], its yaw in
  [-0.3, 0.3] rad; the bottle's centre in x [-0.1, 0.05], y [0.12, 0.2]

**Success Conditions**
- the bottle stands upright (tilt < 15 degrees) on the rack's base inside the named slot
  (its axis within 1.7 cm of the slot's centre) and is not grasped

**Atomic-Action Sequence**
approach (bottle, above its neck) -> grasp (bottle) -> lift (bottle) -> transfer (bottle, over the named
slot) -> place (rack: lowered into the slot and released)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.place_wine_at_rack_location import expert
from . import parts_insertion as parts
from .base import MSTask, register_task
from .scene import UPRIGHT, LexiTableEnv, box, build_actor, cylinder, set_pose, yaw_quat

SLOTS = ("right", "middle", "left")  # along the rack's +y axis


@register_env("PlaceWineAtRackLocation-v1", max_episode_steps=200)
class PlaceWineAtRackLocationEnv(LexiTableEnv):
    """A wine bottle and a rack with three upright slots."""

    BODY_RADIUS = 0.028
    BODY_HALF = 0.07  # the body's half height; the actor's origin is the body's centre
    NECK_RADIUS = 0.014
    NECK_HALF = 0.035
    BOTTLE_MASS = 0.1
    SLOT_INNER = 0.04  # half size of a slot's gap
    SLOT_WALL = 0.01
    SLOT_HALF_H = 0.025
    SLOT_SPACING = 0.11
    BOARD_HALF = (0.06, 0.18, 0.005)
    RACK_XY = ((0.0, 0.08), (-0.12, -0.08))
    RACK_YAW = 0.3
    BOTTLE_XY = ((-0.1, 0.05), (0.12, 0.2))

    def _load_objects(self, options: dict):
        b, n = self.BODY_HALF, self.NECK_HALF
        self.bottle = build_actor(self.scene, "wine_bottle", [
            cylinder(self.BODY_RADIUS, b, color=(0.1, 0.35, 0.15), q=UPRIGHT),
            cylinder(self.NECK_RADIUS, n, (0, 0, b + n), color=(0.1, 0.35, 0.15), q=UPRIGHT),
            cylinder(self.NECK_RADIUS + 0.001, 0.008, (0, 0, b + 2 * n - 0.008), color="maroon", q=UPRIGHT),
        ], initial_pose=sapien.Pose([0, 0.15, b]))
        parts.set_friction(self.bottle, 2.0)
        parts.set_mass(self.bottle, self.BOTTLE_MASS)
        bx, by, bz = self.BOARD_HALF
        shapes = [box(self.BOARD_HALF, (0, 0, bz), "wood")]
        for k in (-1, 0, 1):
            shapes += parts.frame_shapes(self.SLOT_INNER, self.SLOT_INNER, self.SLOT_WALL, self.SLOT_HALF_H,
                                         center=(0, k * self.SLOT_SPACING, 2 * bz + self.SLOT_HALF_H), color="brown")
        self.rack = build_actor(self.scene, "wine_rack", shapes, body_type="kinematic",
                                initial_pose=sapien.Pose([0.04, -0.1, 0]))
        self.target = 1

    def _init_objects(self, rng: np.random.Generator):
        self.target = int(rng.randint(3))
        (x0, x1), (y0, y1) = self.RACK_XY
        set_pose(self.rack, [rng.uniform(x0, x1), rng.uniform(y0, y1), 0.0],
                 yaw_quat(rng.uniform(-self.RACK_YAW, self.RACK_YAW)))
        (x0, x1), (y0, y1) = self.BOTTLE_XY
        set_pose(self.bottle, [rng.uniform(x0, x1), rng.uniform(y0, y1), self.BODY_HALF + 1e-4],
                 yaw_quat(rng.uniform(-np.pi, np.pi)))

    def instruction_fields(self) -> dict[str, str]:
        return {"location": SLOTS[self.target]}

    # ---- privileged geometry the expert and the phase predicates share
    def slot_floor(self) -> np.ndarray:
        """World position of the named slot's centre on the rack's board."""
        local = [0.0, (self.target - 1) * self.SLOT_SPACING, 2 * self.BOARD_HALF[2]]
        return np.asarray((parts.pose1(self.rack) * sapien.Pose(local)).p)

    def slot_top_z(self) -> float:
        return 2 * self.BOARD_HALF[2] + 2 * self.SLOT_HALF_H

    def grasp_point(self) -> np.ndarray:
        """Where the expert grasps: the neck, 2 cm below its top (a grasp of the body would
        push the hand's palm onto the neck)."""
        return parts.np1(self.bottle.pose.p) + [0.0, 0.0, self.BODY_HALF + 2 * self.NECK_HALF - 0.02]

    def in_slot(self) -> bool:
        p = parts.np1(self.bottle.pose.p)
        floor = self.slot_floor()
        return (float(np.linalg.norm(p[:2] - floor[:2])) < self.SLOT_INNER - self.BODY_RADIUS + 0.005
                and p[2] < floor[2] + self.BODY_HALF + 0.01
                and parts.tilt_of(parts.pose1(self.bottle).q) < np.radians(15))

    def _success(self) -> bool:
        return self.in_slot() and not parts.grasping(self, self.bottle)


def _phase_checks(env):
    bottle = lambda e: e.bottle  # noqa: E731
    top = lambda e: e.slot_floor() + [0.0, 0.0, e.slot_top_z() - 2 * e.BOARD_HALF[2]]  # noqa: E731
    return [
        parts.approached(bottle, lambda e: e.grasp_point(), dz=(0.02, 0.12)),
        parts.held(bottle),
        parts.lifted(bottle, lambda e: e.BODY_HALF, margin=0.05),
        parts.carried_to(bottle, top, xy_tol=0.02, min_dz=0.01 + env.BODY_HALF),
        parts.released_and(bottle, lambda e: e.in_slot()),
    ]


TASK = register_task(MSTask(
    sim_task="PlaceWineAtRackLocation-v1",
    env_id="PlaceWineAtRackLocation-v1",
    instruction="put the wine bottle in the {location} slot of the rack",
    variations=(
        "stack the wine bottle to the {location} of the rack",
        "place the wine at the {location} rack location",
        "pick up the bottle and stand it in the {location} slot of the wine rack",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "place"),
    phase_objects=("wine bottle", "wine bottle", "wine bottle", "wine bottle", "wine rack"),
    phase_checks=_phase_checks,
))

"""Shared parts of the "mechanisms2" task family (light bulbs, doors).

A light bulb is an actor whose frame is at its glass sphere's centre: a sphere of
``sphere_radius`` and, below it, a cylindrical base (radius ``base_radius``, half length
``base_half``) that reaches ``BULB_OVERLAP`` into the sphere; a black stripe on the top
of the sphere (visual only) shows its turn.
"""

from __future__ import annotations

from .scene import UPRIGHT, box, cylinder, sphere

#: How far the bulb's base reaches into its sphere (metres).
BULB_OVERLAP = 0.006


def bulb_shapes(sphere_radius: float, base_radius: float, base_half: float, glass="white", metal="silver") -> list:
    """The shapes of a light bulb, its frame at the sphere's centre (see the module doc)."""
    zc = -sphere_radius - base_half + BULB_OVERLAP
    return [
        sphere(sphere_radius, (0, 0, 0), glass),
        cylinder(base_radius, base_half, (0, 0, zc), metal, q=UPRIGHT),
        box((0.6 * sphere_radius, 0.003, 0.002), (0, 0, sphere_radius - 0.003), "black", collision=False),
    ]


# ---- a door on a vertical hinge in a frame (open_door, close_door) ---------------------------
import numpy as np  # noqa: E402
import sapien  # noqa: E402

from .parts_containers import Container, DrawerCabinetEnv, qpos_of, set_joint, world  # noqa: E402
from .scene import LexiTableEnv, joint, link, set_pose, yaw_quat  # noqa: E402

#: The door frame: an open frame (side posts and a lintel, no back) 22 cm wide, 26 cm
#: high, with a door hinged on its right (-y) edge that swings outward (toward the robot)
#: by up to 1.6 rad; the bar handle at mid-height near the free edge (the Panda grasps
#: horizontally only below ~0.2 m).
DOOR_FRAME = Container(width=0.22, depth=0.04, height=0.26, walls=("left", "right", "top"), door="right",
                       door_travel=1.6, joint_friction=0.05, joint_damping=2.0)


class DoorEnv(LexiTableEnv):
    """A door in a frame facing the robot (not registered: open_door / close_door subclass it).

    ``door_q()`` is the door's outward swing (radians)."""

    FRAME = DOOR_FRAME
    START_QPOS = DrawerCabinetEnv.START_QPOS
    FRONT_X = (0.10, 0.14)
    Y_RANGE = (-0.12, -0.04)  # the frame's centre: its handle ends up near y = 0
    YAW_RANGE = (-0.2, 0.2)

    def _load_objects(self, options: dict) -> None:
        self.frame = self.FRAME.build(self.scene, "door_frame")
        self.door = link(self.frame, "door")
        self.door_joint = joint(self.frame, "door")

    def _place_frame(self, rng, q: float = 0.0) -> None:
        DrawerCabinetEnv._reset_arm(self, rng)  # the containers family's start pose (hand pulled back)
        x = float(rng.uniform(*self.FRONT_X))
        y = float(rng.uniform(*self.Y_RANGE))
        yaw = float(rng.uniform(*self.YAW_RANGE))
        set_pose(self.frame, [x, y, 0.0], yaw_quat(yaw))
        set_joint(self.frame, self.door_joint, q)

    def door_q(self) -> float:
        return qpos_of(self.frame, self.door_joint)

    def hinge_world(self) -> np.ndarray:
        """A point on the hinge axis (world frame); the axis is the world z axis."""
        return world(self.frame.pose.sp, self.FRAME.hinge_point())

    def door_point(self, local) -> np.ndarray:
        """Point ``local`` of the door link's frame in the world."""
        return world(self.door.pose.sp, local)

"""InsertUsbInComputer: plug the USB stick into the computer's port.

**Task Description**
RLBench's ``insert_usb_in_computer``: a USB stick lies on the table in front of a
computer; the Panda picks it up, lines its plug up with the port on the computer's side
and pushes it in. The stick is a 5 cm body with a 2.4 cm plug (boxes); the computer is a
low kinematic case (5 cm tall, with a screen panel at its back) whose front face, facing
the robot, has a port: a rectangular socket 3 cm deep, 4 mm wider than the plug on every
side (a wall with a hole, made of boxes). The plug fits only when it is level and its yaw
within a few degrees of the port's axis, so the expert re-aligns it in front of the port
before pushing.

**Randomizations**
- the computer's centre is uniform in x [0.1, 0.16], y [-0.08, 0.08], its yaw in
  [-0.3, 0.3] rad; the stick's centre in x [-0.14, -0.06], y [-0.12, 0.12], its yaw
  (plug towards the computer, +x) within +-0.5 rad

**Success Conditions**
- the plug is inside the socket: the stick's axis within 4 mm of the port's (sideways
  and in height), its yaw within 10 degrees of the port's axis, and the plug's tip at
  least 1.2 cm past the computer's face

**Atomic-Action Sequence**
approach (USB stick) -> grasp (USB stick) -> lift (USB stick) -> transfer (USB stick,
in front of the port) -> pose-adjust (USB stick: levelled, turned to the port's axis,
centred on it) -> insert (computer: pushed into the port)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.insert_usb_in_computer import expert
from . import parts_insertion as parts
from .base import MSTask, register_task
from .scene import LexiTableEnv, box, build_actor, set_pose, yaw_quat


@register_env("InsertUsbInComputer-v1", max_episode_steps=200)
class InsertUsbInComputerEnv(LexiTableEnv):
    """A USB stick and a computer case with a port in its front face."""

    BODY_HALF = (0.025, 0.016, 0.008)  # 3.2 cm wide: the fingers close on it within the grasp keyframe
    PLUG_HALF = (0.012, 0.007, 0.004)
    USB_MASS = 0.02
    PORT_CLEARANCE = 0.004
    CASE_HALF = (0.06, 0.1, 0.025)  # x (depth), y (width), z (height)
    FACE_HALF_T = 0.015  # the front wall (socket depth = 2 x this)
    PORT_Z = 0.025  # the port's centre height
    COMPUTER_XY = ((0.1, 0.16), (-0.08, 0.08))
    COMPUTER_YAW = 0.3
    USB_XY = ((-0.14, -0.06), (-0.12, 0.12))
    USB_YAW = 0.5

    def _load_objects(self, options: dict):
        bx, by, bz = self.BODY_HALF
        px, py, pz = self.PLUG_HALF
        self.usb = build_actor(self.scene, "usb", [box(self.BODY_HALF, color="blue"),
                                                   box(self.PLUG_HALF, (bx + px, 0, 0), "silver")],
                               initial_pose=sapien.Pose([-0.1, 0, bz]))
        parts.set_friction(self.usb, 1.5)
        parts.set_mass(self.usb, self.USB_MASS)
        cx, cy, cz = self.CASE_HALF
        t = self.FACE_HALF_T
        c = self.PORT_CLEARANCE
        # the front wall: a plate in the (y, z) plane with the socket's hole, turned upright
        face = parts.plate_with_holes(cy, cz, t, [(0.0, self.PORT_Z - cz, py + c, pz + c)], color="gray")
        turn = sapien.Pose([-cx + t, 0, cz], [0.5, 0.5, 0.5, 0.5])  # plate x->y, y->z, z->x
        shapes = parts.transform_shapes(face, turn)
        shapes.append(box((cx - t, cy, cz), (t, 0, cz), "gray"))  # the case behind the wall
        shapes.append(box((0.005, cy * 0.9, 0.06), (cx - 0.01, 0, 2 * cz + 0.06), "black"))  # screen
        shapes.append(box((0.006, 0.012, 0.004), (-cx - 0.0005, -0.04, 0.012), "lime", collision=False))  # LED
        self.computer = build_actor(self.scene, "computer", shapes, body_type="kinematic",
                                    initial_pose=sapien.Pose([0.13, 0, 0]))

    def _init_objects(self, rng: np.random.Generator):
        (x0, x1), (y0, y1) = self.COMPUTER_XY
        set_pose(self.computer, [rng.uniform(x0, x1), rng.uniform(y0, y1), 0.0],
                 yaw_quat(rng.uniform(-self.COMPUTER_YAW, self.COMPUTER_YAW)))
        (x0, x1), (y0, y1) = self.USB_XY
        set_pose(self.usb, [rng.uniform(x0, x1), rng.uniform(y0, y1), self.BODY_HALF[2] + 1e-4],
                 yaw_quat(rng.uniform(-self.USB_YAW, self.USB_YAW)))

    # ---- privileged geometry the expert and the phase predicates share
    def port_frame(self) -> sapien.Pose:
        """The port's entry: on the face, at the socket's centre, x pointing into it."""
        return parts.pose1(self.computer) * sapien.Pose([-self.CASE_HALF[0], 0.0, self.PORT_Z])

    def tip_offset(self) -> float:
        """Distance from the stick's centre to its plug's tip."""
        return self.BODY_HALF[0] + 2 * self.PLUG_HALF[0]

    def grasp_point(self) -> np.ndarray:
        """Where the expert grasps: 4 mm above the body's centre (the fingertips clear the
        table)."""
        return parts.np1(self.usb.pose.p) + [0.0, 0.0, 0.004]

    def usb_in_port(self) -> np.ndarray:
        """The stick's centre in the port frame, and its yaw relative to the port axis."""
        port = self.port_frame()
        local = parts.in_frame(port, parts.np1(self.usb.pose.p))
        yaw = parts.wrap(parts.yaw_of(parts.pose1(self.usb).q) - parts.yaw_of(port.q))
        return np.array([*local, yaw])

    def pre_point(self, standoff: float) -> np.ndarray:
        """Where the stick's centre is when its tip is ``standoff`` in front of the port."""
        return np.asarray((self.port_frame() * sapien.Pose([-(self.tip_offset() + standoff), 0, 0])).p)

    def inserted(self) -> bool:
        x, y, z, yaw = self.usb_in_port()
        return (x + self.tip_offset() > 0.012 and abs(y) < 0.004 and abs(z) < 0.004
                and abs(yaw) < np.radians(10))

    def _success(self) -> bool:
        return self.inserted()


def _phase_checks(env):
    usb = lambda e: e.usb  # noqa: E731
    front = lambda e: e.pre_point(0.015)  # noqa: E731

    def aligned(e):
        x, y, z, yaw = e.usb_in_port()
        return (parts.grasping(e, e.usb) and abs(y) < 0.003 and abs(z) < 0.003 and abs(yaw) < np.radians(4)
                and x + e.tip_offset() < 0.0)

    return [
        parts.approached(usb, lambda e: e.grasp_point(), dz=(0.02, 0.12)),
        parts.held(usb),
        parts.lifted(usb, lambda e: e.BODY_HALF[2], margin=0.03),
        parts.carried_to(usb, front, xy_tol=0.02, min_dz=-0.01),
        aligned,
        lambda e: e.inserted(),
    ]


TASK = register_task(MSTask(
    sim_task="InsertUsbInComputer-v1",
    env_id="InsertUsbInComputer-v1",
    instruction="insert the usb stick into the usb port",
    variations=(
        "plug the usb stick into the computer",
        "pick up the usb and push it into the port of the computer",
        "put the usb stick in the computer's usb port",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "pose-adjust", "insert"),
    phase_objects=("usb stick", "usb stick", "usb stick", "usb stick", "usb stick", "computer"),
    phase_checks=_phase_checks,
))

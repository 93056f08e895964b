"""LightBulbIn: take the bulb from the holder of the named colour and screw it into the lamp socket.

**Task Description**
Two bulb holders of different colours (short hollow tubes with a floor) stand on the
table, each holding a bulb (a white glass sphere on a silver cylindrical base that sits
in the holder). A lamp socket (a grey hollow tube on a dark square base) stands apart.
The Panda grasps the bulb of the named holder by its glass sphere from above, lifts it
out, carries it over the socket, lowers its base into the socket until it sits on the
socket's floor (pressing it down a few millimetres), and screws it in by turning its wrist clockwise while holding it.

Simplification (documented, as the brief allows, modelled as ``close_jar`` models
twisting): the socket has no thread. "Screwing in" is the bulb seated in the socket
(its base inside the tube, resting on the floor) plus a clockwise turn (seen from
above) of at least ``MIN_TWIST`` while it stays seated; the tube keeps the base centred
while it turns. The bulb's sphere carries a black stripe so its turn is visible, and a
collision-only grip band (an upright cylinder of the sphere's radius, 2 cm high) around
its equator, so the flat finger pads hold it without it pivoting (on the bare sphere it
tilted 10-15 degrees in about one grasp in six and jammed on the socket's wall).

**Randomizations**
- the two holders' colours: two distinct colours of ``PALETTE``; which holder's bulb is
  the target (the instruction names its colour), uniform
- the xy of the two holders and of the socket uniform in x in [-0.1, 0.15],
  y in [-0.2, 0.2], pairwise at least 0.15 m apart; the bulbs' yaws uniform

**Success Conditions**
- the target bulb sits in the socket: its centre within ``XY_TOL`` of the socket's axis
  horizontally and within ``Z_TOL`` of its seated height, tilted less than ``TILT_TOL``
- since it was seated it has turned clockwise (seen from above) by at least ``MIN_TWIST``

**Atomic-Action Sequence**
approach (bulb) -> grasp (bulb) -> lift (bulb, out of its holder) -> transfer (bulb,
over the socket) -> insert (bulb, its base into the socket, still held) -> rotate
(bulb, the screwing turn)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.light_bulb_in import expert, pregrasp_pose
from .base import MSTask, register_task
from .close_jar import _spread
from .parts_mechanisms import TwistTracker, set_color, set_friction, tcp_near, tube_shapes
from .parts_light_bulb import bulb_bottom_offset, bulb_shapes
from .scene import LexiTableEnv, box, build_actor, set_pose, yaw_quat


@register_env("LightBulbIn-v1", max_episode_steps=300)
class LightBulbInEnv(LexiTableEnv):
    """Two bulbs in coloured holders and a lamp socket; screw the named bulb in."""

    PALETTE = ("red", "maroon", "lime", "green", "blue", "navy", "yellow", "cyan", "magenta", "orange",
               "purple", "teal", "azure", "violet", "rose", "olive", "black")
    TUBE_RADIUS = 0.022  # holders and socket: 16 mm inner radius, the bulb base is 10 mm (6 mm play)
    TUBE_WALL = 0.006
    TUBE_HEIGHT = 0.03
    FLOOR = 0.008  # the floor's top above the tube's bottom (tube_shapes' floor)
    SOCKET_BASE_HALF = (0.04, 0.04, 0.02)
    BULB_RADIUS = 0.024
    BASE_RADIUS = 0.010
    BASE_HALF = 0.016
    X_RANGE = (-0.1, 0.15)
    Y_RANGE = (-0.2, 0.2)
    MIN_SPACING = 0.15
    XY_TOL = 0.012
    Z_TOL = 0.008
    TILT_TOL = np.deg2rad(12)
    MIN_TWIST = np.deg2rad(60)
    BULB_FRICTION = 1.2
    BULB_DENSITY = 300

    def _load_objects(self, options: dict):
        self.holders = [build_actor(self.scene, f"holder{k}",
                                    tube_shapes(self.TUBE_RADIUS, self.TUBE_WALL, self.TUBE_HEIGHT, "white"),
                                    body_type="kinematic", initial_pose=sapien.Pose([0.3 * k, 0.5, 0.0]))
                        for k in range(2)]
        bx, by, bz = self.SOCKET_BASE_HALF
        socket = [box((bx, by, bz), (0, 0, bz), "black"),
                  *tube_shapes(self.TUBE_RADIUS, self.TUBE_WALL, self.TUBE_HEIGHT, "gray", z0=2 * bz)]
        self.socket = build_actor(self.scene, "socket", socket, body_type="kinematic",
                                  initial_pose=sapien.Pose([0.0, 0.6, 0.0]))
        self.bulbs = []
        for k in range(2):
            b = build_actor(self.scene, f"bulb{k}", bulb_shapes(self.BULB_RADIUS, self.BASE_RADIUS, self.BASE_HALF),
                            initial_pose=sapien.Pose([0.3 * k, 0.7, 0.1]), density=self.BULB_DENSITY)
            set_friction(b, self.BULB_FRICTION)
            self.bulbs.append(b)
        self.colors: list[str] = []
        self.target = 0
        self.twist = TwistTracker()

    def _init_objects(self, rng):
        c = rng.choice(len(self.PALETTE), 2, replace=False)
        self.colors = [self.PALETTE[int(i)] for i in c]
        self.target = int(rng.randint(0, 2))
        pts = _spread(rng, 3, self.X_RANGE, self.Y_RANGE, self.MIN_SPACING)
        for holder, bulb, color, p in zip(self.holders, self.bulbs, self.colors, pts[:2]):
            set_pose(holder, [p[0], p[1], 0.0])
            set_color(holder, color)
            set_pose(bulb, [p[0], p[1], self.rest_z() + 0.001], yaw_quat(float(rng.uniform(-np.pi, np.pi))))
            bulb.set_linear_velocity(np.zeros(3))
            bulb.set_angular_velocity(np.zeros(3))
        set_pose(self.socket, [pts[2][0], pts[2][1], 0.0])
        self.twist.reset()

    # ---- geometry
    def bottom_offset(self) -> float:
        """Height of the bulb's centre (its sphere's centre) above the bottom of its base."""
        return bulb_bottom_offset(self.BULB_RADIUS, self.BASE_HALF)

    def rest_z(self) -> float:
        """Height of a bulb's centre standing in a holder."""
        return self.FLOOR + self.bottom_offset()

    def seated_z(self) -> float:
        """Height of the bulb's centre above the socket's origin when it sits in the socket."""
        return 2 * self.SOCKET_BASE_HALF[2] + self.FLOOR + self.bottom_offset()

    # ---- state
    @property
    def bulb(self):
        return self.bulbs[self.target]

    def bulb_pose(self) -> sapien.Pose:
        return self.bulb.pose.sp

    def bulb_tilt(self) -> float:
        z = self.bulb_pose().to_transformation_matrix()[:3, 2]
        return float(np.arccos(np.clip(z[2], -1.0, 1.0)))

    def bulb_offset(self) -> tuple[float, float]:
        """(horizontal distance to the socket's axis, height above the seated height) of the bulb."""
        p, c = np.asarray(self.bulb_pose().p), np.asarray(self.socket.pose.sp.p)
        return float(np.linalg.norm(p[:2] - c[:2])), float(p[2] - c[2] - self.seated_z())

    def bulb_seated(self) -> bool:
        dxy, dz = self.bulb_offset()
        return dxy < self.XY_TOL and abs(dz) < self.Z_TOL and self.bulb_tilt() < self.TILT_TOL

    def bulb_held(self) -> bool:
        return bool(self.agent.is_grasping(self.bulb)[0])

    def evaluate(self):
        # clockwise seen from above is a negative turn about +z
        self.twist.update(self.bulb_pose(), self.bulb_seated())
        return super().evaluate()

    def twisted(self) -> float:
        """How far the seated bulb has turned clockwise (radians) since it was seated."""
        return -self.twist.total

    def _success(self) -> bool:
        return self.bulb_seated() and self.twisted() >= self.MIN_TWIST

    def instruction_fields(self) -> dict[str, str]:
        return {"color": self.colors[self.target]}

    def debug_state(self) -> str:
        dxy, dz = self.bulb_offset()
        return (f"dxy={dxy:.4f} dz={dz:.4f} tilt={np.degrees(self.bulb_tilt()):.1f} "
                f"twist={np.degrees(self.twisted()):.1f} held={self.bulb_held()}")


#: How high the held bulb's base must be above its holder's rim for the lift to count.
LIFT_MARGIN = 0.01


def phase_checks(env: Any) -> list:
    def lifted(env):
        e = env.unwrapped
        bottom = float(e.bulb_pose().p[2]) - e.bottom_offset()
        return e.bulb_held() and bottom > e.TUBE_HEIGHT + LIFT_MARGIN

    def over_socket(env):
        e = env.unwrapped
        dxy, dz = e.bulb_offset()
        return e.bulb_held() and dxy < 0.03 and 0.01 < dz < 0.08

    return [
        lambda env: tcp_near(env, pregrasp_pose(env.unwrapped)),
        lambda env: env.unwrapped.bulb_held(),
        lifted,
        over_socket,
        lambda env: env.unwrapped.bulb_seated(),
        lambda env: env.unwrapped.bulb_seated() and env.unwrapped.twisted() >= env.unwrapped.MIN_TWIST,
    ]


TASK = register_task(MSTask(
    sim_task="LightBulbIn-v1",
    env_id="LightBulbIn-v1",
    instruction="screw in the {color} light bulb",
    variations=(
        "pick up the light bulb from the {color} holder and screw it into the lamp",
        "put the {color} bulb in the lamp socket and screw it in",
        "screw the bulb from the {color} stand into the socket",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "insert", "rotate"),
    phase_objects=("bulb", "bulb", "bulb", "bulb", "socket", "bulb"),
    phase_checks=phase_checks,
))

"""CloseJar: put the lid on the jar of the named colour and twist it closed.

**Task Description**
Two open jars of different colours (hollow cylinders built from twelve boxes and a floor)
and a grey lid (a disc with a plug underneath that fits the jar's mouth, a knob on top
and a black stripe that shows its turn) stand on the table. The Panda grasps the lid by
its knob, lifts it, carries it over the named jar, lowers it until it sits on the rim,
and twists it clockwise with its wrist while holding it.

Simplification (documented, as the brief allows): the jars have no thread. "Twisting
closed" is modelled as the lid seated on the jar plus a clockwise turn of at least
``MIN_TWIST`` while it stays seated; the seated lid's plug keeps it centred while it turns.

**Randomizations**
- the two jars' colours: two distinct colours of ``PALETTE``; which jar is the target
  (the instruction names its colour), uniform
- the xy of the two jars and of the lid uniform in x in [-0.1, 0.15], y in [-0.2, 0.2],
  pairwise at least 0.15 m apart; the lid's yaw uniform

**Success Conditions**
- the lid sits on the target jar: its centre within ``XY_TOL`` of the jar's axis
  horizontally and within ``Z_TOL`` of its seated height, tilted less than ``TILT_TOL``
- since it was seated it has turned clockwise (seen from above) by at least ``MIN_TWIST``

**Atomic-Action Sequence**
approach (lid) -> grasp (lid) -> lift (lid) -> transfer (lid, over the jar) ->
place (lid, seated on the jar, still held) -> rotate (lid, the twist)
"""

from __future__ import annotations

from typing import Any

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.close_jar import expert, pregrasp_pose
from .base import MSTask, register_task
from .parts_mechanisms import TwistTracker, set_color, set_friction, tcp_near, tube_shapes
from .scene import UPRIGHT, LexiTableEnv, box, build_actor, cylinder, set_pose, yaw_quat


class JarSceneMixin:
    """Jars and a lid, shared by CloseJar and OpenJar."""

    PALETTE = ("red", "maroon", "lime", "green", "blue", "navy", "yellow", "cyan", "magenta", "orange",
               "purple", "teal", "azure", "violet", "rose", "olive", "white", "black")
    JAR_RADIUS = 0.045
    JAR_WALL = 0.008
    JAR_HEIGHT = 0.07
    LID_RADIUS = 0.05
    LID_HALF = 0.006  # half thickness of the disc
    PLUG_RADIUS = 0.031  # the jar's mouth is 0.037: 6 mm of play
    PLUG_HALF = 0.008
    KNOB_RADIUS = 0.014
    KNOB_HALF = 0.015
    X_RANGE = (-0.1, 0.15)
    Y_RANGE = (-0.2, 0.2)
    MIN_SPACING = 0.15
    XY_TOL = 0.015
    Z_TOL = 0.008
    TILT_TOL = np.deg2rad(10)
    MIN_TWIST = np.deg2rad(60)
    LID_FRICTION = 1.0

    def _load_jars(self, n_lids: int = 1):
        self.jars = []
        for k in range(2):
            self.jars.append(build_actor(self.scene, f"jar{k}", tube_shapes(self.JAR_RADIUS, self.JAR_WALL,
                                                                          self.JAR_HEIGHT, "white"),
                                         body_type="kinematic", initial_pose=sapien.Pose([0.3 * k, 0.5, 0.0])))
        self.lids = [self._build_lid(k) for k in range(n_lids)]
        self.lid = self.lids[0]
        self.colors: list[str] = []
        self.target = 0
        self.twist = TwistTracker()

    def _build_lid(self, k: int):
        r, h = self.LID_RADIUS, self.LID_HALF
        lid = [
            cylinder(r, h, (0, 0, 0), "gray", q=UPRIGHT),
            cylinder(self.PLUG_RADIUS, self.PLUG_HALF, (0, 0, -h - self.PLUG_HALF), "gray", q=UPRIGHT),
            cylinder(self.KNOB_RADIUS, self.KNOB_HALF, (0, 0, h + self.KNOB_HALF), "silver", q=UPRIGHT),
            box((0.5 * r, 0.004, 0.001), (0.5 * r, 0, h + 0.001), "black", collision=False),
        ]
        actor = build_actor(self.scene, f"lid{k}" if k else "lid", lid,
                            initial_pose=sapien.Pose([0.3 * k, 0.7, 0.1]), density=500)
        set_friction(actor, self.LID_FRICTION)
        return actor

    def _draw_jars(self, rng) -> list[np.ndarray]:
        c = rng.choice(len(self.PALETTE), 2, replace=False)
        self.colors = [self.PALETTE[int(i)] for i in c]
        self.target = int(rng.randint(0, 2))
        pts = _spread(rng, 3, self.X_RANGE, self.Y_RANGE, self.MIN_SPACING)
        for jar, color, p in zip(self.jars, self.colors, pts[:2]):
            set_pose(jar, [p[0], p[1], 0.0])
            set_color(jar, color)
        self.twist.reset()
        return pts

    # ---- state
    def target_jar(self):
        return self.jars[self.target]

    def seated_z(self) -> float:
        """Height of the lid's centre when it sits on a jar's rim."""
        return self.JAR_HEIGHT + self.LID_HALF

    def rest_z(self) -> float:
        """Height of the lid's centre when it stands on the table (on its plug)."""
        return self.LID_HALF + 2 * self.PLUG_HALF

    def lid_pose(self) -> sapien.Pose:
        return self.lid.pose.sp

    def lid_tilt(self) -> float:
        z = self.lid_pose().to_transformation_matrix()[:3, 2]
        return float(np.arccos(np.clip(z[2], -1.0, 1.0)))

    def lid_offset(self, jar=None) -> tuple[float, float]:
        """(horizontal distance to the jar's axis, height above the seated height) of the lid."""
        jar = self.target_jar() if jar is None else jar
        p, c = np.asarray(self.lid_pose().p), np.asarray(jar.pose.sp.p)
        return float(np.linalg.norm(p[:2] - c[:2])), float(p[2] - c[2] - self.seated_z())

    def lid_seated(self, jar=None) -> bool:
        dxy, dz = self.lid_offset(jar)
        return dxy < self.XY_TOL and abs(dz) < self.Z_TOL and self.lid_tilt() < self.TILT_TOL

    def lid_held(self) -> bool:
        return bool(self.agent.is_grasping(self.lid)[0])

    def instruction_fields(self) -> dict[str, str]:
        return {"color": self.colors[self.target]}


@register_env("CloseJar-v1", max_episode_steps=300)
class CloseJarEnv(JarSceneMixin, LexiTableEnv):
    """Two open jars and a lid on the table; close the named jar."""

    def _load_objects(self, options: dict):
        self._load_jars()

    def _init_objects(self, rng: np.random.Generator):
        pts = self._draw_jars(rng)
        set_pose(self.lid, [pts[2][0], pts[2][1], self.rest_z()], yaw_quat(float(rng.uniform(-np.pi, np.pi))))
        self.lid.set_linear_velocity(np.zeros(3))
        self.lid.set_angular_velocity(np.zeros(3))

    def evaluate(self):
        # clockwise seen from above is a negative turn about +z
        self.twist.update(self.lid_pose(), self.lid_seated())
        return super().evaluate()

    def twisted(self) -> float:
        """How far the seated lid has turned clockwise (radians) since it was seated."""
        return -self.twist.total

    def _success(self) -> bool:
        return self.lid_seated() and self.twisted() >= self.MIN_TWIST

    def debug_state(self) -> str:
        dxy, dz = self.lid_offset()
        return f"dxy={dxy:.4f} dz={dz:.4f} tilt={np.degrees(self.lid_tilt()):.1f} twist={np.degrees(self.twisted()):.1f} held={self.lid_held()}"


def _spread(rng, n: int, xr, yr, spacing: float) -> list[np.ndarray]:
    for _ in range(1000):
        pts = [np.array([rng.uniform(*xr), rng.uniform(*yr)]) for _ in range(n)]
        if all(np.linalg.norm(a - b) >= spacing for k, a in enumerate(pts) for b in pts[k + 1:]):
            return pts
    raise RuntimeError("could not place the objects")


#: How high above its support the held lid must be for the lift to count.
LIFT_MARGIN = 0.03


def phase_checks(env: Any) -> list:
    def lifted(env):
        e = env.unwrapped
        return e.lid_held() and float(e.lid_pose().p[2]) > e.rest_z() + LIFT_MARGIN

    def over_jar(env):
        e = env.unwrapped
        dxy, dz = e.lid_offset()
        return e.lid_held() and dxy < 0.03 and 0.0 < dz < 0.08

    return [
        lambda env: tcp_near(env, pregrasp_pose(env.unwrapped)),
        lambda env: env.unwrapped.lid_held(),
        lifted,
        over_jar,
        lambda env: env.unwrapped.lid_seated(),
        lambda env: env.unwrapped.lid_seated() and env.unwrapped.twisted() >= env.unwrapped.MIN_TWIST,
    ]


TASK = register_task(MSTask(
    sim_task="CloseJar-v1",
    env_id="CloseJar-v1",
    instruction="close the {color} jar",
    variations=(
        "put the lid on the {color} jar and screw it shut",
        "screw the lid onto the {color} jar",
        "close the {color} jar with the lid",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "place", "rotate"),
    phase_objects=("lid", "lid", "lid", "lid", "jar", "lid"),
    phase_checks=phase_checks,
))

"""MeatOffGrill: take the named piece of meat (chicken or steak) off the grill and put it
on the plate next to it.

**Task Description**
Counterpart of RLBench's ``meat_off_grill``: a grill (a dark box with a grate of bars on
top) holds a chicken leg (a tan box with a rounded visual end) and a steak (a flat maroon
box). A white plate (a flat, visual-only disc on the table) marks where the meat goes.
The Panda grasps the named meat from above, lifts it off the grate, carries it over the
plate and puts it down.

**Randomizations**
- which meat is named (chicken or steak)
- which half of the grate each meat lies on; the grill's centre uniform in
  x [-0.08, 0.06], y [-0.06, 0.06], its yaw in [-20, 20] degrees
- which side of the grill (left or right) the plate is on, 21 cm from its centre

**Success Conditions**
- the named meat is released and rests on the table with its centre within the plate's
  radius (6 cm, xy) of the plate's centre

**Atomic-Action Sequence**
approach (meat) -> grasp (meat) -> lift (meat) -> transfer (meat) -> place (plate)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.meat_off_grill import expert, grasp_center, plate_target
from ..experts.parts_transport import pregrasp_point
from .base import MSTask, register_task
from .parts_transport import carried_over, disc_shape, held, lifted, p_of, randint, set_friction, tcp_near, up_z
from .scene import LexiTableEnv, box, build_actor, build_marker, cylinder, set_pose, sphere, yaw_quat

MEATS = ("chicken", "steak")


@register_env("MeatOffGrill-v1", max_episode_steps=300)
class MeatOffGrillEnv(LexiTableEnv):
    GRILL_HALF = (0.11, 0.075)  # the grate's half extent (x: the two meat slots, y)
    GRILL_HEIGHT = 0.06  # the body's top; the bars stand on it
    BAR_HALF = 0.004  # bars are 8 mm square, along the grill's y axis
    BAR_PITCH = 0.025
    CHICKEN_HALF = (0.02, 0.045, 0.015)  # lies across the bars (long along y)
    STEAK_HALF = (0.03, 0.045, 0.011)
    PLATE_RADIUS = 0.06
    PLATE_OFFSET = 0.21
    SLOT_X = 0.055  # the meats' centres, either side of the grill's centre along its x axis

    @property
    def grate_top(self) -> float:
        return self.GRILL_HEIGHT + 2 * self.BAR_HALF

    def _load_objects(self, options: dict) -> None:
        gx, gy = self.GRILL_HALF
        h = self.GRILL_HEIGHT
        shapes = [box((gx, gy, h / 2), (0, 0, h / 2), "black")]
        n = int(2 * gx / self.BAR_PITCH)
        for i in range(n + 1):
            x = -gx + 2 * gx * i / n
            shapes.append(box((self.BAR_HALF, gy, self.BAR_HALF), (x, 0, h + self.BAR_HALF), "gray"))
        self.grill = build_actor(self.scene, "grill", shapes, body_type="static")
        cx, cy, cz = self.CHICKEN_HALF
        self.chicken = set_friction(build_actor(self.scene, "chicken", [
            box((cx, cy, cz), (0, 0, cz), "orange"),
            sphere(0.018, (0, cy, cz), "white", collision=False),
            cylinder(0.012, 0.01, (0, cy + 0.015, cz), "white", q=(np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)),
                     collision=False),
        ]))
        sx, sy, sz = self.STEAK_HALF
        self.steak = set_friction(build_actor(self.scene, "steak", [box((sx, sy, sz), (0, 0, sz), "maroon")]))
        self.plate = build_marker(self.scene, "plate", disc_shape(self.PLATE_RADIUS, 0.001, "white", 0.001))

    def _init_objects(self, rng: np.random.Generator) -> None:
        self.meat = MEATS[randint(rng, 2)]
        g = np.array([rng.uniform(-0.08, 0.06), rng.uniform(-0.06, 0.06), 0.0])
        yaw = rng.uniform(-np.deg2rad(20), np.deg2rad(20))
        q = yaw_quat(yaw)
        set_pose(self.grill, g, q)
        gp = sapien.Pose(g, q)
        slots = [self.SLOT_X, -self.SLOT_X]
        if rng.uniform() < 0.5:
            slots.reverse()
        for actor, sx in zip((self.chicken, self.steak), slots):
            set_pose(actor, (gp * sapien.Pose([sx, 0.0, self.grate_top + 1e-4])).p, q)
        side = 1.0 if rng.uniform() < 0.5 else -1.0
        # the plate stands beside the grill, along the world y axis
        set_pose(self.plate, g + np.array([0.0, side * self.PLATE_OFFSET, 0.0]))

    def target(self):
        return self.chicken if self.meat == "chicken" else self.steak

    def instruction_fields(self) -> dict[str, str]:
        return {"meat": self.meat}

    def on_plate(self) -> bool:
        m = self.target()
        p = p_of(m)
        # the contact query (held) last: it costs ~50x the geometry and rarely decides
        return (np.linalg.norm(p[:2] - p_of(self.plate)[:2]) < self.PLATE_RADIUS
                and p[2] < 0.01 and up_z(m) > 0.9 and not held(self, m))

    def _success(self) -> bool:
        return self.on_plate()


def _phase_checks(env):
    return [
        lambda e: tcp_near(e, lambda e2: pregrasp_point(grasp_center(e2)), 0.03, (e.target(),)),
        lambda e: held(e, e.target()),
        lambda e: lifted(e, e.target(), e.grate_top, 0.03),
        lambda e: carried_over(e, e.target(), plate_target, 0.03),
        lambda e: e.on_plate(),
    ]


TASK = register_task(MSTask(
    sim_task="MeatOffGrill-v1",
    env_id="MeatOffGrill-v1",
    instruction="take the {meat} off the grill",
    variations=(
        "pick the {meat} up off the grill and put it on the plate",
        "remove the {meat} from the grill",
        "move the {meat} from the grill onto the plate",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "place"),
    phase_objects=("meat", "meat", "meat", "meat", "plate"),
    phase_checks=_phase_checks,
))

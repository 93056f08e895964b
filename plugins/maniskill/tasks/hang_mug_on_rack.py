"""HangMugOnRack: hang the mug on the rack's peg by its handle.

**Task Description**
A mug (a hollow cup of twelve box walls with a rectangular handle loop) stands on the
table; a mug rack (a post with one horizontal peg ending in a small stopper) stands
elsewhere. The Panda grasps the mug around its body from above, lifts it to the peg's
height, brings the handle's opening in line with the peg just beyond its tip, slides the
handle onto the peg and lets go, so the mug hangs from the peg by its handle.

**Randomizations**
- which side (left or right) the rack stands on; the mug is on the other side
- the rack's xy position uniform in x [-0.12, -0.02], |y| in [0.15, 0.22] (the peg
  points away from the robot, +x)
- the mug's xy position uniform in x [-0.1, 0.1], |y| in [0.05, 0.2], its yaw uniform

**Success Conditions**
- the mug is released, off the table (bottom above 3 cm) and its handle's opening is
  around the peg: the opening's centre within 2.5 cm of the peg's axis (xz) and between
  the peg's root and tip along it

**Atomic-Action Sequence**
approach (mug) -> grasp (mug) -> lift (mug) -> transfer (mug, beside the peg tip) -> hang (rack)
"""

from __future__ import annotations

import numpy as np
from mani_skill.utils.registration import register_env

from ..experts.hang_mug_on_rack import expert, grasp_center, hole_center, tip_target
from ..experts.parts_transport import pregrasp_point
from .base import MSTask, register_task
from .parts_transport import cup_shapes, held, lifted, p_of, set_friction, tcp_near
from .scene import LexiTableEnv, box, build_actor, set_pose, yaw_quat


@register_env("HangMugOnRack-v1", max_episode_steps=300)
class HangMugOnRackEnv(LexiTableEnv):
    CUP_RADIUS = 0.03
    CUP_HEIGHT = 0.09
    POST_HALF = 0.01
    PEG_HEIGHT = 0.2
    PEG_HALF = 0.005
    PEG_LENGTH = 0.12
    STOPPER_HALF_Z = 0.008

    def _load_objects(self, options: dict) -> None:
        self.mug = set_friction(build_actor(self.scene, "mug", cup_shapes(self.CUP_RADIUS, self.CUP_HEIGHT,
                                                                          color="azure", handle=True)))
        ph, zp, L = self.POST_HALF, self.PEG_HEIGHT, self.PEG_LENGTH
        top = zp + 0.04
        self.rack = build_actor(self.scene, "mug_rack", [
            box((0.05, 0.05, 0.005), (0, 0, 0.005), "wood"),
            box((ph, ph, top / 2), (0, 0, top / 2), "wood"),
            box((L / 2, self.PEG_HALF, self.PEG_HALF), (ph + L / 2, 0, zp), "wood"),
            box((0.003, self.PEG_HALF, self.STOPPER_HALF_Z), (ph + L - 0.003, 0, zp + self.STOPPER_HALF_Z - 0.005),
                "wood"),
        ], body_type="static")

    def _init_objects(self, rng: np.random.Generator) -> None:
        side = 1.0 if rng.uniform() < 0.5 else -1.0
        set_pose(self.rack, [rng.uniform(-0.12, -0.02), side * rng.uniform(0.15, 0.22), 0.0])
        set_pose(self.mug, [rng.uniform(-0.1, 0.1), -side * rng.uniform(0.05, 0.2), 0.0],
                 yaw_quat(rng.uniform(-np.pi, np.pi)))

    def peg_root(self) -> np.ndarray:
        return p_of(self.rack) + np.array([self.POST_HALF, 0.0, self.PEG_HEIGHT])

    def hung(self) -> bool:
        h = hole_center(self)
        root = self.peg_root()
        d = h - root
        # the contact query (held) last: it costs ~50x the geometry and rarely decides
        return (p_of(self.mug)[2] > 0.03 and np.hypot(d[1], d[2]) < 0.025
                and 0.0 < d[0] < self.PEG_LENGTH - 0.006 and not held(self, self.mug))

    def _success(self) -> bool:
        return self.hung()


def _phase_checks(env):
    return [
        lambda e: tcp_near(e, lambda e2: pregrasp_point(grasp_center(e2)), 0.03, (e.mug,)),
        lambda e: held(e, e.mug),
        lambda e: lifted(e, e.mug, 0.0, 0.03),
        lambda e: held(e, e.mug) and np.linalg.norm(hole_center(e) - tip_target(e)) < 0.03,
        lambda e: e.hung(),
    ]


TASK = register_task(MSTask(
    sim_task="HangMugOnRack-v1",
    env_id="HangMugOnRack-v1",
    instruction="hang the mug on the rack",
    variations=(
        "put the mug on the mug rack by its handle",
        "hang the cup on the peg of the rack",
        "slide the mug's handle onto the rack's peg",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "hang"),
    phase_objects=("mug", "mug", "mug", "mug", "rack"),
    phase_checks=_phase_checks,
))

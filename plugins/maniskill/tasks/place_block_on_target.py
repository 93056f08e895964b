"""PlaceBlockOnTarget: put the block on the target of the named colour.

**Task Description**
An AtomAction extra (a clean place task): a white 4 cm block and three coloured square
target pads (visible, collision-free markers flat on the table); the Panda picks the block
up and sets it down on the pad the instruction names.

**Randomizations**
- the pads' three colours are drawn without repetition from eight RLBench colours; which
  one is the target is uniform (the variation)
- the pads take the x slots (-0.1, 0, 0.1) in order, each with +-2 cm of jitter and y
  uniform in [-0.2, -0.1]; the block's centre is uniform in x [-0.1, 0.1], y [0.08, 0.2],
  its yaw uniform

**Success Conditions**
- the block rests on the table (centre within 1 cm of its resting height) with its centre
  within 3 cm of the target pad's centre, and is not grasped

**Atomic-Action Sequence**
approach (block) -> grasp (block) -> lift (block) -> transfer (block, over the pad) ->
place (target: set down and released)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.place_block_on_target import expert
from . import parts_insertion as parts
from .base import MSTask, register_task
from .scene import LexiTableEnv, box, build_actor, build_marker, set_pose, yaw_quat

PAD_COLORS = ("red", "lime", "blue", "yellow", "cyan", "magenta", "orange", "purple")


@register_env("PlaceBlockOnTarget-v1", max_episode_steps=200)
class PlaceBlockOnTargetEnv(LexiTableEnv):
    """A block and three coloured target pads."""

    BLOCK_HALF = 0.02
    PAD_HALF = 0.04
    PAD_SLOTS_X = (-0.1, 0.0, 0.1)
    PAD_JITTER = 0.02
    PAD_Y = (-0.2, -0.1)
    BLOCK_XY = ((-0.1, 0.1), (0.08, 0.2))

    def _load_objects(self, options: dict):
        h = self.BLOCK_HALF
        self.block = build_actor(self.scene, "block", [box((h, h, h), color="white")],
                                 initial_pose=sapien.Pose([0, 0.15, h]))
        parts.set_friction(self.block, 1.5)
        self.pads = [build_marker(self.scene, f"target_{k}", box((self.PAD_HALF, self.PAD_HALF, 0.001),
                                                               color=PAD_COLORS[k]),
                                  initial_pose=sapien.Pose([x, -0.15, 0.001]))
                     for k, x in enumerate(self.PAD_SLOTS_X)]
        self.pad_colors = list(PAD_COLORS[:3])
        self.target = 0

    def _init_objects(self, rng: np.random.Generator):
        self.pad_colors = [PAD_COLORS[i] for i in rng.choice(len(PAD_COLORS), 3, replace=False)]
        self.target = int(rng.randint(3))
        j = self.PAD_JITTER
        for pad, x, c in zip(self.pads, self.PAD_SLOTS_X, self.pad_colors):
            parts.set_shape_colors(pad, [c])
            set_pose(pad, [x + rng.uniform(-j, j), rng.uniform(*self.PAD_Y), 0.001])
        (x0, x1), (y0, y1) = self.BLOCK_XY
        set_pose(self.block, [rng.uniform(x0, x1), rng.uniform(y0, y1), self.BLOCK_HALF + 1e-4],
                 yaw_quat(rng.uniform(-np.pi, np.pi)))

    def instruction_fields(self) -> dict[str, str]:
        return {"color": self.pad_colors[self.target]}

    # ---- privileged geometry the expert and the phase predicates share
    @property
    def target_marker(self):
        return self.pads[self.target]

    def target_center(self) -> np.ndarray:
        p = parts.np1(self.target_marker.pose.p)
        return np.array([p[0], p[1], 0.0])

    def grasp_point(self) -> np.ndarray:
        return parts.np1(self.block.pose.p)

    def on_target(self) -> bool:
        p = parts.np1(self.block.pose.p)
        return (float(np.linalg.norm(p[:2] - self.target_center()[:2])) < 0.03
                and abs(p[2] - self.BLOCK_HALF) < 0.01)

    def _success(self) -> bool:
        return self.on_target() and not parts.grasping(self, self.block)


def _phase_checks(env):
    block = lambda e: e.block  # noqa: E731
    return [
        parts.approached(block, lambda e: e.grasp_point(), dz=(0.02, 0.12)),
        parts.held(block),
        parts.lifted(block, lambda e: e.BLOCK_HALF, margin=0.04),
        parts.carried_to(block, lambda e: e.target_center(), xy_tol=0.02, min_dz=env.BLOCK_HALF + 0.02),
        parts.released_and(block, lambda e: e.on_target()),
    ]


TASK = register_task(MSTask(
    sim_task="PlaceBlockOnTarget-v1",
    env_id="PlaceBlockOnTarget-v1",
    instruction="place the block on the {color} target",
    variations=(
        "put the white block onto the {color} pad",
        "pick up the block and set it down on the {color} square",
        "move the block to the {color} target",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "place"),
    phase_objects=("block", "block", "block", "block", "target"),
    phase_checks=_phase_checks,
))

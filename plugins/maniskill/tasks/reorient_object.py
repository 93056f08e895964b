"""ReorientObject: stand the lying block upright on the target pad.

**Task Description**
An AtomAction extra for the rotate action: a 10 cm block with a 4 cm square section lies
on its side on the table; the Panda grasps it across its middle, lifts it, turns it a
quarter turn about the fingers' closing axis while holding it (so its long axis becomes
vertical), carries it over a visible target pad and stands it on its end there.

**Randomizations**
- the block's centre is uniform in x [-0.1, 0.04], y [0.06, 0.16]; its long axis lies
  horizontally, within +-0.5 rad of the direction away from the robot's base (the
  quarter turn leaves the hand reaching forward, horizontal; a block lying across the
  arm's direction would need the hand turned sideways, so its yaw is not randomized
  further: a simplification)
- the pad's centre is uniform in x [-0.04, 0.08], y [-0.16, -0.08]

**Success Conditions**
- the block stands upright (its long axis within 10 degrees of vertical, either
  end down) on the table
  with its centre within 3 cm of the pad's centre, and is not grasped

**Atomic-Action Sequence**
approach (block) -> grasp (block) -> lift (block) -> rotate (block: a quarter turn, to
upright) -> transfer (block, over the pad, squared to vertical) -> place (pad: stood on
its end, released)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.reorient_object import expert
from . import parts_insertion as parts
from .base import MSTask, register_task
from .scene import LexiTableEnv, box, build_actor, build_marker, set_pose, yaw_quat

#: a quarter turn about x: the block's long (local z) axis lies horizontally
LYING = (float(np.cos(np.pi / 4)), float(np.sin(np.pi / 4)), 0.0, 0.0)


@register_env("ReorientObject-v1", max_episode_steps=200)
class ReorientObjectEnv(LexiTableEnv):
    """A long block lying on its side and a target pad to stand it on."""

    BLOCK_HALF = (0.02, 0.02, 0.05)  # the long axis is the block's local z
    BLOCK_MASS = 0.04
    PAD_HALF = 0.04
    BLOCK_YAW = 0.5
    ROBOT_BASE_X = -0.615
    BLOCK_XY = ((-0.1, 0.04), (0.06, 0.16))
    PAD_XY = ((-0.04, 0.08), (-0.16, -0.08))

    def _load_objects(self, options: dict):
        self.block = build_actor(self.scene, "block", [box(self.BLOCK_HALF, color="purple")],
                                 initial_pose=sapien.Pose([0, 0.1, 0.02], LYING))
        parts.set_friction(self.block, 2.5)  # a firm hold through the quarter turn
        parts.set_mass(self.block, self.BLOCK_MASS)
        self.pad = build_marker(self.scene, "target_pad", box((self.PAD_HALF, self.PAD_HALF, 0.001), color="lime"),
                                initial_pose=sapien.Pose([0.02, -0.12, 0.001]))

    def _init_objects(self, rng: np.random.Generator):
        (x0, x1), (y0, y1) = self.BLOCK_XY
        x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
        # the long axis points away from the robot's base (radially), within +-BLOCK_YAW
        radial = np.arctan2(y, x - self.ROBOT_BASE_X)
        yaw = np.pi / 2 + radial + rng.uniform(-self.BLOCK_YAW, self.BLOCK_YAW)
        q = (sapien.Pose(q=yaw_quat(yaw)) * sapien.Pose(q=LYING)).q
        set_pose(self.block, [x, y, self.BLOCK_HALF[1] + 1e-4], q)
        (x0, x1), (y0, y1) = self.PAD_XY
        set_pose(self.pad, [rng.uniform(x0, x1), rng.uniform(y0, y1), 0.001])

    # ---- privileged geometry the expert and the phase predicates share
    def pad_center(self) -> np.ndarray:
        p = parts.np1(self.pad.pose.p)
        return np.array([p[0], p[1], 0.0])

    def grasp_point(self) -> np.ndarray:
        """Where the expert grasps: 4 mm above the block's centre (fingertips clear the table)."""
        return parts.np1(self.block.pose.p) + [0.0, 0.0, 0.004]

    def upright(self, tol: float = np.radians(10)) -> bool:
        """Whether the block's long axis is within ``tol`` of vertical (either end down:
        the block is symmetric)."""
        t = parts.tilt_of(parts.pose1(self.block).q)
        return min(t, np.pi - t) < tol

    def tilt_from_lying(self) -> float:
        """How far (rad) the block's long axis has turned up out of the horizontal."""
        t = parts.tilt_of(parts.pose1(self.block).q)
        return abs(np.pi / 2 - t)

    def stood_on_pad(self) -> bool:
        p = parts.np1(self.block.pose.p)
        return (self.upright() and float(np.linalg.norm(p[:2] - self.pad_center()[:2])) < 0.03
                and abs(p[2] - self.BLOCK_HALF[2]) < 0.01)

    def _success(self) -> bool:
        return self.stood_on_pad() and not parts.grasping(self, self.block)


def _phase_checks(env):
    block = lambda e: e.block  # noqa: E731
    carried = parts.carried_to(block, lambda e: e.pad_center(), xy_tol=0.02, min_dz=env.BLOCK_HALF[2] + 0.01)
    return [
        parts.approached(block, lambda e: e.grasp_point(), dz=(0.02, 0.12)),
        parts.held(block),
        parts.lifted(block, lambda e: e.BLOCK_HALF[1], margin=0.08),
        # rotate: held and turned most of the way up (the transfer squares it exactly)
        lambda e: parts.grasping(e, e.block) and e.tilt_from_lying() > np.radians(60),
        lambda e: carried(e) and e.upright(),
        parts.released_and(block, lambda e: e.stood_on_pad()),
    ]


TASK = register_task(MSTask(
    sim_task="ReorientObject-v1",
    env_id="ReorientObject-v1",
    instruction="stand the block upright on the green pad",
    variations=(
        "pick up the lying block, turn it upright and put it on the green square",
        "reorient the block so it stands on its end on the green target",
        "set the block upright on the green pad",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "rotate", "transfer", "place"),
    phase_objects=("block", "block", "block", "block", "block", "target pad"),
    phase_checks=_phase_checks,
))

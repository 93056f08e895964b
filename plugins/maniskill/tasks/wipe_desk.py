"""WipeDesk: grasp a sponge and wipe the dirt spots off the marked patch of the desk.

**Task Description**
A sponge lies on the table near the robot; a few flat dirt spots (thin 2 cm squares,
dynamic bodies) lie on a marked blue patch of the desk. The Panda grasps the sponge,
lifts it, sets it down on the table at the patch's right edge and wipes across the patch
to its left edge, pushing every dirt spot off the patch (RLBench's ``wipe_desk``, where
the sponge's passage removes the dirt; here the dirt is physically pushed away, so the
success test is a plain read of where the spots are).

**Randomizations**
- the patch's centre: x uniform in [-0.02, 0.04], y in [-0.06, 0.02] (patch 7 x 12 cm)
- the number of dirt spots: 3 or 4; each spot uniform over the patch (x within 2.2 cm of
  its centre line, y within 4 cm of its centre; spots at least 2.6 cm apart), yaw uniform
- the sponge's centre: x uniform in [-0.20, -0.16], y in [-0.10, 0.10], yaw +- 0.2 rad

**Success Conditions**
- every dirt spot's centre is off the patch (outside its rectangle) and on the table top

**Atomic-Action Sequence**
approach (sponge) -> grasp (sponge) -> lift (sponge) -> transfer (sponge, down on the table
at the patch's edge) -> wipe (desk, one stroke across the patch with the sponge on the table)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.wipe_desk import PRE_GRASP, expert, sponge_grasp_pose, stroke_start
from .base import MSTask, register_task
from .parts_surface import MaterialScene, flat_square, grasping, held_above, np3, put_marker, tcp_near
from .scene import LexiTableEnv, box, build_actor, yaw_quat


@register_env("WipeDesk-v1", max_episode_steps=300)
class WipeDeskEnv(LexiTableEnv):
    SPONGE_HALF = (0.04, 0.025, 0.015)
    DIRT_HALF = (0.01, 0.01, 0.002)
    MAX_DIRT = 4
    PATCH_HALF = (0.035, 0.06)
    PATCH_X = (-0.02, 0.04)
    PATCH_Y = (-0.06, 0.02)
    DIRT_SPREAD = (0.022, 0.04)
    DIRT_MIN_GAP = 0.026
    SPONGE_X = (-0.20, -0.16)
    SPONGE_Y = (-0.10, 0.10)
    SPONGE_YAW = 0.2

    def _load_objects(self, options):
        ms = MaterialScene(self.scene)
        self.sponge = build_actor(ms, "sponge", [box(self.SPONGE_HALF, color="yellow", friction=1.5)],
                                  initial_pose=sapien.Pose([-0.18, 0, self.SPONGE_HALF[2]]), density=200)
        self.all_dirt = [build_actor(ms, f"dirt_{i}", [box(self.DIRT_HALF, color="brown", friction=0.4)],
                                     initial_pose=sapien.Pose([0.3, -0.3 + 0.05 * i, self.DIRT_HALF[2]]),
                                     density=800)
                         for i in range(self.MAX_DIRT)]
        self.patch = flat_square(self.scene, "patch", self.PATCH_HALF, "azure")

    def _init_objects(self, rng):
        self.patch_c = np.array([rng.uniform(*self.PATCH_X), rng.uniform(*self.PATCH_Y), 0.0])
        put_marker(self.patch, *self.patch_c[:2])
        n = 3 + int(rng.randint(2))
        spots: list[np.ndarray] = []
        while len(spots) < n:
            p = self.patch_c[:2] + rng.uniform(-1, 1, 2) * self.DIRT_SPREAD
            if all(np.linalg.norm(p - s) >= self.DIRT_MIN_GAP for s in spots):
                spots.append(p)
        self.dirt = self.all_dirt[:n]
        for d, p in zip(self.dirt, spots):
            d.set_pose(sapien.Pose([p[0], p[1], self.DIRT_HALF[2]], yaw_quat(rng.uniform(0, np.pi / 2))))
        for k, d in enumerate(self.all_dirt[n:]):  # unused spots wait far off the crop and every view
            d.set_pose(sapien.Pose([-0.5, 0.8 + 0.05 * k, self.DIRT_HALF[2]]))
        self.sponge.set_pose(sapien.Pose([rng.uniform(*self.SPONGE_X), rng.uniform(*self.SPONGE_Y),
                                          self.SPONGE_HALF[2]], yaw_quat(rng.uniform(-self.SPONGE_YAW,
                                                                                     self.SPONGE_YAW))))

    def instruction_fields(self):
        return {}

    def on_patch(self, p: np.ndarray) -> bool:
        d = np.abs(np.asarray(p[:2]) - self.patch_c[:2])
        return bool(d[0] <= self.PATCH_HALF[0] and d[1] <= self.PATCH_HALF[1])

    def _success(self):
        return all((not self.on_patch(np3(d.pose.p))) and abs(float(np3(d.pose.p)[2]) - self.DIRT_HALF[2]) < 0.01
                   for d in self.dirt)


def _phase_checks(env):
    def at_start(e):
        return grasping(env, env.sponge) and \
            float(np.linalg.norm(np3(env.sponge.pose.p) - np.asarray(stroke_start(env).p))) < 0.03

    return [
        lambda e: tcp_near(env, np.asarray(sponge_grasp_pose(env).p) + [0, 0, PRE_GRASP]),
        lambda e: grasping(env, env.sponge),
        lambda e: held_above(env, env.sponge, env.SPONGE_HALF[2]),
        at_start,
        lambda e: env._success(),
    ]


TASK = register_task(MSTask(
    sim_task="WipeDesk-v1",
    env_id="WipeDesk-v1",
    instruction="wipe dirt off the desk",
    variations=(
        "use the sponge to wipe the dirt off the blue patch",
        "pick up the sponge and clean the dirt spots off the desk",
        "grab the yellow sponge and wipe the desk clean",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "wipe"),
    phase_objects=("sponge", "sponge", "sponge", "sponge", "desk"),
    phase_checks=_phase_checks,
))

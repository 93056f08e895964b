"""OpenJar: twist the lid off the jar of the named colour and lift it away.

**Task Description**
Two jars of different colours stand on the table, each closed by a grey lid (the same
jars and lids as CloseJar: a disc, a plug in the jar's mouth, a knob and a black stripe
that shows the lid's turn). The Panda grasps the named jar's lid by its knob, twists it
counter-clockwise with its wrist while it stays seated, then lifts it off.

Simplification (documented, as in CloseJar): the jars have no thread, so "unscrewing" is
a counter-clockwise turn of at least ``MIN_TWIST`` while the lid sits on the jar, and the
lid counts as off once it is lifted clear of the rim after that turn.

**Randomizations**
- the two jars' colours: two distinct colours of ``PALETTE``; which jar is the target
  (the instruction names its colour), uniform
- the jars' xy uniform in x in [-0.1, 0.15], y in [-0.2, 0.2], at least 0.15 m apart;
  each lid's yaw on its jar uniform

**Success Conditions**
- the target lid was turned counter-clockwise (seen from above) by at least
  ``MIN_TWIST`` while seated, and its centre is now at least ``OFF_HEIGHT`` above its
  seated height

**Atomic-Action Sequence**
approach (lid) -> grasp (lid) -> rotate (lid, the twist) -> lift (lid, off the jar)
"""

from __future__ import annotations

from typing import Any

import numpy as np
from mani_skill.utils.registration import register_env

from ..experts.close_jar import pregrasp_pose
from ..experts.open_jar import expert
from .base import MSTask, register_task
from .close_jar import JarSceneMixin
from .parts_mechanisms import tcp_near
from .scene import LexiTableEnv, set_pose, yaw_quat


@register_env("OpenJar-v1", max_episode_steps=300)
class OpenJarEnv(JarSceneMixin, LexiTableEnv):
    """Two closed jars; open the named one."""

    #: How far above its seat the lid's centre must be for the jar to count as open.
    OFF_HEIGHT = 0.03

    def _load_objects(self, options: dict):
        self._load_jars(n_lids=2)
        self.unscrewed = False

    def _init_objects(self, rng: np.random.Generator):
        self._draw_jars(rng)
        for jar, lid in zip(self.jars, self.lids):
            c = jar.pose.sp.p
            set_pose(lid, [c[0], c[1], c[2] + self.seated_z() + 0.001], yaw_quat(float(rng.uniform(-np.pi, np.pi))))
            lid.set_linear_velocity(np.zeros(3))
            lid.set_angular_velocity(np.zeros(3))
        self.lid = self.lids[self.target]
        self.unscrewed = False

    def evaluate(self):
        self.twist.update(self.lid_pose(), self.lid_seated())
        if self.twist.total >= self.MIN_TWIST:  # counter-clockwise is a positive turn about +z
            self.unscrewed = True
        return super().evaluate()

    def lid_lifted(self) -> bool:
        return self.lid_offset()[1] > self.OFF_HEIGHT

    def _success(self) -> bool:
        return self.unscrewed and self.lid_lifted()

    def debug_state(self) -> str:
        dxy, dz = self.lid_offset()
        return f"dxy={dxy:.4f} dz={dz:.4f} twist={np.degrees(self.twist.total):.1f} unscrewed={self.unscrewed} held={self.lid_held()}"


def phase_checks(env: Any) -> list:
    return [
        lambda env: tcp_near(env, pregrasp_pose(env.unwrapped)),
        lambda env: env.unwrapped.lid_held(),
        lambda env: env.unwrapped.unscrewed and env.unwrapped.lid_held(),
        lambda env: env.unwrapped.lid_held() and env.unwrapped.lid_lifted(),
    ]


TASK = register_task(MSTask(
    sim_task="OpenJar-v1",
    env_id="OpenJar-v1",
    instruction="open the {color} jar",
    variations=(
        "unscrew the lid of the {color} jar and take it off",
        "twist the lid off the {color} jar",
        "take the lid off the {color} jar",
    ),
    expert=expert,
    phases=("approach", "grasp", "rotate", "lift"),
    phase_objects=("lid", "lid", "lid", "lid"),
    phase_checks=phase_checks,
))

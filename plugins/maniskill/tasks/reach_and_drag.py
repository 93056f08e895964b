"""ReachAndDrag: pick up a stick and use it to drag a cube onto the target of a named colour.

**Task Description**
A long thin stick lies on the table beside a cube that stands out of the way, further
from the robot; three flat coloured target squares lie in a row on the robot's side. The
Panda grasps the stick near one end (the one that will be on its own side of the drag), lifts it, brings it behind the cube (on the far side
from the named target, the stick turned across the drag direction and lowered to just
above the table) and drags the cube with it across the table onto that target, as in
RLBench's ``reach_and_drag`` (whose variation is the target colour).

**Randomizations**
- the cube's xy is uniform in x [0.04, 0.10], y [-0.08, 0.06]
- the stick (28 x 4 x 2 cm, lying along y) has x in [-0.02, 0.02], centre y in [0.17, 0.21],
  yaw 90 degrees +- 0.15 rad
- three of six colours are drawn and shuffled over the target positions
  (x = -0.14, y = -0.15, 0, 0.15); the named target is uniform over the three

**Success Conditions**
- the cube's centre lies within the named target square (half size 0.05 m) and the cube
  rests on the table

**Atomic-Action Sequence**
approach (stick) -> grasp (stick) -> lift (stick) -> transfer (stick, over the far side of
the cube) -> transfer (stick, lowered behind the cube) -> slide (cube, dragged by the
stick onto the target; the stick stays on the table-top plane: contact-maintained sliding)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.reach_and_drag import behind_point, expert, stick_grasp_pose
from .base import MSTask, register_task
from .parts_surface import (MaterialScene, flat_square, grasping, held_above, in_square, np3, on_table, put_marker,
                            tcp_near)
from .scene import LexiTableEnv, box, build_actor, yaw_quat


@register_env("ReachAndDrag-v1", max_episode_steps=300)
class ReachAndDragEnv(LexiTableEnv):
    CUBE_HALF = 0.02
    STICK_HALF = (0.14, 0.02, 0.01)
    TARGET_HALF = 0.05
    CUBE_X = (0.04, 0.10)
    CUBE_Y = (-0.08, 0.06)
    STICK_X = (-0.02, 0.02)
    STICK_Y = (0.17, 0.21)
    STICK_YAW_NOISE = 0.15
    TARGET_X = -0.14
    TARGET_YS = (-0.15, 0.0, 0.15)
    COLOR_NAMES = ("red", "green", "blue", "yellow", "cyan", "magenta")
    COLOR_RGB = {"red": "red", "green": "lime", "blue": "blue", "yellow": "yellow", "cyan": "cyan",
                 "magenta": "magenta"}

    def _load_objects(self, options):
        ms = MaterialScene(self.scene)
        self.cube = build_actor(ms, "cube", [box([self.CUBE_HALF] * 3, color="white", friction=0.4)],
                                initial_pose=sapien.Pose([0, 0, self.CUBE_HALF]), density=500)
        self.stick = build_actor(ms, "stick", [box(self.STICK_HALF, color="wood", friction=1.5)],
                                 initial_pose=sapien.Pose([0, 0.2, self.STICK_HALF[2]]), density=400)
        self.targets = {c: flat_square(self.scene, f"target_{c}", self.TARGET_HALF, self.COLOR_RGB[c])
                        for c in self.COLOR_NAMES}

    def _init_objects(self, rng):
        self.cube.set_pose(sapien.Pose([rng.uniform(*self.CUBE_X), rng.uniform(*self.CUBE_Y), self.CUBE_HALF]))
        yaw = np.pi / 2 + rng.uniform(-self.STICK_YAW_NOISE, self.STICK_YAW_NOISE)
        self.stick.set_pose(sapien.Pose([rng.uniform(*self.STICK_X), rng.uniform(*self.STICK_Y), self.STICK_HALF[2]],
                                        yaw_quat(yaw)))
        colors = [self.COLOR_NAMES[i] for i in rng.choice(len(self.COLOR_NAMES), 3, replace=False)]
        self.target_xy = {}
        for c in self.COLOR_NAMES:  # the unused markers are parked under the table
            put_marker(self.targets[c], 0.0, 0.0)
            self.targets[c].set_pose(sapien.Pose([0, 0, -1.0]))
        for c, y in zip(colors, self.TARGET_YS):
            self.target_xy[c] = np.array([self.TARGET_X, y, 0.0])
            put_marker(self.targets[c], self.TARGET_X, y)
        self.color = colors[int(rng.randint(3))]
        self.grasp_s = None  # where the expert grasped the stick (along its axis), set at grasp

    def instruction_fields(self):
        return {"color": self.color}

    @property
    def goal(self) -> np.ndarray:
        return self.target_xy[self.color]

    def _success(self):
        return in_square(np3(self.cube.pose.p), self.goal, self.TARGET_HALF) and on_table(self.cube, self.CUBE_HALF)


def _phase_checks(env):
    rest_z = env.STICK_HALF[2]

    def near_behind(dz, tol):
        def check(e):
            if not grasping(env, env.stick):
                return False
            target = behind_point(env) + [0.0, 0.0, dz]
            return float(np.linalg.norm(np3(env.stick.pose.p)[:2] - target[:2])) < tol and \
                abs(float(np3(env.stick.pose.p)[2]) - target[2]) < tol
        return check

    from ..experts.reach_and_drag import HOVER, PRE_GRASP

    return [
        lambda e: tcp_near(env, np.asarray(stick_grasp_pose(env).p) + [0, 0, PRE_GRASP]),
        lambda e: grasping(env, env.stick),
        lambda e: held_above(env, env.stick, rest_z),
        near_behind(HOVER, 0.04),
        near_behind(0.0, 0.03),
        lambda e: env._success(),
    ]


TASK = register_task(MSTask(
    sim_task="ReachAndDrag-v1",
    env_id="ReachAndDrag-v1",
    instruction="use the stick to drag the cube onto the {color} target",
    variations=(
        "pick up the stick and pull the cube onto the {color} square with it",
        "grab the stick, reach behind the cube and drag it to the {color} target",
        "drag the white cube onto the {color} square using the stick",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "transfer", "slide"),
    phase_objects=("stick", "stick", "stick", "stick", "stick", "cube"),
    phase_checks=_phase_checks,
))

"""SweepToDustpanOfSize: grasp a broom and sweep the dirt into the tall or the short dustpan.

**Task Description**
A broom (a handle with a crosswise head, built from boxes) lies on the table to the
robot's left; four small dirt cubes lie in a cluster in front of the robot; two dustpans
stand side by side beyond the dirt, each turned to face it, each a low floor reached by a
gentle ramp, with side and back walls: the tall dustpan's walls are 7 cm high, the short
one's 2.5 cm. The Panda grasps the broom by its handle, lifts it, turns it so that the
head lies across the named dustpan's axis behind the dirt, lowers the head to just above
the table and sweeps the dirt forward, up the ramp, into the dustpan, as in RLBench's ``sweep_to_dustpan_of_size`` (variation: which
dustpan, tall or short).

**Randomizations**
- which side (left / right) the tall dustpan is on; which one is named (tall / short)
- the dirt cluster's centre: x uniform in [-0.06, -0.02], y in [-0.015, 0.015]; four
  cubes in a 2 x 2 block (2.4 cm pitch), each jittered by up to 3 mm
- the broom's centre: x uniform in [-0.12, -0.08], y in [0.19, 0.23], yaw +- 0.1 rad
- the dustpans stand at (0.18, +-0.14), each turned toward the nominal dirt centre

**Success Conditions**
- every dirt cube's centre lies over the named dustpan's floor (its ramp's top edge to its
  back wall, between its side walls), below 4 cm

**Atomic-Action Sequence**
approach (broom) -> grasp (broom) -> lift (broom) -> transfer (broom, over the start of
the sweep) -> transfer (broom, head lowered behind the dirt) -> wipe (dirt, swept along
the table into the dustpan)

Sweeping is labelled *wipe*: by the Atomic-Action Standard a wipe keeps continuous
surface contact through a held tool while sweeping across a region in a cleaning
motion, which is what the broom does to the table; *slide* would be moving an object or
mechanism along its constrained axis while holding or firmly contacting it, and the dirt
is neither held nor constrained.
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.sweep_to_dustpan_of_size import HOVER, PRE_GRASP, broom_grasp_pose, expert, sweep_start
from .base import MSTask, register_task
from .parts_surface import MaterialScene, grasping, held_above, np3, tcp_near
from .scene import LexiTableEnv, box, build_actor, yaw_quat


def _ramp(x0: float, x1: float, h: float, half_y: float, t: float, color: str):
    """A thin box whose top face rises from (x0, z=0) to (x1, z=h) (local x)."""
    alpha = float(np.arctan2(h, x1 - x0))
    half_len = 0.5 * float(np.hypot(x1 - x0, h))
    mid = np.array([(x0 + x1) / 2, 0.0, h / 2])
    normal = np.array([-np.sin(alpha), 0.0, np.cos(alpha)])
    q = (np.cos(-alpha / 2), 0.0, np.sin(-alpha / 2), 0.0)
    return box([half_len, half_y, t], p=mid - t * normal, q=q, color=color)


@register_env("SweepToDustpanOfSize-v1", max_episode_steps=300)
class SweepToDustpanOfSizeEnv(LexiTableEnv):
    DIRT_HALF = 0.008
    N_DIRT = 4
    HANDLE_HALF = (0.1, 0.02, 0.01)
    HEAD_HALF = (0.015, 0.065, 0.02)
    #: dustpan floor half sizes (local x = into the pan, y = across), floor / ramp height
    PAN_FLOOR = (0.045, 0.085)
    PAN_H = 0.004
    RAMP_LEN = 0.04
    WALL_T = 0.0025
    WALL_H = {"tall": 0.07, "short": 0.025}
    PAN_X = 0.18
    PAN_Y = 0.14
    DIRT_X = (-0.06, -0.02)
    DIRT_Y = (-0.015, 0.015)
    DIRT_PITCH = 0.024
    DIRT_JITTER = 0.003
    BROOM_X = (-0.12, -0.08)
    BROOM_Y = (0.19, 0.23)
    BROOM_YAW = 0.1

    def _load_objects(self, options):
        ms = MaterialScene(self.scene)
        hx, hy, hz = self.HANDLE_HALF
        self.broom = build_actor(ms, "broom", [
            box(self.HANDLE_HALF, color="wood", friction=1.5),
            box(self.HEAD_HALF, p=[hx + self.HEAD_HALF[0], 0.0, self.HEAD_HALF[2] - hz], color="yellow"),
        ], initial_pose=sapien.Pose([-0.18, 0, hz]), density=200)
        self.dirt = [build_actor(ms, f"dirt_{i}", [box([self.DIRT_HALF] * 3, color="black", friction=0.3)],
                                 initial_pose=sapien.Pose([0.0, 0.03 * i, self.DIRT_HALF]), density=600)
                     for i in range(self.N_DIRT)]
        fx, fy = self.PAN_FLOOR
        self.pans = {}
        for size, h in self.WALL_H.items():
            shapes = [
                box([fx, fy, self.PAN_H / 2], p=[0, 0, self.PAN_H / 2], color="gray"),
                _ramp(-fx - self.RAMP_LEN, -fx, self.PAN_H, fy, 0.002, "gray"),
                box([self.WALL_T, fy + 2 * self.WALL_T, h / 2], p=[fx + self.WALL_T, 0, h / 2], color="silver"),
            ]
            for s in (-1, 1):
                shapes.append(box([fx, self.WALL_T, h / 2], p=[0, s * (fy + self.WALL_T), h / 2], color="silver"))
            self.pans[size] = build_actor(self.scene, f"dustpan_{size}", shapes, body_type="kinematic",
                                          initial_pose=sapien.Pose([0, 0.3 if size == "tall" else -0.3, 0]))

    def _init_objects(self, rng):
        tall_left = bool(rng.randint(2))
        self.size = ("tall", "short")[int(rng.randint(2))]
        self.pan_pose = {}
        for size in self.WALL_H:
            left = (size == "tall") == tall_left
            y = self.PAN_Y if left else -self.PAN_Y
            # local +x points into the pan, away from the nominal dirt centre
            yaw = np.arctan2(y, self.PAN_X - np.mean(self.DIRT_X))
            pose = sapien.Pose([self.PAN_X, y, 0.0], yaw_quat(yaw))
            self.pans[size].set_pose(pose)
            self.pan_pose[size] = pose
        c = np.array([rng.uniform(*self.DIRT_X), rng.uniform(*self.DIRT_Y)])
        h = self.DIRT_PITCH / 2
        for d, (ox, oy) in zip(self.dirt, [(-h, -h), (-h, h), (h, -h), (h, h)]):
            p = c + [ox, oy] + rng.uniform(-self.DIRT_JITTER, self.DIRT_JITTER, 2)
            d.set_pose(sapien.Pose([p[0], p[1], self.DIRT_HALF]))
        self.dirt_center = np.array([c[0], c[1], self.DIRT_HALF])
        yaw = rng.uniform(-self.BROOM_YAW, self.BROOM_YAW)
        self.broom.set_pose(sapien.Pose([rng.uniform(*self.BROOM_X), rng.uniform(*self.BROOM_Y),
                                         self.HANDLE_HALF[2]], yaw_quat(yaw)))

    def instruction_fields(self):
        return {"size": self.size}

    @property
    def pan(self) -> sapien.Pose:
        """The named dustpan's pose (local x into the pan)."""
        return self.pan_pose[self.size]

    def in_pan(self, p: np.ndarray, size: str | None = None) -> bool:
        pose = self.pan_pose[size or self.size]
        local = pose.inv() * sapien.Pose(np.asarray(p, dtype=np.float64))
        fx, fy = self.PAN_FLOOR
        x, y, z = local.p
        return bool(-fx - 0.005 <= x <= fx and abs(y) <= fy and z < 0.04)

    def _success(self):
        return all(self.in_pan(np3(d.pose.p)) for d in self.dirt)


def _phase_checks(env):
    rest_z = env.HANDLE_HALF[2]

    def near_start(dz, tol):
        def check(e):
            if not grasping(env, env.broom):
                return False
            target = sweep_start(env).p + np.array([0.0, 0.0, dz])
            return float(np.linalg.norm(np3(env.broom.pose.p) - target)) < tol
        return check

    return [
        lambda e: tcp_near(env, np.asarray(broom_grasp_pose(env).p) + [0, 0, PRE_GRASP]),
        lambda e: grasping(env, env.broom),
        lambda e: held_above(env, env.broom, rest_z),
        near_start(HOVER, 0.04),
        near_start(0.0, 0.03),
        lambda e: env._success(),
    ]


TASK = register_task(MSTask(
    sim_task="SweepToDustpanOfSize-v1",
    env_id="SweepToDustpanOfSize-v1",
    instruction="sweep dirt to the {size} dustpan",
    variations=(
        "use the broom to brush the dirt into the {size} dustpan",
        "pick up the broom and sweep the dirt cubes into the {size} dustpan",
        "grab the broom and clean the dirt into the {size} pan",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "transfer", "wipe"),
    phase_objects=("broom", "broom", "broom", "broom", "broom", "dirt"),
    phase_checks=_phase_checks,
))

"""BasketballInHoop: pick up the ball and drop it through the hoop.

**Task Description**
RLBench's ``basketball_in_hoop``: a ball lies on the table in front of a basketball hoop
(a ring on a post, with a backboard); the Panda picks up the ball and drops it through
the ring. Here the ball (5 cm, orange) rests on a small tee (a frame of four boxes, so it
cannot roll away before it is grasped); the hoop is a kinematic actor: a post and a
backboard on the far side, an octagonal ring of boxes (12 cm across inside) at 20 cm,
a short net (four thin walls hanging under the ring) and a low basket on the table
under it that catches the ball.

**Randomizations**
- the hoop's ring centre is uniform in x [0.02, 0.1], y [-0.2, -0.13] (the backboard
  always behind it, on the +x side); the ball's tee in x [-0.12, 0.04], y [0.1, 0.2]

**Success Conditions**
- the ball is below the ring, inside the ring's footprint (within the basket's walls)
  and not grasped: it went through the hoop

**Atomic-Action Sequence**
approach (ball) -> grasp (ball) -> lift (ball) -> transfer (ball, over the hoop) ->
place (hoop: lowered onto the ring's opening and released, so it drops through)
"""

from __future__ import annotations

import numpy as np
import sapien
from mani_skill.utils.registration import register_env

from ..experts.basketball_in_hoop import expert
from . import parts_insertion as parts
from .base import MSTask, register_task
from .scene import LexiTableEnv, box, build_actor, set_pose, sphere


@register_env("BasketballInHoop-v1", max_episode_steps=200)
class BasketballInHoopEnv(LexiTableEnv):
    """A ball on a tee and a hoop with a backboard, a net and a basket under the ring."""

    BALL_RADIUS = 0.025
    BALL_MASS = 0.05
    TEE_INNER = 0.015
    TEE_HALF_H = 0.008
    RING_APOTHEM = 0.06
    RING_WALL = 0.01
    RING_HALF_H = 0.006
    RING_Z = 0.2  # the ring's centre height
    NET_BOTTOM = 0.11
    BASKET_INNER = 0.06
    BASKET_HALF_H = 0.02
    HOOP_XY = ((0.02, 0.1), (-0.2, -0.13))  # clear of the hand at its start pose (z ~0.17)
    BALL_XY = ((-0.12, 0.04), (0.1, 0.2))

    def _load_objects(self, options: dict):
        r = self.BALL_RADIUS
        self.ball = build_actor(self.scene, "ball", [sphere(r, color="orange")],
                                initial_pose=sapien.Pose([0, 0.15, self.ball_rest_z()]))
        parts.set_friction(self.ball, 2.0)
        parts.set_mass(self.ball, self.BALL_MASS)
        self.tee = build_actor(self.scene, "tee", parts.frame_shapes(self.TEE_INNER, self.TEE_INNER, 0.008,
                                                                     self.TEE_HALF_H, (0, 0, self.TEE_HALF_H), "white"),
                               body_type="kinematic", initial_pose=sapien.Pose([0, 0.15, 0]))
        a, w, zr = self.RING_APOTHEM, self.RING_WALL, self.RING_Z
        shapes = parts.polygon_ring(8, a, w, self.RING_HALF_H, (0, 0, zr), "orange", phase=np.pi / 8)
        # net: four thin walls under the ring, just outside its opening
        nh = (zr - self.NET_BOTTOM) / 2
        shapes += parts.frame_shapes(a + 0.002, a + 0.002, 0.003, nh, (0, 0, self.NET_BOTTOM + nh), "white")
        # basket on the table under the net
        shapes += parts.frame_shapes(self.BASKET_INNER, self.BASKET_INNER, 0.01, self.BASKET_HALF_H,
                                     (0, 0, self.BASKET_HALF_H), "gray")
        bx = a + w + 0.03  # backboard and post behind the ring (+x)
        shapes.append(box((0.008, 0.1, 0.07), (bx, 0, zr + 0.04), "white"))
        shapes.append(box((0.012, 0.012, (zr - 0.03) / 2), (bx + 0.02, 0, (zr - 0.03) / 2), "gray"))
        shapes.append(box((0.012, 0.012, 0.02), (bx + 0.01, 0, zr - 0.03), "gray"))  # post-to-board bracket
        self.hoop = build_actor(self.scene, "hoop", shapes, body_type="kinematic",
                                initial_pose=sapien.Pose([0.04, -0.1, 0]))

    def ball_rest_z(self) -> float:
        """The ball's centre height on its tee."""
        return 2 * self.TEE_HALF_H + float(np.sqrt(self.BALL_RADIUS ** 2 - (self.TEE_INNER + 0.002) ** 2))

    def _init_objects(self, rng: np.random.Generator):
        (x0, x1), (y0, y1) = self.HOOP_XY
        set_pose(self.hoop, [rng.uniform(x0, x1), rng.uniform(y0, y1), 0.0])
        (x0, x1), (y0, y1) = self.BALL_XY
        x, y = rng.uniform(x0, x1), rng.uniform(y0, y1)
        set_pose(self.tee, [x, y, 0.0])
        set_pose(self.ball, [x, y, self.ball_rest_z() + 0.002])

    # ---- privileged geometry the expert and the phase predicates share
    def ring_center(self) -> np.ndarray:
        return np.asarray((parts.pose1(self.hoop) * sapien.Pose([0, 0, self.RING_Z])).p)

    def grasp_point(self) -> np.ndarray:
        return parts.np1(self.ball.pose.p)

    def through_hoop(self) -> bool:
        p = parts.np1(self.ball.pose.p)
        c = self.ring_center()
        return (bool(np.all(np.abs(p[:2] - c[:2]) < self.BASKET_INNER))
                and p[2] < self.NET_BOTTOM and p[2] < c[2] - 0.05)

    def _success(self) -> bool:
        return self.through_hoop() and not parts.grasping(self, self.ball)


def _phase_checks(env):
    ball = lambda e: e.ball  # noqa: E731
    return [
        parts.approached(ball, lambda e: e.grasp_point(), dz=(0.02, 0.12)),
        parts.held(ball),
        parts.lifted(ball, lambda e: e.ball_rest_z(), margin=0.05),
        parts.carried_to(ball, lambda e: e.ring_center(), xy_tol=0.02, min_dz=env.BALL_RADIUS + 0.01),
        parts.released_and(ball, lambda e: e.through_hoop()),
    ]


TASK = register_task(MSTask(
    sim_task="BasketballInHoop-v1",
    env_id="BasketballInHoop-v1",
    instruction="put the ball in the hoop",
    variations=(
        "drop the ball through the basketball hoop",
        "pick up the ball and dunk it in the hoop",
        "score a basket with the ball",
    ),
    expert=expert,
    phases=("approach", "grasp", "lift", "transfer", "place"),
    phase_objects=("ball", "ball", "ball", "ball", "hoop"),
    phase_checks=_phase_checks,
))

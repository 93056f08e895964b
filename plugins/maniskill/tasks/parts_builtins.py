"""Phase predicates (``MSTask.phase_checks``) of the wrapped ManiSkill built-in tasks.

Not a task module: it registers nothing (``load_all`` imports it harmlessly). Each
``*_checks(env)`` is called right after reset (so the objects' rest heights are read
then) and returns one predicate per phase of the task's expert, in order, each saying
whether that phase's effect holds now:

- approach: the TCP within 3 cm of the expert's pre-interaction pose, recomputed from
  the objects' current poses (for a top-down pick: 5 cm above the grasp point; for a
  push: the hover and the pre-push pose beside the cube);
- grasp: the object is held (``agent.is_grasping``);
- lift: held, its centre 3 cm above its rest height at reset;
- transfer: held, within 2-3 cm of the expert's pre-placement point;
- place / push / pull: the task's own success terms (ManiSkill's ``evaluate``), or, for a
  place that is not the last phase, the object released where it was put;
- rotate (LiftPegUpright): held, its long axis within 20 degrees of vertical.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
import sapien

from .parts_surface import np3, tcp_near

#: Height of the top-down picks' pre-grasp above the grasp point (``common.pick``'s ``pre``).
PRE_GRASP = 0.05
LIFT_MARGIN = 0.03

Pred = Callable[[Any], bool]


def _u(env: Any) -> Any:
    return getattr(env, "unwrapped", env)


def held(env: Any, actor: Any) -> bool:
    return bool(_u(env).agent.is_grasping(actor)[0])


def pos(actor: Any) -> np.ndarray:
    return np3(actor.pose.p)


def ev(env: Any, key: str) -> bool:
    """One term of ManiSkill's ``evaluate()`` (first env)."""
    v = _u(env).evaluate()[key]
    return bool(np.asarray(v.detach().cpu().numpy() if hasattr(v, "detach") else v).reshape(-1)[0])


def approached_above(actor: Any, offset: Callable[[], np.ndarray] | None = None, dz: float = PRE_GRASP) -> Pred:
    """approach of a top-down pick: the TCP ``dz`` above the grasp point (the actor's
    centre, or ``offset()`` when the grasp point is elsewhere), not holding anything."""
    def pred(env):
        e = _u(env)
        c = pos(actor) if offset is None else offset()
        return tcp_near(e, c + [0.0, 0.0, dz]) and not held(e, actor)

    return pred


def grasped(actor: Any) -> Pred:
    return lambda env: held(env, actor)


def lifted(actor: Any, margin: float = LIFT_MARGIN) -> Pred:
    rest = float(pos(actor)[2])
    return lambda env: held(env, actor) and float(pos(actor)[2]) > rest + margin


def success(env: Any) -> bool:
    return ev(env, "success")


# ------------------------------------------------------------------------ tasks
def pick_cube_checks(env: Any) -> list[Pred]:
    e = _u(env)
    cube = e.cube

    def transferred(env):
        return held(env, cube) and float(np.linalg.norm(pos(cube) - pos(e.goal_site))) < 0.03

    return [approached_above(cube), grasped(cube), lifted(cube), transferred]


def stack_cube_checks(env: Any) -> list[Pred]:
    e = _u(env)
    a, b = e.cubeA, e.cubeB
    h = 2 * float(np3(e.cube_half_size)[2])

    def over_b(env):
        d = pos(a) - pos(b)
        return held(env, a) and float(np.linalg.norm(d[:2])) < 0.02 and float(d[2]) > h + 0.01

    def placed(env):
        return ev(env, "is_cubeA_on_cubeB") and not held(env, a)

    return [approached_above(a), grasped(a), lifted(a), over_b, placed]


def _slide_checks(env: Any, direction: float, hover: float, standoff: float) -> list[Pred]:
    e = _u(env)
    cube = e.obj

    def start():
        return pos(cube) - np.array([direction * standoff, 0.0, 0.0])

    return [
        lambda env: tcp_near(_u(env), start() + [0.0, 0.0, hover]),
        lambda env: tcp_near(_u(env), start()),
        success,
    ]


def push_cube_checks(env: Any) -> list[Pred]:
    from ..experts.push_cube import HOVER, STANDOFF

    return _slide_checks(env, +1.0, HOVER, STANDOFF)


def pull_cube_checks(env: Any) -> list[Pred]:
    from ..experts.push_cube import HOVER, STANDOFF

    return _slide_checks(env, -1.0, HOVER, STANDOFF)


def place_sphere_checks(env: Any) -> list[Pred]:
    e = _u(env)
    ball = e.obj

    def over_bin(env):
        d = pos(ball) - pos(e.bin)
        return held(env, ball) and float(np.linalg.norm(d[:2])) < 0.02 and float(d[2]) > 0.02

    return [approached_above(ball), grasped(ball), lifted(ball), over_bin, success]


def lift_peg_upright_checks(env: Any) -> list[Pred]:
    e = _u(env)
    peg = e.peg

    def upright_in_hand(env):
        R = peg.pose.sp.to_transformation_matrix()[:3, :3]
        return held(env, peg) and abs(float(R[2, 0])) > np.cos(np.deg2rad(20))

    return [approached_above(peg), grasped(peg), lifted(peg), upright_in_hand, success]


def poke_cube_checks(env: Any) -> list[Pred]:
    from ..experts.poke_cube import CARRY_Z, GAP, GRASP_OFFSET

    e = _u(env)
    peg = e.peg
    def grasp_point():
        R = peg.pose.sp.to_transformation_matrix()[:3, :3]
        return pos(peg) + GRASP_OFFSET * R[:, 0]

    def head():
        return np.asarray((peg.pose.sp * sapien.Pose([float(e.peg_half_length), 0.0, 0.0])).p)

    def behind(dz):
        c = pos(e.cube)
        return np.array([c[0] - float(e.cube_half_size) - GAP, c[1], CARRY_Z + dz])

    def head_at(dz):
        return lambda env: held(env, peg) and float(np.linalg.norm(head() - behind(dz))) < 0.03

    return [approached_above(peg, grasp_point), grasped(peg), lifted(peg), head_at(0.05), head_at(0.0), success]


def stack_pyramid_checks(env: Any) -> list[Pred]:
    e = _u(env)
    a, b, c = e.cubeA, e.cubeB, e.cubeC
    h = float(np3(e.cube_half_size)[2])

    def a_beside_b(env, released: bool):
        d = pos(a) - pos(b)
        dist = float(np.linalg.norm(d[:2]))
        near = abs(dist - 2 * h) < 0.01
        if released:
            return near and not held(env, a) and abs(float(pos(a)[2]) - h) < 0.005
        return near and held(env, a) and float(pos(a)[2]) > h + 0.02

    def c_over_pair(env):
        mid = (pos(a) + pos(b)) / 2.0
        d = pos(c) - mid
        return held(env, c) and float(np.linalg.norm(d[:2])) < 0.02 and float(d[2]) > 2 * h + 0.01

    return [
        approached_above(a), grasped(a), lifted(a), lambda env: a_beside_b(env, False), lambda env: a_beside_b(env, True),
        approached_above(c), grasped(c), lifted(c), c_over_pair, success,
    ]


__all__ = ["pick_cube_checks", "stack_cube_checks", "push_cube_checks", "pull_cube_checks", "place_sphere_checks",
           "lift_peg_upright_checks", "poke_cube_checks", "stack_pyramid_checks"]

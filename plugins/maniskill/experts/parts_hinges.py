"""Expert routines of the "hinges" family: swinging a vertical-hinge door open by its
handle (grasped from above), pushing it shut with the closed fingers, and flipping a lid
open by an upright tab (grasped from above).

Each routine's pre-interaction pose comes from a pure function of the scene
(``door_grasp_pose``, ``door_push_start``, ``tab_grasp_pose``) that the tasks' approach
predicates call too, so a phase check tests the very pose the expert aims at.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien

from ..tasks.base import ExpertKeyframe
from .common import above, back_off, first_reachable, keyframe, reachable, tcp_pose
from .parts_surface import turn_about

#: How far below the bar's top the TCP grasps it (the finger pads' centre); the
#: fingertips reach about 1 cm lower, still above the bar's upper post.
DOOR_GRASP_DEPTH = 0.022
#: Height of the pre-grasp above the grasp.
PRE_GRASP = 0.06
#: Half thickness of the closed fingers across the closing axis (a push contact's offset).
FINGER_HALF = 0.011
#: Gap between the closed fingers and the door's outer face before the push.
PUSH_GAP = 0.02
#: How far below the door's top the pushing TCP is (fingertips about 1 cm lower).
PUSH_DEPTH = 0.025
#: The push's target lies this far past the closed door (it presses the door onto its stop).
PUSH_OVERSHOOT = 0.004


def _down_pose(env: Any, center: np.ndarray, closing: np.ndarray) -> sapien.Pose:
    c = np.array([closing[0], closing[1], 0.0])
    c /= np.linalg.norm(c)
    return env.agent.build_grasp_pose(np.array([0.0, 0.0, -1.0]), c, np.asarray(center, dtype=np.float64))


def _along_door(art: Any, spec: Any, angle: float | None = None) -> np.ndarray:
    """The horizontal unit vector along the door from its hinge to its free edge."""
    from ..tasks.parts_hinges import door_point

    a = door_point(art, spec, spec.in_door(0.0, 0.0, 0.0), angle)
    b = door_point(art, spec, spec.in_door(1.0, 0.0, 0.0), angle)
    return b - a


def door_grasp_pose(env: Any, art: Any, spec: Any, turn: float | None = None) -> sapien.Pose:
    """The top-down grasp of the door's handle bar, fingers closing along the door.

    Of the two closing signs, the first whose grasp and (with ``turn``) whose grasp turned
    by ``turn`` about the hinge are both reachable: the turn spins the last joint, which
    has a limited range.
    """
    from ..tasks.parts_hinges import door_hinge, door_point

    c = door_point(art, spec, spec.handle_top() - [0.0, 0.0, DOOR_GRASP_DEPTH])
    along = _along_door(art, spec)
    poses = [_down_pose(env, c, s * along) for s in (1.0, -1.0)]
    # prefer the sign nearer the wrist's current turn (less spin before the grasp)
    cur = tcp_pose(env).to_transformation_matrix()[:3, 1]
    poses.sort(key=lambda p: -float(p.to_transformation_matrix()[:3, 1] @ cur))
    if turn is None:
        return first_reachable(env, poses)
    hinge, axis = door_hinge(art, spec)
    for p in poses:
        if reachable(env, p) and reachable(env, turn_about(p, hinge, axis, turn)):
            return p
    return first_reachable(env, poses)


def turn_held_to(env: Any, art: Any, hinge: np.ndarray, axis: np.ndarray, target: float, steps: int, label: str,
                 obj: str) -> Iterator[ExpertKeyframe]:
    """``steps`` keyframes turning the held hand about the hinge until the joint reaches
    ``target`` radians; each turns an equal share of what remains, read from the joint."""
    from ..tasks.parts_surface import joint_angle

    for k in range(steps):
        a = joint_angle(art)
        goal = a + (target - a) / (steps - k)
        yield keyframe(turn_about(tcp_pose(env), hinge, axis, goal - a), False, label, obj, ignore_collisions=True)


def door_open(env: Any, art: Any, spec: Any, obj: str, target: float, steps: int = 1) -> Iterator[ExpertKeyframe]:
    """approach (over the handle) -> grasp (the bar, from above) -> revolve-out (the held
    hand turned about the hinge to ``target`` radians, in ``steps`` keyframes).

    Each revolve keyframe turns the hand's *measured* pose about the hinge (a screw motion
    along the door's arc), so the turn stays on the arc whatever the grasp's offset.
    """
    from ..tasks.parts_hinges import door_angle, door_hinge

    grasp = door_grasp_pose(env, art, spec, turn=target - door_angle(art))
    yield keyframe(above(grasp, PRE_GRASP), True, "approach", obj)
    yield keyframe(grasp, False, "grasp", obj, ignore_collisions=True)
    hinge, axis = door_hinge(art, spec)
    yield from turn_held_to(env, art, hinge, axis, target, steps, "revolve-out", obj)


def door_push_start(env: Any, art: Any, spec: Any, radius: float) -> sapien.Pose:
    """Where the closed fingers go down outside the open door's outer face, ``radius``
    from the hinge, before pushing it shut (fingers pointing down, closing along the door)."""
    from ..tasks.parts_hinges import door_point

    c = door_point(art, spec, spec.in_door(radius, PUSH_GAP + FINGER_HALF, spec.height - PUSH_DEPTH))
    along = _along_door(art, spec)
    cur = tcp_pose(env).to_transformation_matrix()[:3, 1]
    s = 1.0 if float(along @ cur) >= 0 else -1.0
    return _down_pose(env, c, s * along)


def door_push_end_turn(art: Any, spec: Any, start: sapien.Pose, radius: float) -> float:
    """The turn about the hinge that takes the pusher from ``start`` to the closed door
    (plus :data:`PUSH_OVERSHOOT`): the difference of their polar angles about the hinge."""
    from ..tasks.parts_hinges import door_angle

    a = door_angle(art)
    start_polar = a + np.arctan2(PUSH_GAP + FINGER_HALF, radius)
    end_polar = np.arctan2(FINGER_HALF - PUSH_OVERSHOOT, radius)
    return float(end_polar - start_polar)


def door_close(env: Any, art: Any, spec: Any, obj: str, radius: float, steps: int = 1,
               hover: float = 0.08) -> Iterator[ExpertKeyframe]:
    """approach (hover, gripper closed) -> approach (down beside the door's outer face) ->
    revolve-in (the hand turned about the hinge: the fingers push the door shut).

    The paper's revolve-in allows contact without a grasp "when pushing is sufficient".
    """
    from ..tasks.parts_hinges import door_hinge

    start = door_push_start(env, art, spec, radius)
    yield keyframe(above(start, hover), False, "approach", obj)
    # the descent beside the door ignores collisions: the fingers end 2 cm from its face,
    # which the planner's collision margin can refuse
    yield keyframe(start, False, "approach", obj, ignore_collisions=True)
    hinge, axis = door_hinge(art, spec)
    total = door_push_end_turn(art, spec, start, radius)
    done = 0.0
    for k in range(steps):
        step = (total - done) / (steps - k)
        # turn the commanded pose, not the measured one: contact pushes the hand back a
        # little, and re-reading it would lose that distance on every step
        yield keyframe(turn_about(start, hinge, axis, done + step), False, "revolve-in", obj, ignore_collisions=True)
        done += step


# ---------------------------------------------------------------- lids with a tab
def _wrist_offcentre(env: Any, pose: sapien.Pose) -> float:
    """|joint 7| of an IK solution for the TCP ``pose`` (inf when there is none)."""
    from .common import _ik_planner, np_vec

    planner = _ik_planner(env)
    local = env.agent.robot.pose.sp.inv() * pose
    status, sols = planner.IK(np.concatenate([local.p, local.q]), np_vec(env.agent.robot.get_qpos()))
    if status != "Success" or sols is None or len(sols) == 0:
        return float("inf")
    return float(abs(np.asarray(sols[0])[6]))


def tab_grasp_pose(env: Any, art: Any, spec: Any, tab_top_lid: np.ndarray, depth: float, pretilt: float = 0.0,
                   turn: float | None = None) -> sapien.Pose:
    """The grasp of a lid's upright tab from above, its fingers closing along the hinge
    (on the tab's narrow side faces), the TCP ``depth`` below the tab's top.

    The hand is pitched back by ``pretilt`` radians about the hinge's direction (a turn
    about its closing axis, so the pads stay parallel to the tab's faces): flipping the
    lid open pitches the hand forward by the lid's turn, and starting pitched back keeps
    the Panda's wrist (joint 6) inside its range over the whole arc. With ``turn``, the
    first closing sign whose grasp turned ``turn`` about the hinge is reachable too.
    """
    from ..tasks.parts_surface import hinge_frame, lid_point

    c = lid_point(art, spec, np.asarray(tab_top_lid, dtype=np.float64) - [0.0, 0.0, depth])
    hinge, axis = hinge_frame(art, spec)
    poses = [turn_about(_down_pose(env, c, s * axis), c, axis, -pretilt) for s in (1.0, -1.0)]
    # the sign that leaves the last joint nearest the middle of its range: the turn about
    # the hinge spins it, and a joint at its limit sends the planner to RRT, off the arc
    poses.sort(key=lambda p: _wrist_offcentre(env, p))
    if turn is None:
        return first_reachable(env, poses)
    for p in poses:
        if reachable(env, p) and reachable(env, turn_about(p, hinge, axis, turn)):
            return p
    return first_reachable(env, poses)


def tab_flip_open(env: Any, art: Any, spec: Any, obj: str, tab_top_lid: np.ndarray, depth: float,
                  target: float, pretilt: float = 0.0, steps: int = 1) -> Iterator[ExpertKeyframe]:
    """approach (over the tab) -> grasp (the tab, from above) -> flip-open (the held hand
    turned about the horizontal hinge to ``target`` radians, in ``steps`` keyframes)."""
    from ..tasks.parts_surface import hinge_frame, lid_angle

    grasp = tab_grasp_pose(env, art, spec, tab_top_lid, depth, pretilt, turn=target - lid_angle(art))
    yield keyframe(back_off(grasp, PRE_GRASP), True, "approach", obj)
    yield keyframe(grasp, False, "grasp", obj, ignore_collisions=True)
    hinge, axis = hinge_frame(art, spec)
    yield from turn_held_to(env, art, hinge, axis, target, steps, "flip-open", obj)


__all__ = ["turn_held_to", "door_grasp_pose", "door_open", "door_push_start", "door_close", "tab_grasp_pose", "tab_flip_open",
           "DOOR_GRASP_DEPTH", "PRE_GRASP"]

"""Expert routines the "surface" family shares: pushing / sliding an object along the
table with the closed gripper, moving a held tool so that its working edge sweeps along a
line, and turning the hand about a lid's hinge.

Each routine's pre-interaction poses are computed by a pure function of the scene
(``push_start``, ...) that the task's phase predicates call too, so an approach
predicate checks the very pose the expert aims at.
"""

from __future__ import annotations

from typing import Any, Iterator, Sequence

import numpy as np
import sapien
from transforms3d.quaternions import axangle2quat

from ..tasks.base import ExpertKeyframe
from .common import keyframe, np_vec, pose_of, tcp_pose

#: Gap between the pusher (the closed fingers) and the object's face while descending.
PUSH_STANDOFF_GAP = 0.03
#: Half thickness of the closed fingertips along a push direction: the TCP stops this far
#: plus the object's half size short of the goal, so the object's centre lands on it.
PUSHER_HALF = 0.01
#: Height of the hover pose above the pusher's descent point.
PUSH_HOVER = 0.1
#: How far below the closed lid's top the press aims: the arm settles a few millimetres
#: short of a commanded pose, which near the hinge leaves the lid several degrees open.
PRESS_DEPTH = 0.005
#: How far the fingertips reach beyond the TCP along the approach axis (measured on the
#: Panda's finger collision boxes).
FINGERTIP = 0.0095


def unit_xy(v: Sequence[float]) -> np.ndarray:
    """The horizontal unit vector along ``v`` (its z dropped)."""
    d = np.array([v[0], v[1], 0.0], dtype=np.float64)
    return d / (np.linalg.norm(d) + 1e-12)


def push_start(obj_p: Sequence[float], goal: Sequence[float], obj_half: float,
               gap: float = PUSH_STANDOFF_GAP) -> np.ndarray:
    """Where the closed fingers go down beside the object, behind it w.r.t. the goal,
    at the object's centre height."""
    obj_p = np.asarray(obj_p, dtype=np.float64)
    d = unit_xy(np.asarray(goal, dtype=np.float64) - obj_p)
    return obj_p - d * (obj_half + PUSHER_HALF + gap)


def push_end(obj_p: Sequence[float], goal: Sequence[float], obj_half: float) -> np.ndarray:
    """Where the TCP stops so that the pushed object's centre is on ``goal``'s xy."""
    obj_p = np.asarray(obj_p, dtype=np.float64)
    goal = np.asarray(goal, dtype=np.float64)
    d = unit_xy(goal - obj_p)
    end = goal - d * (obj_half + PUSHER_HALF)
    end[2] = obj_p[2]
    return end


def push_phase(direction: Sequence[float]) -> str:
    """The atomic action for pushing along ``direction``: "push" when it points away from
    the robot (world +x, within 45 degrees), otherwise "slide" (contact-maintained
    sliding along the table; without a grasp it is no "pull")."""
    d = unit_xy(direction)
    return "push" if d[0] > np.cos(np.pi / 4) else "slide"


def push(env: Any, obj: Any, obj_name: str, goal: Sequence[float], obj_half: float,
         phase: str | None = None, q: Sequence[float] | None = None,
         hover: float = PUSH_HOVER, stages: int = 1) -> Iterator[ExpertKeyframe]:
    """approach (hover, the gripper closes) -> approach (down behind ``obj``) -> push/slide.

    The pusher keeps the hand's current orientation (fingers down) unless ``q`` is given.
    ``stages`` > 1 splits the push into that many keyframes, each re-aimed from the
    object's measured position (closed loop against drift), all with the same label.
    """
    q = np.asarray(tcp_pose(env).q if q is None else q, dtype=np.float64)
    obj_p = np_vec(obj.pose.p)
    goal = np.asarray(goal, dtype=np.float64)
    phase = phase or push_phase(goal - obj_p)
    start = push_start(obj_p, goal, obj_half)
    yield keyframe(sapien.Pose(start + [0.0, 0.0, hover], q), False, "approach", obj_name)
    yield keyframe(sapien.Pose(start, q), False, "approach", obj_name, ignore_collisions=True)
    for k in range(stages):
        obj_p = np_vec(obj.pose.p)
        end = push_end(obj_p, goal, obj_half)
        tcp = np_vec(env.agent.tcp.pose.p)
        if k < stages - 1:  # part of the way, along the current line
            frac = 1.0 / (stages - k)
            end = tcp + frac * (end - tcp)
        end[2] = start[2]
        yield keyframe(sapien.Pose(end, q), False, phase, obj_name, ignore_collisions=True)


def turn_about(pose: sapien.Pose, point: Sequence[float], axis: Sequence[float], angle: float) -> sapien.Pose:
    """``pose`` turned by ``angle`` about the world line through ``point`` along ``axis``.

    A keyframe to the turned pose of a hand that holds (or rides on) a hinged part is
    executed by the screw planner as exactly that rotation, i.e. along the part's arc.
    """
    point = np.asarray(point, dtype=np.float64)
    rot = sapien.Pose(q=axangle2quat(np.asarray(axis, dtype=np.float64), float(angle)))
    return sapien.Pose(point) * rot * sapien.Pose(-point) * pose


def press_point(art: Any, spec: Any, inset: float) -> np.ndarray:
    """Where a top-down press closes a lid: on the lid's centre line, ``inset`` metres in
    front of the hinge (world xy; z is the lid's outer face there, at its current angle)."""
    from ..tasks.parts_surface import hinge_frame, lid_angle

    hinge, axis = hinge_frame(art, spec)
    fwd = np.cross([0.0, 0.0, 1.0], axis)  # the root's -x: from the hinge toward the front
    fwd /= np.linalg.norm(fwd)
    a = lid_angle(art)
    p = hinge + fwd * inset
    # the outer face over that point: the lid plane rises by inset * tan(a), plus the
    # plate's thickness measured vertically
    p[2] = hinge[2] + inset * np.tan(a) + 2 * spec.lid_half[2] / max(np.cos(a), 1e-3)
    return p


def lid_press(env: Any, art: Any, spec: Any, obj: str, inset: float, clearance: float = 0.03,
              q: Sequence[float] | None = None) -> Iterator[ExpertKeyframe]:
    """approach (the closed fingertips over the open lid) -> flip-close (straight down: the
    lid turns shut under the fingertips, which slide along its outer face toward the hinge).

    The press point is ``inset`` in front of the hinge, so it stays on the lid from the
    start angle down to closed; the descent ends with the fingertips on the closed lid.
    """
    from ..tasks.parts_surface import hinge_frame

    q = np.asarray(tcp_pose(env).q if q is None else q, dtype=np.float64)
    p = press_point(art, spec, inset)
    yield keyframe(sapien.Pose(p + [0.0, 0.0, clearance + FINGERTIP], q), False, "approach", obj)
    hinge, _ = hinge_frame(art, spec)
    closed_top = hinge[2] + 2 * spec.lid_half[2]
    yield keyframe(sapien.Pose([p[0], p[1], closed_top + FINGERTIP - PRESS_DEPTH], q), False, "flip-close", obj,
                   ignore_collisions=True)


def front_grip_pose(env: Any, art: Any, spec: Any) -> sapien.Pose:
    """The grasp of a lid's front grip (:class:`LidSpec.grip`) from the front: the hand
    horizontal, pointing away from the robot, its fingers closing on the grip's left and
    right faces (along the hinge). Of the two closing signs, the reachable one nearer the wrist's current
    turn is used."""
    from ..tasks.parts_surface import lid_point
    from .common import first_reachable

    c = lid_point(art, spec, spec.grip_grasp_point())
    R = art.pose.sp.to_transformation_matrix()[:3, :3]
    approaching = R @ np.array([1.0, 0.0, 0.0])
    poses = [env.agent.build_grasp_pose(approaching, s * (R @ np.array([0.0, 1.0, 0.0])), c) for s in (1.0, -1.0)]
    return first_reachable(env, poses)


def lid_flip_open(env: Any, art: Any, spec: Any, obj: str, angle: float,
                  pre: float = 0.05) -> Iterator[ExpertKeyframe]:
    """approach (in front of the grip) -> grasp (the grip) -> flip-open (the held hand
    turned about the hinge to ``angle``: the screw planner follows the lid's arc).

    Not yet reliable (no task uses it): the horizontal hand the front grasp needs is past
    the Panda's wrist-pitch limit from its start configuration, so the executor often
    reaches the approach by RRT on an IK branch near the joint limits, from which the
    screw motion along the arc fails (measured 5/6 on a first OpenBox prototype).
    """
    from ..tasks.parts_surface import hinge_frame, lid_angle
    from .common import back_off

    grasp = front_grip_pose(env, art, spec)
    yield keyframe(back_off(grasp, pre), True, "approach", obj)
    yield keyframe(grasp, False, "grasp", obj, ignore_collisions=True)
    hinge, axis = hinge_frame(art, spec)
    turn = float(angle) - lid_angle(art)
    yield keyframe(turn_about(tcp_pose(env), hinge, axis, turn), False, "flip-open", obj, ignore_collisions=True)


def held_tool_tcp(env: Any, tool: Any, tool_target: sapien.Pose) -> sapien.Pose:
    """The TCP pose that puts the held ``tool`` at ``tool_target`` (from its measured
    pose in the hand)."""
    hand_to_tool = tcp_pose(env).inv() * pose_of(tool)
    return tool_target * hand_to_tool.inv()


__all__ = ["front_grip_pose", "lid_flip_open", "press_point", "lid_press", "FINGERTIP", "push", "push_start", "push_end", "push_phase", "turn_about", "held_tool_tcp", "unit_xy"]

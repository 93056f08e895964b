"""Building blocks the scripted experts share: the atomic-action vocabulary, keyframe
construction, privileged pose reads and top-down grasp poses.

Every expert reads privileged state from ``sim.env`` (the unwrapped ManiSkill env, whose
data are batched torch tensors with a leading env dimension of 1 on the CPU backend) and
yields :class:`ExpertKeyframe` objects. Poses are world-frame ``sapien.Pose`` objects of
the Panda's TCP (``panda_hand_tcp``), quaternions in (w, x, y, z) order.
"""

from __future__ import annotations

from typing import Any, Iterator

import numpy as np
import sapien
from transforms3d.euler import euler2quat

from lexibench.interfaces import KeyframeAction

from ..atomic_actions import ATOMIC_ACTIONS
from ..tasks.base import ExpertKeyframe

#: Distance from the TCP to the fingertip pads' centre the grasp poses aim at (ManiSkill's
#: motion-planning solutions use the same value).
FINGER_LENGTH = 0.025


def keyframe(pose: sapien.Pose, gripper_open: bool, phase: str, obj: str = "",
             ignore_collisions: bool = False) -> ExpertKeyframe:
    """An :class:`ExpertKeyframe` for a TCP target ``pose`` tagged with its atomic action.

    ``phase`` must be one of :data:`ATOMIC_ACTIONS`: a typo here would silently corrupt the
    phase labels of every demonstration, so it is refused at the source.
    """
    if phase not in ATOMIC_ACTIONS:
        raise ValueError(f"phase {phase!r} is not one of the 18 atomic-action types")
    action = KeyframeAction(
        position=np.asarray(pose.p, dtype=np.float64),
        quaternion=np.asarray(pose.q, dtype=np.float64),
        gripper_open=gripper_open,
        ignore_collisions=ignore_collisions,
        info={"phase": phase, "object": obj},
    )
    return ExpertKeyframe(action=action, phase=phase, object=obj)


def unwrap(sim: Any):
    """The unwrapped ManiSkill env behind ``sim`` (a simulator, or an env itself)."""
    env = getattr(sim, "env", sim)
    return getattr(env, "unwrapped", env)


def pose_of(x: Any) -> sapien.Pose:
    """A single ``sapien.Pose`` from an actor, a batched ManiSkill ``Pose`` or a sapien pose."""
    if isinstance(x, sapien.Pose):
        return x
    pose = getattr(x, "pose", x)  # an Actor / Link has .pose; a ManiSkill Pose has .sp
    return pose.sp


def tcp_pose(env: Any) -> sapien.Pose:
    """The current world-frame TCP pose."""
    return env.agent.tcp.pose.sp


def tcp_closing_axis(env: Any) -> np.ndarray:
    """The TCP's current finger-closing direction (its y axis) in the world frame."""
    return tcp_pose(env).to_transformation_matrix()[:3, 1]


def is_grasping(env: Any, actor: Any) -> bool:
    """Whether the gripper holds ``actor`` (ManiSkill's contact-force test)."""
    return bool(env.agent.is_grasping(actor)[0])


def yaw_closing(yaw: float) -> np.ndarray:
    """A horizontal closing direction at angle ``yaw`` about the world z axis."""
    return np.array([np.cos(yaw), np.sin(yaw), 0.0])


def top_down_grasp(env: Any, center: np.ndarray, closing: np.ndarray) -> sapien.Pose:
    """A vertical (approach along -z) TCP pose at ``center`` closing along ``closing``.

    ``closing`` is projected onto the horizontal plane and, of its two signs, the one
    closer to the current TCP closing axis is used, so the wrist does not spin by half a
    turn between keyframes (the Panda's last joint has limited travel).
    """
    approaching = np.array([0.0, 0.0, -1.0])
    c = np.asarray(closing, dtype=np.float64).copy()
    c[2] = 0.0
    c /= np.linalg.norm(c)
    if c @ tcp_closing_axis(env) < 0:
        c = -c
    return env.agent.build_grasp_pose(approaching, c, np.asarray(center, dtype=np.float64))


def box_grasp_closing(env: Any, actor: Any, symmetric_90: bool = True) -> np.ndarray:
    """The closing direction for a top-down grasp of a box-shaped ``actor`` lying flat.

    For a cube (``symmetric_90``) any face pair works, so the one that needs the least
    wrist rotation from the current TCP is chosen; otherwise the actor's y axis (ManiSkill
    builds long pegs and tools along x, so y is the short side).
    """
    R = pose_of(actor).to_transformation_matrix()[:3, :3]
    cur = tcp_closing_axis(env)
    candidates = [R[:, 0], R[:, 1]] if symmetric_90 else [R[:, 1]]
    best = max(candidates, key=lambda v: abs(float(v[:2] @ cur[:2])) / (np.linalg.norm(v[:2]) + 1e-9))
    return best


def above(pose: sapien.Pose, dz: float) -> sapien.Pose:
    """``pose`` moved by ``dz`` metres along the world z axis (orientation kept)."""
    return sapien.Pose(np.asarray(pose.p) + np.array([0.0, 0.0, dz]), pose.q)


def back_off(pose: sapien.Pose, d: float) -> sapien.Pose:
    """``pose`` moved ``d`` metres back along its own approach (z) axis."""
    return pose * sapien.Pose([0.0, 0.0, -d])


def rot_z(yaw: float) -> sapien.Pose:
    """A pure rotation of ``yaw`` radians about z, to compose with a pose."""
    return sapien.Pose(q=euler2quat(0.0, 0.0, yaw))


def np_vec(t: Any) -> np.ndarray:
    """A (n,) numpy array from a batched torch tensor (first env) or array-like."""
    if hasattr(t, "detach"):
        t = t.detach().cpu().numpy()
    a = np.asarray(t, dtype=np.float64)
    return a[0] if a.ndim > 1 else a


def _ik_planner(env: Any):
    """An mplib planner for IK checks, built once per env (it loads the robot's URDF).

    The executor plans with its own planner; this one only answers "is this pose
    reachable from here", the dry run ManiSkill's solutions use to choose among grasps.
    """
    planner = getattr(env, "_lexibench_ik_planner", None)
    if planner is None:
        import mplib

        agent = env.agent
        planner = mplib.Planner(
            urdf=agent.urdf_path,
            srdf=agent.urdf_path.replace(".urdf", ".srdf"),
            user_link_names=[link.get_name() for link in agent.robot.get_links()],
            user_joint_names=[j.get_name() for j in agent.robot.get_active_joints()],
            move_group="panda_hand_tcp",
        )
        env._lexibench_ik_planner = planner
    return planner


def reachable(env: Any, pose: sapien.Pose) -> bool:
    """Whether inverse kinematics finds a joint configuration for the TCP ``pose``."""
    planner = _ik_planner(env)
    qpos = np_vec(env.agent.robot.get_qpos())
    # mplib's IK takes the goal in the robot base frame (plan_qpos_to_pose converts a
    # world-frame goal the same way when wrt_world=True)
    local = env.agent.robot.pose.sp.inv() * pose
    status, _ = planner.IK(np.concatenate([local.p, local.q]), qpos)
    return status == "Success"


def first_reachable(env: Any, candidates: list[sapien.Pose]) -> sapien.Pose:
    """The first reachable pose of ``candidates`` (the first one if none is, so the
    executor reports it unreachable rather than the expert silently skipping a step)."""
    for pose in candidates:
        if reachable(env, pose):
            return pose
    return candidates[0]


def tcp_pose_at(env: Any, qpos: np.ndarray) -> sapien.Pose:
    """The world-frame TCP pose the robot would have at joint positions ``qpos``.

    Lets an expert ask for a wrist motion (e.g. one joint turned) as a Cartesian
    keyframe: such a motion is a rotation about a fixed axis, which the executor's screw
    planner follows exactly, where a hand-written target pose can land on another IK
    branch and send the arm through a large reconfiguration.
    """
    planner = _ik_planner(env)
    model = planner.pinocchio_model
    model.compute_forward_kinematics(np.asarray(qpos, dtype=np.float64))
    p = model.get_link_pose(planner.link_name_2_idx["panda_hand_tcp"])
    return env.agent.robot.pose.sp * sapien.Pose(p[:3], p[3:])


def pick(env: Any, actor: Any, obj: str, closing: np.ndarray, grasp_center: np.ndarray | None = None,
         lift: float = 0.1, pre: float = 0.05) -> Iterator[ExpertKeyframe]:
    """approach -> grasp -> lift for a top-down grasp of ``actor`` closing along ``closing``.

    ``grasp_center`` defaults to the actor's centre; ``lift`` is how far it is raised.
    """
    center = np_vec(actor.pose.p) if grasp_center is None else np.asarray(grasp_center, dtype=np.float64)
    grasp = top_down_grasp(env, center, closing)
    yield keyframe(back_off(grasp, pre), True, "approach", obj)
    yield keyframe(grasp, False, "grasp", obj, ignore_collisions=True)
    yield keyframe(above(grasp, lift), False, "lift", obj, ignore_collisions=True)


def place_at(env: Any, actor: Any, obj: str, target: np.ndarray, support: str,
             closing: np.ndarray | None = None, clearance: float = 0.05,
             release_gap: float = 0.003) -> Iterator[ExpertKeyframe]:
    """transfer (over ``target``) -> place (``actor``'s centre at ``target``, then release).

    Closed loop: the actor's pose in the hand is re-read before each keyframe, so a cube
    that slipped or sits off-centre still lands where it should. ``closing`` optionally
    turns the hand about the vertical (e.g. to square a cube with the one below it); the
    actor turns with the hand, and the TCP target is computed from its pose in the hand.
    """
    target = np.asarray(target, dtype=np.float64)

    def tcp_for(center: np.ndarray) -> sapien.Pose:
        tcp = tcp_pose(env)
        in_hand = tcp.inv() * pose_of(actor)  # the actor in the TCP frame
        q = tcp.q if closing is None else top_down_grasp(env, tcp.p, closing).q
        R = sapien.Pose(q=q).to_transformation_matrix()[:3, :3]
        return sapien.Pose(center - R @ np.asarray(in_hand.p), q)

    yield keyframe(tcp_for(target + [0.0, 0.0, clearance]), False, "transfer", obj, ignore_collisions=True)
    yield keyframe(tcp_for(target + [0.0, 0.0, release_gap]), True, "place", support, ignore_collisions=True)


def tcp_for_held(env: Any, actor: Any, target: sapien.Pose) -> sapien.Pose:
    """The TCP pose that puts the held ``actor`` at ``target``, from the actor's pose in
    the hand as measured now (closed loop: slip in the grasp is accounted for)."""
    hand_to_obj = tcp_pose(env).inv() * pose_of(actor)
    return target * hand_to_obj.inv()


def corrected(env: Any, actor: Any, target: sapien.Pose, last_command: sapien.Pose,
              gain: float = 1.0) -> sapien.Pose:
    """``last_command`` shifted by the held ``actor``'s remaining error to ``target``.

    The arm settles a few millimetres off a commanded pose (the PD controller's steady
    error under load), so re-commanding the same pose changes nothing; shifting the
    command by the measured error (world frame) is an integral correction that converges
    (ManiSkill's insertion solutions refine the same way). ``gain`` < 1 applies that
    fraction of the correction (translation and rotation angle), which damps the
    overshoot of corrections measured while the arm is still settling.
    """
    delta = target * pose_of(actor).inv()
    if gain != 1.0:
        from transforms3d.quaternions import axangle2quat, quat2axangle

        axis, angle = quat2axangle(delta.q)
        delta = sapien.Pose(np.asarray(delta.p) * gain, axangle2quat(axis, angle * gain))
    return delta * last_command

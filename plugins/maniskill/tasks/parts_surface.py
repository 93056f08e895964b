"""Shared pieces of the "surface" task family (sliding, pushing, dragging, sweeping and
wiping on the table top, and lids on horizontal hinges): flat coloured markers, a
parametrised hinged-lid articulation, and the small geometric tests the success and
phase predicates are made of.

Not a task module: it registers nothing (``load_all`` imports it harmlessly).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import sapien

from .scene import LinkSpec, box, build_articulation, build_marker, joint, link

#: Thickness (half) of the flat target markers lying on the table.
MARKER_HALF_Z = 0.0005

#: Quaternion turning a joint frame's x axis onto the parent's y axis (a hinge along y).
HINGE_Q = (float(np.cos(np.pi / 4)), 0.0, 0.0, float(np.sin(np.pi / 4)))


def np3(t: Any) -> np.ndarray:
    """A numpy vector from a batched torch tensor (first env) or an array-like."""
    if hasattr(t, "detach"):
        t = t.detach().cpu().numpy()
    a = np.asarray(t, dtype=np.float64)
    return a[0] if a.ndim > 1 else a


class MaterialScene:
    """The ManiSkill scene with ``create_physical_material``, which ``scene.build_actor``
    needs for a :class:`~.scene.Shape` with ``friction`` set but ``ManiSkillScene`` (mani-skill
    3.0.1) lacks; everything else is delegated. Pass ``MaterialScene(self.scene)`` to
    ``build_actor`` / ``build_articulation`` when a shape sets its friction."""

    def __init__(self, scene: Any):
        self._scene = scene

    def __getattr__(self, name: str) -> Any:
        return getattr(self._scene, name)

    @staticmethod
    def create_physical_material(static_friction: float, dynamic_friction: float, restitution: float):
        import sapien.physx as physx

        return physx.PhysxMaterial(static_friction, dynamic_friction, restitution)


def flat_square(scene, name: str, half: float | Sequence[float], color) -> Any:
    """A flat, collision-free coloured square (or rectangle) marker for the table top."""
    hx, hy = (half, half) if np.isscalar(half) else tuple(half)
    return build_marker(scene, name, box([hx, hy, MARKER_HALF_Z], color=color))


def put_marker(marker: Any, x: float, y: float, yaw: float = 0.0) -> None:
    """Lay a flat marker on the table at ``(x, y)``."""
    q = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
    marker.set_pose(sapien.Pose([x, y, MARKER_HALF_Z + 1e-4], q))


def in_square(p: np.ndarray, center: np.ndarray, half: float) -> bool:
    """Whether ``p``'s xy lies within the axis-aligned square of half size ``half``."""
    d = np.abs(np.asarray(p[:2], dtype=np.float64) - np.asarray(center[:2], dtype=np.float64))
    return bool(np.all(d <= half))


def on_table(actor: Any, half_z: float, tol: float = 0.01) -> bool:
    """Whether a box of half height ``half_z`` rests on the table (not lifted, not fallen off)."""
    return abs(float(np3(actor.pose.p)[2]) - half_z) < tol


def tcp_p(env: Any) -> np.ndarray:
    return np3(env.agent.tcp.pose.p)


def tcp_near(env: Any, p: Sequence[float], tol: float = 0.03) -> bool:
    """Whether the TCP is within ``tol`` metres of ``p``."""
    return float(np.linalg.norm(tcp_p(env) - np.asarray(p, dtype=np.float64))) < tol


def grasping(env: Any, actor: Any) -> bool:
    return bool(env.agent.is_grasping(actor)[0])


def held_above(env: Any, actor: Any, rest_z: float, margin: float = 0.03) -> bool:
    """The lift predicate: ``actor`` is held and its centre is ``margin`` above its rest height."""
    return grasping(env, actor) and float(np3(actor.pose.p)[2]) > rest_z + margin


def robot_static(env: Any, tol: float = 0.2) -> bool:
    return bool(float(np3(env.agent.robot.get_qvel())[:7].__abs__().max()) < tol)


# ---------------------------------------------------------------- hinged lids
@dataclass
class LidSpec:
    """A body with a lid on a horizontal hinge along y at the body's back (+x) top edge.

    The articulation's root frame sits on the table at the body's bottom centre; the lid
    link's frame is the root's frame moved onto the hinge line, and the joint angle is the
    opening angle: 0 = closed (the lid lies flat on the body, its front edge toward the
    robot), positive = the front edge swung up and back (turned by the angle about the
    root's +y). ``body`` is the body's outer half size; ``hollow`` builds it as a floor and
    four walls of thickness ``wall`` (a box), else one solid block (a laptop base, a grill).
    ``lid_half`` = (depth, width, thickness) halves of the lid plate, which starts at the
    hinge and reaches forward by twice its depth half (past the body's front when longer).
    ``grip`` = (standoff, half width, half height, half depth, dz) adds a plate in front of
    the lid's front edge, ``standoff`` ahead of it (on two posts when > 0), its centre
    ``dz`` above the lid's mid-plane: a box's front flap or a grill's handle, grasped from
    the front with the fingers closing on its left and right faces (so it is >= 4 cm wide:
    the Panda's fingers close on anything thinner only after the keyframe has ended; and
    not on its top and bottom: the hand is 20 cm long along its closing axis and would
    hit the table).
    """

    body: tuple[float, float, float] = (0.08, 0.1, 0.05)
    hollow: bool = True
    wall: float = 0.008
    lid_half: tuple[float, float, float] = (0.095, 0.1, 0.005)
    grip: tuple[float, float, float, float, float] | None = None
    limits: tuple[float, float] = (0.0, float(np.deg2rad(110)))
    friction: float = 0.05
    damping: float = 0.5
    body_color: str = "wood"
    lid_color: str = "brown"
    grip_color: str = "silver"

    @property
    def hinge_in_root(self) -> np.ndarray:
        """The hinge line's point (centre of the back top edge) in the root frame."""
        bx, _, bz = self.body
        return np.array([bx, 0.0, 2 * bz])

    @property
    def lid_depth(self) -> float:
        """Distance from the hinge to the lid's front edge."""
        return 2 * self.lid_half[0]

    def grip_grasp_point(self) -> np.ndarray | None:
        """Where the fingers take the grip (lid coordinates): its centre, but at least 1.4 cm
        below the lid plate, whose front edge the fingertips would otherwise touch."""
        c = self.grip_center()
        if c is None:
            return None
        c = c.copy()
        c[2] = min(c[2], -0.014)
        return c

    def grip_center(self) -> np.ndarray | None:
        """The grip plate's centre in lid coordinates (see :func:`lid_point`)."""
        if self.grip is None:
            return None
        standoff, _, _, hd, dz = self.grip
        return np.array([-(self.lid_depth + standoff + hd), 0.0, self.lid_half[2] + dz])


def _lid_shapes(spec: LidSpec) -> list:
    """The lid's shapes in lid coordinates: root axes with the origin on the hinge line
    (the lid extends toward -x, z up when closed)."""
    lx, ly, lt = spec.lid_half
    shapes = [box([lx, ly, lt], p=[-lx, 0, lt], color=spec.lid_color)]
    if spec.grip is not None:
        standoff, hw, hh, hd, _ = spec.grip
        gc = spec.grip_center()
        shapes.append(box([hd, hw, hh], p=gc, color=spec.grip_color, friction=1.5))
        if standoff > 0:
            for s in (-1, 1):
                shapes.append(box([standoff / 2 + 0.002, 0.006, min(hh, lt)],
                                  p=[-spec.lid_depth - standoff / 2, s * (hw - 0.01), lt], color=spec.grip_color))
    return shapes


def build_hinged_lid(scene, name: str, spec: LidSpec):
    """The articulation of :class:`LidSpec`: links ``body`` (root) and ``lid`` (revolute)."""
    bx, by, bz = spec.body
    if spec.hollow:
        w = spec.wall
        body = [box([bx, by, w / 2], p=[0, 0, w / 2], color=spec.body_color)]
        for s in (-1, 1):
            body.append(box([w / 2, by, bz], p=[s * (bx - w / 2), 0, bz], color=spec.body_color))
            body.append(box([bx, w / 2, bz], p=[0, s * (by - w / 2), bz], color=spec.body_color))
    else:
        body = [box([bx, by, bz], p=[0, 0, bz], color=spec.body_color)]
    # pose_in_child = the same turn as pose_in_parent: at angle 0 the lid link's frame is
    # the root's frame moved to the hinge, so the lid's shapes are given in root axes
    lid = _lid_shapes(spec)
    hinge = spec.hinge_in_root
    links = [
        LinkSpec("body", body),
        LinkSpec("lid", lid, parent="body", joint="revolute", limits=spec.limits,
                 pose_in_parent=sapien.Pose(hinge, HINGE_Q), pose_in_child=sapien.Pose(q=HINGE_Q),
                 friction=spec.friction, damping=spec.damping),
    ]
    art = build_articulation(MaterialScene(scene), name, links)
    return art


def hold_lid(art: Any) -> None:
    """Make the hinge a friction hinge: cancel the lid's weight about the hinge for the
    next physics step (call it from the env's ``_before_simulation_step``).

    PhysX's joint friction on an articulation barely resists a lid's own weight (a lid
    left 50 degrees open falls shut whatever the coefficient), and a damper only slows
    the fall; compensating the weight and keeping a light damper leaves the lid where it
    was put, while the robot still moves it with a few newtons, as a real stiff hinge.
    """
    import torch

    qf = art._objs[0].compute_passive_force(True, False)  # gravity only (CPU: one articulation)
    art.set_qf(torch.as_tensor(np.asarray(qf, dtype=np.float32).reshape(1, -1)))


def joint_angle(art: Any) -> float:
    """The angle of a one-joint articulation (a lid, a door; radians, 0 = closed)."""
    return float(np3(art.get_qpos())[0])


def set_joint_angle(art: Any, angle: float) -> None:
    """Put a one-joint articulation at ``angle`` radians, at rest."""
    import torch

    art.set_qpos(torch.tensor([[float(angle)]], dtype=torch.float32))
    art.set_qvel(torch.zeros((1, 1), dtype=torch.float32))


def hinge_line(art: Any, point_in_root: Sequence[float], axis_in_root: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """A hinge given in the articulation root's frame, in the world: (a point, the unit axis)."""
    root = art.pose.sp
    R = root.to_transformation_matrix()[:3, :3]
    return np.asarray(root.p) + R @ np.asarray(point_in_root), R @ np.asarray(axis_in_root, dtype=float)


#: The lid's opening angle and its setter.
lid_angle, set_lid_angle = joint_angle, set_joint_angle


def hinge_frame(art: Any, spec: LidSpec) -> tuple[np.ndarray, np.ndarray]:
    """The lid's hinge line in the world: (a point on it, its unit axis = positive opening)."""
    return hinge_line(art, spec.hinge_in_root, (0.0, 1.0, 0.0))


def lid_point(art: Any, spec: LidSpec, p_lid: Sequence[float], angle: float | None = None) -> np.ndarray:
    """World position of a point given in lid coordinates (x back from the hinge, z up
    when closed) with the lid at ``angle`` (its current angle by default)."""
    a = lid_angle(art) if angle is None else float(angle)
    root = art.pose.sp
    R = root.to_transformation_matrix()[:3, :3]
    # opening turns the lid about +y of the root by +a: x -> (cos a, 0, -sin a)
    c, s = np.cos(a), np.sin(a)
    Ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    local = spec.hinge_in_root + Ry @ np.asarray(p_lid, dtype=np.float64)
    return np.asarray(root.p) + R @ local


__all__ = [
    "MaterialScene", "LidSpec", "build_hinged_lid", "hold_lid", "joint_angle", "set_joint_angle", "hinge_line", "lid_angle",
    "set_lid_angle", "hinge_frame", "lid_point",
    "flat_square", "put_marker", "in_square", "on_table", "tcp_near", "tcp_p", "grasping", "held_above",
    "np3", "robot_static", "link", "joint",
]

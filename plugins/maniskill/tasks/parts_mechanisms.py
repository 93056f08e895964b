"""Shared parts of the "mechanisms" task family (buttons, switches, lids, knobs, taps).

One parametrised builder, :func:`moving_part`, makes every movable link of the family:
a prismatic or revolute joint along / about a chosen world-frame axis of its parent, with
joint friction and damping (so nothing drifts) and, optionally, a return spring
(:func:`spring`: a PD drive towards the rest position). A push button is a moving part
(:func:`button_links`) whose cap slides down along -z against a spring; a switch is a
lever that turns about a horizontal axis against joint friction; a lid, a knob, a tap
handle and a clock hand turn about a vertical or horizontal axis.

Conventions: a joint moves along / about the x axis of its joint frame, so ``AXES`` gives
the joint-frame rotation that maps x onto the wanted world direction (parents are built
axis-aligned, yaw only). Positive joint values are the "operated" direction: a button's
``q`` is its depression in metres, a lever's its turn in radians.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import sapien

from .scene import UPRIGHT, LinkSpec, box, cylinder, rgba

_S = float(np.sqrt(0.5))
#: Joint-frame rotations (wxyz) mapping the joint's x axis onto a parent-frame direction.
AXES: dict[str, tuple[float, float, float, float]] = {
    "+x": (1.0, 0.0, 0.0, 0.0),
    "-x": (0.0, 0.0, 0.0, 1.0),
    "+y": (_S, 0.0, 0.0, _S),
    "-y": (_S, 0.0, 0.0, -_S),
    "+z": (_S, 0.0, -_S, 0.0),
    "-z": (_S, 0.0, _S, 0.0),
}


def moving_part(name: str, shapes: Sequence, parent: str, kind: str, origin: Sequence[float], axis: str,
                limits: tuple[float, float], friction: float = 0.0, damping: float = 0.0) -> LinkSpec:
    """A link that slides along (``kind="prismatic"``) or turns about (``"revolute"``)
    ``axis`` (a key of :data:`AXES`, in the parent's frame) through the point ``origin``
    of the parent. ``shapes`` are given in a frame at ``origin`` with the parent's
    orientation (so a part is drawn as it sits at joint value 0)."""
    q = AXES[axis]
    return LinkSpec(
        name=name, shapes=shapes, parent=parent, joint=kind, limits=limits,
        pose_in_parent=sapien.Pose(list(origin), q),
        # the child frame is the joint frame turned back, so the shapes keep the parent's axes
        pose_in_child=sapien.Pose([0.0, 0.0, 0.0], q),
        friction=friction, damping=damping,
    )


def spring(j, stiffness: float, damping: float, target: float = 0.0, force_limit: float = 1e3) -> None:
    """Make joint ``j`` spring back to ``target`` (a PD drive: a button's return spring)."""
    j.set_drive_properties(stiffness, damping, force_limit=force_limit)
    j.set_drive_target(target)


#: Default push-button geometry (metres): a square housing (a floor and four walls) and a
#: round cap that travels down into it.
BUTTON_HALF_WIDTH = 0.035
BUTTON_WALL = 0.009
BUTTON_FLOOR = 0.006
BUTTON_WALL_HEIGHT = 0.024
BUTTON_CAP_RADIUS = 0.022
BUTTON_CAP_HALF = 0.008
BUTTON_TRAVEL = 0.012
#: Gap left under the cap at full travel.
BUTTON_CLEARANCE = 0.004


def button_housing(at: Sequence[float], color="gray", half_width: float = BUTTON_HALF_WIDTH) -> list:
    """The shapes of a button's housing with its bottom centre at ``at`` (parent frame)."""
    x, y, z = (float(v) for v in at)
    w, t = half_width, BUTTON_WALL
    hz = BUTTON_WALL_HEIGHT / 2
    return [
        box((w, w, BUTTON_FLOOR / 2), (x, y, z + BUTTON_FLOOR / 2), color),
        box((t / 2, w, hz), (x + w - t / 2, y, z + hz), color),
        box((t / 2, w, hz), (x - w + t / 2, y, z + hz), color),
        box((w - t, t / 2, hz), (x, y + w - t / 2, z + hz), color),
        box((w - t, t / 2, hz), (x, y - w + t / 2, z + hz), color),
    ]


def cap_rest_centre_z(travel: float = BUTTON_TRAVEL) -> float:
    """Height of a cap's centre at rest above its housing's bottom."""
    return BUTTON_FLOOR + BUTTON_CLEARANCE + travel + BUTTON_CAP_HALF


def cap_rest_top_z(travel: float = BUTTON_TRAVEL) -> float:
    """Height of a cap's top at rest above its housing's bottom."""
    return cap_rest_centre_z(travel) + BUTTON_CAP_HALF


def button_links(prefix: str, color, parent: str | None = None, at: Sequence[float] = (0.0, 0.0, 0.0),
                 travel: float = BUTTON_TRAVEL, housing_color="gray", cap_radius: float = BUTTON_CAP_RADIUS,
                 half_width: float = BUTTON_HALF_WIDTH, damping: float = 1.0) -> list[LinkSpec]:
    """A push button: a housing and a cap (link ``{prefix}cap``) that slides down into it
    by up to ``travel`` metres (joint value = depression).

    With ``parent`` None the housing is the root link ``{prefix}base`` (its bottom centre
    at the articulation's origin); otherwise the housing's shapes are added as a fixed
    link ``{prefix}base`` under ``parent`` with its bottom centre at ``at`` (parent frame).
    Call :func:`spring` on the cap's joint after building (the return spring).
    """
    base = f"{prefix}base"
    where = (0.0, 0.0, 0.0) if parent is None else tuple(at)
    links = [LinkSpec(base, button_housing(where, housing_color, half_width), parent=parent)]
    centre = (where[0], where[1], where[2] + cap_rest_centre_z(travel))
    cap = [cylinder(cap_radius, BUTTON_CAP_HALF, (0, 0, 0), color, q=UPRIGHT)]
    links.append(moving_part(f"{prefix}cap", cap, base, "prismatic", centre, "-z", (0.0, travel), damping=damping))
    return links


def set_color(struct, color, emission: Sequence[float] | None = None) -> None:
    """Recolour every visual shape of an actor or link (``struct``) in place: the scene
    need not be rebuilt, so a reset can draw colours per episode. ``emission`` (rgb)
    makes it glow (a lit bulb)."""
    rgba_ = rgba(color)
    for obj in struct._objs:
        entity = getattr(obj, "entity", obj)
        comp = entity.find_component_by_type(sapien.render.RenderBodyComponent)
        if comp is None:
            continue
        for shape in comp.render_shapes:
            shape.material.set_base_color(rgba_)
            if emission is not None:
                shape.material.set_emission([*emission, 1.0])


def tcp_near(env, pose: sapien.Pose, tol: float = 0.03) -> bool:
    """Whether the TCP is within ``tol`` metres of ``pose`` (an approach's completion)."""
    p = env.unwrapped.agent.tcp.pose.sp.p
    return bool(np.linalg.norm(np.asarray(p) - np.asarray(pose.p)) < tol)


def rocker_links(housing_half: Sequence[float], rocker_half: Sequence[float], angle: float,
                 housing_color="white", rocker_color="silver", mark_color="red",
                 friction: float = 0.05, damping: float = 0.2) -> list[LinkSpec]:
    """A rocker switch on top of a box housing (root link ``housing``, its bottom centre at
    the origin): the rocker (link ``rocker``) turns about the housing's y axis through the
    centre of its top, between ``-angle`` (off: its +x end, marked ``mark_color``, raised)
    and ``+angle`` (on: pressed down). Joint friction holds it where it is left."""
    hx, hy, hz = housing_half
    rx, ry, rz = rocker_half
    # the rocker sits on a pivot ridge, high enough that its ends never touch the housing
    gap = rx * float(np.sin(angle)) + 0.003
    housing = [box((hx, hy, hz), (0.0, 0.0, hz), housing_color),
               box((0.004, ry, (gap - 0.002) / 2), (0.0, 0.0, 2 * hz + (gap - 0.002) / 2), "gray")]
    pivot = (0.0, 0.0, 2 * hz + gap + rz)
    mark = (0.35 * rx, ry, 0.0015)
    rocker = [box((rx, ry, rz), (0.0, 0.0, 0.0), rocker_color),
              box(mark, (rx - mark[0], 0.0, rz + mark[2]), mark_color)]
    return [LinkSpec("housing", housing),
            moving_part("rocker", rocker, "housing", "revolute", pivot, "+y", (-angle, angle),
                        friction=friction, damping=damping)]


def rocker_point(rocker_pose: sapien.Pose, x: float, z: float) -> np.ndarray:
    """World position of the point (x, 0, z) of a rocker link's frame."""
    return np.asarray((rocker_pose * sapien.Pose([x, 0.0, z])).p, dtype=np.float64)


def tube_shapes(radius: float, wall: float, height: float, color, staves: int = 12, bottom: bool = True,
                z0: float = 0.0) -> list:
    """A hollow upright cylinder (a jar, a socket) from ``staves`` boxes around its axis,
    with a floor when ``bottom``; its bottom centre at (0, 0, ``z0``)."""
    shapes = []
    half_w = radius * float(np.tan(np.pi / staves)) + 0.001  # staves overlap a little
    for k in range(staves):
        a = 2 * np.pi * k / staves
        c = radius - wall / 2
        q = (float(np.cos(a / 2)), 0.0, 0.0, float(np.sin(a / 2)))
        shapes.append(box((wall / 2, half_w, height / 2), (c * np.cos(a), c * np.sin(a), z0 + height / 2), color, q=q))
    if bottom:
        shapes.append(cylinder(radius, 0.004, (0.0, 0.0, z0 + 0.004), color, q=UPRIGHT))
    return shapes


def yaw_of(pose: sapien.Pose) -> float:
    """The yaw (rotation about world z) of an upright pose's x axis."""
    R = pose.to_transformation_matrix()
    return float(np.arctan2(R[1, 0], R[0, 0]))


def wrap_angle(a: float) -> float:
    """``a`` wrapped into [-pi, pi)."""
    return float((a + np.pi) % (2 * np.pi) - np.pi)


class TwistTracker:
    """Accumulates how far an actor has turned about the vertical while a condition holds
    (e.g. a lid while it sits on its jar): call :meth:`update` after every physics step;
    it restarts from zero whenever the condition stops holding."""

    def __init__(self):
        self.reset()

    def reset(self) -> None:
        self.total = 0.0
        self._last: float | None = None

    def update(self, pose: sapien.Pose, active: bool) -> None:
        if not active:
            self.reset()
            return
        yaw = yaw_of(pose)
        if self._last is not None:
            self.total += wrap_angle(yaw - self._last)
        self._last = yaw


def set_friction(struct, friction: float) -> None:
    """Give every collision shape of an actor or link (``struct``) the friction coefficient
    ``friction`` (static = dynamic, no restitution). Done after building, since
    :class:`~.scene.Shape`'s ``friction`` field calls an API the ManiSkill scene lacks."""
    import sapien.physx as physx

    material = physx.PhysxMaterial(friction, friction, 0.0)
    for obj in struct._objs:
        comp = obj if isinstance(obj, physx.PhysxRigidBaseComponent) else \
            obj.find_component_by_type(physx.PhysxRigidBaseComponent)
        for shape in comp.get_collision_shapes():
            shape.set_physical_material(material)

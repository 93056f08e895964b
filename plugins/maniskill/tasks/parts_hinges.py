"""Shared parts of the "hinges" task family: doors on vertical hinges (open / close a
cabinet door, a microwave door) and lids on horizontal hinges opened by a tab.

Not a task module: it registers nothing (``load_all`` imports it harmlessly).

Vertical-hinge doors (:class:`DoorSpec`, :func:`build_door`). The cabinet is a solid
block (its inside is never reached, so it needs no walls) with a door plate in front of
its front face, hinged on one vertical edge. The handle is a vertical bar standing off
the door's outer face near its free edge, held by two short posts in its lower part, so
that the bar's top ``handle_free`` metres are free: the hand grasps it **from above**,
pointing down, with its fingers closing along the door plane. Swinging the door is then
a turn of a downward-pointing hand about a vertical line, which the Panda's last joint
(+-166 degrees) and the screw planner follow along the arc. (The containers family's
earlier door attempt grasped a bar horizontally and had to pitch and yaw the wrist at
once, which the screw planner refused; see docs/tasks/bulbs-doors.md.)

Frame convention: the articulation root is the cabinet's bottom centre; its front face
is the root's -x side (the robot's side when the cabinet faces it). The door's joint
angle is its outward swing (radians, 0 = closed); the hinge is on the root's +y edge
(``hinge_side`` = +1) or its -y edge (-1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import sapien

from .parts_surface import MaterialScene, hinge_line, joint_angle, set_joint_angle
from .scene import LinkSpec, box, build_articulation

_S = float(np.sqrt(0.5))
#: Joint-frame rotations (wxyz) turning the joint's x axis onto the root's +z / -z.
_AXIS_Q = {+1.0: (_S, 0.0, -_S, 0.0), -1.0: (_S, 0.0, _S, 0.0)}
#: Surface friction of the door and its handle (grasped / pushed parts).
PART_FRICTION = 1.5


@dataclass
class DoorSpec:
    """A block cabinet with a door on a vertical hinge (see the module docstring).

    ``body`` = the block's half sizes (depth, width, height halves); the door covers its
    whole front face. ``handle_inset`` = distance of the bar's centre from the door's free
    edge; ``standoff`` = bar centre to the door's outer face; ``handle_half`` = the bar's
    half thickness; the bar runs from ``handle_bottom`` above the door's bottom up to the
    door's top, and its posts leave the top ``handle_free`` metres of it free.
    """

    body: tuple[float, float, float] = (0.08, 0.1, 0.1)
    hinge_side: float = -1.0
    thickness: float = 0.012
    handle_inset: float = 0.025
    standoff: float = 0.035
    handle_half: float = 0.007
    handle_bottom: float = 0.06
    handle_free: float = 0.055
    limits: tuple[float, float] = (0.0, 1.9)
    friction: float = 0.05
    damping: float = 1.0
    body_color: str = "wood"
    door_color: str = "brown"
    handle_color: str = "silver"

    @property
    def width(self) -> float:
        return 2 * self.body[1]

    @property
    def height(self) -> float:
        return 2 * self.body[2]

    @property
    def hinge_in_root(self) -> np.ndarray:
        """The hinge line's bottom point: the door's outer face on its hinge edge."""
        bx, by, _ = self.body
        return np.array([-bx - self.thickness, self.hinge_side * by, 0.0])

    @property
    def axis_sign(self) -> float:
        """The hinge axis (opening positive) is the root's ``axis_sign`` * z: a door hinged
        on the +y edge swings out (its free edge toward -x) by turning about -z."""
        return -self.hinge_side

    def in_door(self, r: float, n: float, z: float) -> np.ndarray:
        """A point in door coordinates (root axes, origin on the hinge, door closed):
        ``r`` metres along the door from the hinge toward its free edge, ``n`` metres out
        from its outer face (toward the robot), ``z`` above the door's bottom."""
        return np.array([-n, -self.hinge_side * r, z])

    def handle_top(self) -> np.ndarray:
        """The bar's top centre in door coordinates."""
        return self.in_door(self.width - self.handle_inset, self.standoff, self.height)


def _door_shapes(spec: DoorSpec) -> list:
    t = spec.thickness
    w, h = spec.width, spec.height
    door = [box([t / 2, w / 2 - 0.002, h / 2 - 0.002], p=spec.in_door(w / 2, -t / 2, h / 2), color=spec.door_color,
                friction=PART_FRICTION)]
    hh = spec.handle_half
    bar_len = h - spec.handle_bottom
    r = w - spec.handle_inset
    door.append(box([hh, hh, bar_len / 2], p=spec.in_door(r, spec.standoff, spec.handle_bottom + bar_len / 2),
                    color=spec.handle_color, friction=PART_FRICTION))
    post_len = spec.standoff - hh
    # two posts in the bar's lower part: its top stays free for a top-down grasp
    for z in (spec.handle_bottom + 0.008, h - spec.handle_free - 0.006):
        door.append(box([post_len / 2, 0.004, 0.005], p=spec.in_door(r, post_len / 2, z), color=spec.handle_color))
    return door


def build_door(scene, name: str, spec: DoorSpec):
    """The articulation of :class:`DoorSpec`: links ``body`` (root, fixed) and ``door``."""
    bx, by, bz = spec.body
    body = [box([bx, by, bz], p=[0, 0, bz], color=spec.body_color)]
    q = _AXIS_Q[spec.axis_sign]
    links = [
        LinkSpec("body", body),
        # pose_in_child = the same turn as pose_in_parent: the door link's frame is the root's
        # axes moved onto the hinge (door coordinates, see DoorSpec.in_door)
        LinkSpec("door", _door_shapes(spec), parent="body", joint="revolute", limits=spec.limits,
                 pose_in_parent=sapien.Pose(spec.hinge_in_root, q), pose_in_child=sapien.Pose(q=q),
                 friction=spec.friction, damping=spec.damping),
    ]
    return build_articulation(MaterialScene(scene), name, links)


#: The door's outward swing (radians; 0 = closed) and its setter.
door_angle, set_door_angle = joint_angle, set_joint_angle


def door_hinge(art: Any, spec: DoorSpec) -> tuple[np.ndarray, np.ndarray]:
    """The hinge line in the world: (its bottom point, its unit axis: opening positive)."""
    return hinge_line(art, spec.hinge_in_root, (0.0, 0.0, spec.axis_sign))


def door_point(art: Any, spec: DoorSpec, p_door: Sequence[float], angle: float | None = None) -> np.ndarray:
    """World position of a point in door coordinates with the door at ``angle`` (its
    current angle by default)."""
    from transforms3d.axangles import axangle2mat

    a = door_angle(art) if angle is None else float(angle)
    root = art.pose.sp
    R = root.to_transformation_matrix()[:3, :3]
    turn = axangle2mat([0.0, 0.0, spec.axis_sign], a)
    return np.asarray(root.p) + R @ (spec.hinge_in_root + turn @ np.asarray(p_door, dtype=np.float64))


def door_normal(art: Any, spec: DoorSpec, angle: float | None = None) -> np.ndarray:
    """The door's outer-face normal in the world (horizontal unit vector)."""
    o = door_point(art, spec, spec.in_door(0.0, 0.0, 0.0), angle)
    return door_point(art, spec, spec.in_door(0.0, 1.0, 0.0), angle) - o


# ---------------------------------------------------------------- lids with a tab
@dataclass
class TabSpec:
    """An upright tab on a lid's free edge (see :func:`tab_shapes`): half sizes across
    the lid (``half_width``), above it (``half_height``) and along the lid's depth
    (``half_thickness``)."""

    half_width: float = 0.03
    half_height: float = 0.0175
    half_thickness: float = 0.004
    color: str = "silver"

    def center(self, spec: Any) -> np.ndarray:
        """The tab's centre in lid coordinates of the :class:`~.parts_surface.LidSpec` ``spec``."""
        return np.array([-spec.lid_depth + self.half_thickness, 0.0, 2 * spec.lid_half[2] + self.half_height])

    def top(self, spec: Any) -> np.ndarray:
        """The centre of the tab's top edge in lid coordinates."""
        return self.center(spec) + [0.0, 0.0, self.half_height]


def build_tab_lid(scene, name: str, spec: Any, tab: TabSpec):
    """A :class:`~.parts_surface.LidSpec` articulation (links ``body`` and ``lid``, the
    same frames as :func:`~.parts_surface.build_hinged_lid`, so its ``lid_angle``,
    ``hinge_frame``, ``lid_point`` and ``hold_lid`` apply) whose lid carries ``tab``."""
    from .parts_surface import HINGE_Q

    bx, by, bz = spec.body
    if spec.hollow:
        w = spec.wall
        body = [box([bx, by, w / 2], p=[0, 0, w / 2], color=spec.body_color)]
        for s in (-1, 1):
            body.append(box([w / 2, by, bz], p=[s * (bx - w / 2), 0, bz], color=spec.body_color))
            body.append(box([bx, w / 2, bz], p=[0, s * (by - w / 2), bz], color=spec.body_color))
    else:
        body = [box([bx, by, bz], p=[0, 0, bz], color=spec.body_color)]
    lx, ly, lt = spec.lid_half
    lid = [box([lx, ly, lt], p=[-lx, 0, lt], color=spec.lid_color, friction=PART_FRICTION)]
    lid.append(box([tab.half_thickness, tab.half_width, tab.half_height], p=tab.center(spec), color=tab.color,
                   friction=PART_FRICTION))
    links = [
        LinkSpec("body", body),
        LinkSpec("lid", lid, parent="body", joint="revolute", limits=spec.limits,
                 pose_in_parent=sapien.Pose(spec.hinge_in_root, HINGE_Q), pose_in_child=sapien.Pose(q=HINGE_Q),
                 friction=spec.friction, damping=spec.damping),
    ]
    return build_articulation(MaterialScene(scene), name, links)


def recolor(struct: Any, rgb: Sequence[float], keep_last: int = 0) -> None:
    """Recolour a link's visual shapes in place (per episode, no rebuild), leaving its
    last ``keep_last`` shapes (in build order: a tab, a handle) as they are."""
    for obj in struct._objs:
        entity = getattr(obj, "entity", obj)
        comp = entity.find_component_by_type(sapien.render.RenderBodyComponent)
        if comp is None:
            continue
        shapes = list(comp.render_shapes)
        for shape in shapes[:len(shapes) - keep_last]:
            shape.material.set_base_color([*map(float, rgb[:3]), 1.0])


__all__ = ["recolor", "TabSpec", "build_tab_lid", "DoorSpec", "build_door", "door_angle", "set_door_angle", "door_hinge", "door_point", "door_normal",
           "PART_FRICTION", "HingedDoorEnv"]


# ---------------------------------------------------------------- the door tasks' base env
from .scene import LexiTableEnv, yaw_quat  # noqa: E402  (kept next to its only user)


class HingedDoorEnv(LexiTableEnv):
    """Base env of the door tasks: one :class:`DoorSpec` cabinet facing the robot.

    Subclasses set ``SPEC``, the placement ranges and ``START_DEG`` (the door's start
    angle range, degrees) and implement ``_success``.
    """

    SPEC = DoorSpec()
    #: the root's (bottom centre's) world x, y and yaw ranges
    X = (0.16, 0.2)
    Y = (-0.06, 0.06)
    YAW = (-0.15, 0.15)
    START_DEG = (0.0, 0.0)
    NAME = "cabinet"

    def _load_objects(self, options):
        self.cabinet = build_door(self.scene, self.NAME, self.SPEC)

    def _init_objects(self, rng):
        x, y, yaw = rng.uniform(*self.X), rng.uniform(*self.Y), rng.uniform(*self.YAW)
        self.cabinet.set_pose(sapien.Pose([x, y, 0.0], yaw_quat(yaw)))
        self.start_angle = float(np.deg2rad(rng.uniform(*self.START_DEG)))
        set_door_angle(self.cabinet, self.start_angle)

    def door_angle(self) -> float:
        return door_angle(self.cabinet)

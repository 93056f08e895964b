"""Shared parts of the "containers" task family (drawers, cupboards, safes, doors, microwaves).

One parametrised builder, :class:`Container`, makes every articulated container of the
family: an open-front box (any subset of bottom/top/left/right/back walls, so a door
frame is a box without back and bottom) with optional horizontal shelves, optional
drawers (prismatic links stacked in the compartments, each with a vertical bar handle)
and an optional front door (a revolute link about a vertical hinge on the left or right
edge, with a vertical bar handle near its free edge; or the same door fixed at an angle).

Frame convention (the container's root frame): the origin is the bottom centre of the
front plane; +x points into the container (away from the robot when it is placed facing
it), y is lateral and z up. Positive joint values are the "opening" direction: a
drawer's ``q`` is how far it is pulled out (metres, along the container's -x), a door's
its outward swing (radians). Handles are vertical bars, so the hand grasps them
horizontally with the fingers closing sideways and its thin side (6 cm) vertical.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
import sapien

from .scene import LexiTableEnv, LinkSpec, box, build_articulation, joint, link, set_pose, yaw_quat

_S = float(np.sqrt(0.5))
#: Joint-frame rotations (wxyz) mapping the joint's x axis onto a parent-frame direction.
AXES: dict[str, tuple[float, float, float, float]] = {
    "-x": (0.0, 0.0, 0.0, 1.0),
    "+z": (_S, 0.0, -_S, 0.0),
    "-z": (_S, 0.0, _S, 0.0),
}

#: Handle geometry: a square bar of this half thickness, held this far in front of the
#: face it is mounted on (bar centre to face), on two small standoffs.
HANDLE_HALF = 0.006
HANDLE_STANDOFF = 0.04
HANDLE_FRICTION = 1.5  # friction of every moving part (drawers, doors)
#: Gap between moving parts and the body.
GAP = 0.005


def handle_shapes(at: Sequence[float], half_length: float, color="silver") -> list:
    """A vertical bar handle whose bar centre is at ``at`` (link frame), mounted on a
    face at ``at + HANDLE_STANDOFF`` along +x (the handle sticks out along -x)."""
    x, y, z = (float(v) for v in at)
    s = HANDLE_STANDOFF - HANDLE_HALF
    shapes = [box((HANDLE_HALF, HANDLE_HALF, half_length), (x, y, z), color)]
    for dz in (-1, 1):
        shapes.append(box((s / 2, 0.005, 0.005), (x + HANDLE_HALF + s / 2, y, z + dz * (half_length - 0.006)),
                          color))
    return shapes


@dataclass
class Container:
    """An open-front box with shelves, drawers and/or a hinged door (see the module doc).

    ``shelves``: heights (root frame) of the top surfaces of horizontal shelves.
    ``drawers``: how many drawers fill the interior (stacked, bottom first; dividers are
    added between them). ``door``: None, "left" (hinge on the +y edge) or "right" (hinge
    on the -y edge). ``door_fixed_at``: build the door fixed at this angle (radians)
    instead of on a revolute joint.
    """

    width: float
    depth: float
    height: float
    wall: float = 0.01
    walls: tuple[str, ...] = ("bottom", "top", "left", "right", "back")
    shelves: tuple[float, ...] = ()
    drawers: int = 0
    drawer_travel: float = 0.18
    door: str | None = None
    door_thickness: float = 0.015
    door_fixed_at: float | None = None
    door_travel: float = 1.9
    door_bottom: float = 0.0
    color: str | Sequence[float] = "wood"
    front_color: str | Sequence[float] = "brown"
    joint_friction: float = 0.05
    joint_damping: float = 2.0
    extra_body: list = field(default_factory=list)

    # ---- geometry ------------------------------------------------------------------
    @property
    def interior_z(self) -> tuple[float, float]:
        lo = self.wall if "bottom" in self.walls else 0.0
        hi = self.height - (self.wall if "top" in self.walls else 0.0)
        return lo, hi

    def drawer_compartments(self) -> list[tuple[float, float]]:
        """(bottom, top) heights of each drawer's compartment, bottom drawer first."""
        lo, hi = self.interior_z
        n = self.drawers
        h = (hi - lo - (n - 1) * self.wall) / n
        return [(lo + i * (h + self.wall), lo + i * (h + self.wall) + h) for i in range(n)]

    def drawer_handle(self, i: int) -> np.ndarray:
        """Drawer ``i``'s bar centre in its link frame."""
        z0, z1 = self.drawer_compartments()[i]
        return np.array([-0.012 - HANDLE_STANDOFF, 0.0, (z1 - z0) / 2])

    def drawer_inner(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Drawer ``i``'s inner floor centre (link frame) and inner half sizes (x, y)."""
        iw = self.width - 2 * self.wall - 2 * GAP - 0.016
        dd = self.depth - self.wall - 0.01 - 0.008
        return np.array([dd / 2, 0.0, GAP + 0.008]), np.array([dd / 2, iw / 2])

    @property
    def door_width(self) -> float:
        return self.width

    @property
    def door_height(self) -> float:
        return self.height - self.door_bottom

    def door_handle(self) -> np.ndarray:
        """The door's bar centre in the door link frame (origin on the hinge axis)."""
        s = 1.0 if self.door == "right" else -1.0
        return np.array([-self.door_thickness / 2 - HANDLE_STANDOFF, s * (self.door_width - 0.045),
                         self.door_height / 2])

    def hinge_point(self) -> np.ndarray:
        """The hinge axis' bottom point in the root frame."""
        s = -1.0 if self.door == "right" else 1.0
        return np.array([-self.door_thickness / 2 - 0.002, s * self.width / 2, self.door_bottom])

    # ---- links ---------------------------------------------------------------------
    def body_shapes(self) -> list:
        W, D, H, t = self.width, self.depth, self.height, self.wall
        c = self.color
        shapes = []
        if "bottom" in self.walls:
            shapes.append(box((D / 2, W / 2, t / 2), (D / 2, 0, t / 2), c))
        if "top" in self.walls:
            shapes.append(box((D / 2, W / 2, t / 2), (D / 2, 0, H - t / 2), c))
        for side, sy in (("left", 1), ("right", -1)):
            if side in self.walls:
                shapes.append(box((D / 2, t / 2, H / 2), (D / 2, sy * (W / 2 - t / 2), H / 2), c))
        if "back" in self.walls:
            shapes.append(box((t / 2, W / 2, H / 2), (D - t / 2, 0, H / 2), c))
        for z in self.shelves:
            shapes.append(box((D / 2 - t / 2, W / 2 - t, t / 2), (D / 2 - t / 2, 0, z - t / 2), c))
        comps = self.drawer_compartments() if self.drawers else []
        for (_, z1), _next in zip(comps[:-1], comps[1:]):
            shapes.append(box((D / 2, W / 2 - t, t / 2), (D / 2, 0, z1 + t / 2), c))
        return shapes + list(self.extra_body)

    def drawer_link(self, i: int, color=None) -> LinkSpec:
        z0, z1 = self.drawer_compartments()[i]
        ch = z1 - z0
        fc = color or self.front_color
        ft = 0.012  # front panel thickness
        iw = self.width - 2 * self.wall - 2 * GAP
        dd = self.depth - self.wall - 0.01
        sh = ch - 2 * GAP - 0.02  # side height (lower than the compartment)
        w = 0.008
        shapes = [
            box((ft / 2, self.width / 2 - self.wall - 0.002, ch / 2 - 0.003), (-ft / 2, 0, ch / 2), fc),
            box((dd / 2, iw / 2, w / 2), (dd / 2, 0, GAP + w / 2), self.color),
            box((dd / 2, w / 2, sh / 2), (dd / 2, iw / 2 - w / 2, GAP + sh / 2), self.color),
            box((dd / 2, w / 2, sh / 2), (dd / 2, -iw / 2 + w / 2, GAP + sh / 2), self.color),
            box((w / 2, iw / 2, sh / 2), (dd - w / 2, 0, GAP + sh / 2), self.color),
            *handle_shapes(self.drawer_handle(i), min(0.03, ch / 2 - 0.015)),
        ]
        q = AXES["-x"]
        return LinkSpec(name=f"drawer{i}", shapes=shapes, parent="body", joint="prismatic",
                        limits=(0.0, self.drawer_travel),
                        pose_in_parent=sapien.Pose([0.0, 0.0, z0], q), pose_in_child=sapien.Pose([0, 0, 0], q),
                        friction=self.joint_friction, damping=self.joint_damping)

    def door_link(self) -> LinkSpec:
        s = 1.0 if self.door == "right" else -1.0  # the panel extends from the hinge along s*y
        dt, dw, dh = self.door_thickness, self.door_width, self.door_height
        shapes = [box((dt / 2, dw / 2 - 0.002, dh / 2 - 0.002), (0.0, s * dw / 2, dh / 2), self.front_color),
                  *handle_shapes(self.door_handle(), min(0.05, dh / 2 - 0.03))]
        q = AXES["+z"] if self.door == "right" else AXES["-z"]
        hinge = self.hinge_point()
        if self.door_fixed_at is not None:
            turn = sapien.Pose(q=[np.cos(self.door_fixed_at / 2), np.sin(self.door_fixed_at / 2), 0, 0])
            return LinkSpec(name="door", shapes=shapes, parent="body", joint="fixed",
                            pose_in_parent=sapien.Pose(list(hinge), q) * turn,
                            pose_in_child=sapien.Pose([0, 0, 0], q))
        return LinkSpec(name="door", shapes=shapes, parent="body", joint="revolute",
                        limits=(0.0, self.door_travel),
                        pose_in_parent=sapien.Pose(list(hinge), q), pose_in_child=sapien.Pose([0, 0, 0], q),
                        friction=self.joint_friction, damping=self.joint_damping)

    def links(self, drawer_colors: Sequence | None = None) -> list[LinkSpec]:
        specs = [LinkSpec(name="body", shapes=self.body_shapes())]
        for i in range(self.drawers):
            specs.append(self.drawer_link(i, drawer_colors[i] if drawer_colors else None))
        if self.door:
            specs.append(self.door_link())
        return specs

    def build(self, scene, name: str, drawer_colors: Sequence | None = None):
        """The articulation (fixed root), placed at the origin; place it with set_pose."""
        art = build_articulation(scene, name, self.links(drawer_colors), fix_root=True)
        # (Shape.friction calls a scene method ManiSkill's scene lacks: set it after building)
        for lk in art.get_links():
            if lk.get_name() != "body":
                set_friction(lk, HANDLE_FRICTION)
        return art


def set_friction(obj, mu: float) -> None:
    """Give every collision shape of an actor or link friction ``mu`` (static and dynamic)."""
    import sapien.physx as physx

    mat = physx.PhysxMaterial(mu, mu, 0.0)
    for o in obj._objs:  # noqa: SLF001
        comp = o if isinstance(o, physx.PhysxRigidBaseComponent) else o.find_component_by_type(
            physx.PhysxRigidBaseComponent)
        for shape in comp.get_collision_shapes():
            shape.set_physical_material(mat)


# ---- reading an articulation's state ----------------------------------------------------
def qpos_of(art, j) -> float:
    """Joint ``j``'s position (float)."""
    v = j.qpos
    return float(v.reshape(-1)[0]) if hasattr(v, "reshape") else float(v)


def set_joint(art, j, value: float) -> None:
    """Set one joint of ``art`` (the others keep their positions), velocities zeroed."""
    import torch

    qpos = art.get_qpos().clone()
    idx = [jj.name for jj in art.get_active_joints()].index(j.name)
    qpos[:, idx] = float(value)
    art.set_qpos(qpos)
    art.set_qvel(torch.zeros_like(qpos))


def world(pose: sapien.Pose, p: Sequence[float]) -> np.ndarray:
    """Point ``p`` of a frame at ``pose`` in the world frame."""
    return np.asarray((pose * sapien.Pose(np.asarray(p, dtype=np.float64))).p, dtype=np.float64)


# ---- the drawer cabinet shared by open_drawer, close_drawer and put_item_in_drawer ------------
#: RLBench's drawer names, bottom first (index = drawer link index).
DRAWER_NAMES = ("bottom", "middle", "top")

#: The three-drawer cabinet (32 cm wide, 24 cm deep, 24 cm high: the Panda reaches a handle
#: horizontally only below ~0.2 m; drawers pull out 18 cm).
DRAWER_CABINET = Container(width=0.32, depth=0.24, height=0.24, drawers=3, drawer_travel=0.18)


def in_frame(pose: sapien.Pose, p: Sequence[float]) -> np.ndarray:
    """World point ``p`` expressed in the frame at ``pose``."""
    return np.asarray((pose.inv() * sapien.Pose(np.asarray(p, dtype=np.float64))).p, dtype=np.float64)


class DrawerCabinetEnv(LexiTableEnv):
    """A three-drawer cabinet facing the robot; ``self.target`` is the named drawer.

    Not registered itself: open_drawer, close_drawer and put_item_in_drawer subclass it.
    """

    CABINET = DRAWER_CABINET
    #: Where the cabinet's front plane lies (world x), its lateral offset and yaw.
    FRONT_X = (0.10, 0.13)
    Y_RANGE = (-0.08, 0.08)
    YAW_RANGE = (-0.2, 0.2)

    def _load_objects(self, options: dict) -> None:
        self.cabinet = self.CABINET.build(self.scene, "cabinet")
        self.drawer_links = [link(self.cabinet, f"drawer{i}") for i in range(self.CABINET.drawers)]
        self.drawer_joints = [joint(self.cabinet, f"drawer{i}") for i in range(self.CABINET.drawers)]
        self.target = 0

    #: The arm's start configuration: TCP pointing down at (-0.2, 0, 0.3), pulled back from
    #: ManiSkill's rest pose (whose hand, at x ~ 0, z > 0.17, would be inside an open top
    #: drawer); the 7 arm joints get the table scene's noise (0.02 rad) on top.
    START_QPOS = (0.0, -0.378, 0.0, -2.547, 0.0, 2.184, 0.785, 0.04, 0.04)

    def _reset_arm(self, rng: np.random.RandomState) -> None:
        import torch

        q = np.asarray(self.START_QPOS, dtype=np.float64).copy()
        q[:7] += rng.normal(0.0, self.robot_init_qpos_noise, 7)
        self.agent.reset(torch.tensor(q[None], dtype=torch.float32, device=self.device))

    def _place_cabinet(self, rng: np.random.RandomState) -> None:
        self._reset_arm(rng)
        x = float(rng.uniform(*self.FRONT_X))
        y = float(rng.uniform(*self.Y_RANGE))
        yaw = float(rng.uniform(*self.YAW_RANGE))
        set_pose(self.cabinet, [x, y, 0.0], yaw_quat(yaw))
        self.cabinet.set_qpos(self.cabinet.get_qpos() * 0)
        self.cabinet.set_qvel(self.cabinet.get_qvel() * 0)

    def cabinet_pose(self) -> sapien.Pose:
        return self.cabinet.pose.sp

    def drawer_q(self, i: int | None = None) -> float:
        return qpos_of(self.cabinet, self.drawer_joints[self.target if i is None else i])

    def instruction_fields(self) -> dict[str, str]:
        return {"drawer": DRAWER_NAMES[self.target]}


def tcp_near(env, pose: sapien.Pose, tol: float = 0.03) -> bool:
    """Whether the TCP is within ``tol`` metres of ``pose``'s position (an approach check)."""
    p = env.agent.tcp.pose.sp.p
    return float(np.linalg.norm(np.asarray(p) - np.asarray(pose.p))) <= tol

"""Shared building blocks for lexibench's own ManiSkill tasks: a table-top base env and
actors and articulations made of boxes, cylinders and spheres (no downloaded assets).

A task file subclasses :class:`LexiTableEnv`, builds its objects in ``_load_objects`` with
:func:`build_actor` / :func:`build_articulation`, places them in ``_init_objects`` (use
:meth:`LexiTableEnv.episode_rng` for every random draw, so an env seed always gives the
same scene), and says when it is solved in ``_success``.

Geometry conventions (SAPIEN's): a box is given by its half sizes; a cylinder's axis is
its local x axis; a joint moves along / about the x axis of its joint frame
(``pose_in_parent`` / ``pose_in_child``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import sapien
import torch

from mani_skill.agents.robots import Panda
from mani_skill.envs.sapien_env import BaseEnv
from mani_skill.sensors.camera import CameraConfig
from mani_skill.utils import sapien_utils
from mani_skill.utils.scene_builder.table import TableSceneBuilder

#: RLBench's variation colours (rgb in [0, 1]), so instructions can name them.
COLORS: dict[str, tuple[float, float, float]] = {
    "red": (1.0, 0.0, 0.0), "maroon": (0.5, 0.0, 0.0), "lime": (0.0, 1.0, 0.0), "green": (0.0, 0.5, 0.0),
    "blue": (0.0, 0.0, 1.0), "navy": (0.0, 0.0, 0.5), "yellow": (1.0, 1.0, 0.0), "cyan": (0.0, 1.0, 1.0),
    "magenta": (1.0, 0.0, 1.0), "silver": (0.75, 0.75, 0.75), "gray": (0.5, 0.5, 0.5),
    "orange": (1.0, 0.5, 0.0), "olive": (0.5, 0.5, 0.0), "purple": (0.5, 0.0, 0.5), "teal": (0.0, 0.5, 0.5),
    "azure": (0.0, 0.5, 1.0), "violet": (0.5, 0.0, 1.0), "rose": (1.0, 0.0, 0.5), "black": (0.05, 0.05, 0.05),
    "white": (1.0, 1.0, 1.0), "brown": (0.45, 0.28, 0.12), "wood": (0.62, 0.45, 0.28),
}


def rgba(color: str | Sequence[float]) -> list[float]:
    """An RGBA list from a colour name of :data:`COLORS` or an rgb(a) sequence."""
    c = COLORS[color] if isinstance(color, str) else tuple(color)
    return [*c[:3], c[3] if len(c) > 3 else 1.0]


@dataclass
class Shape:
    """One primitive of an actor or link.

    ``kind``: "box" (``size`` = half sizes x, y, z), "cylinder" (``size`` = (radius,
    half length), axis along local x) or "sphere" (``size`` = (radius,)). ``pose`` is
    relative to the actor or link. ``collision=False`` makes a purely visual part (a
    marker a camera sees and the robot passes through).
    """

    kind: str
    size: Sequence[float]
    pose: sapien.Pose = field(default_factory=sapien.Pose)
    color: str | Sequence[float] = "gray"
    collision: bool = True
    visual: bool = True
    friction: float | None = None


def box(half: Sequence[float], p: Sequence[float] = (0, 0, 0), color="gray", q: Sequence[float] = (1, 0, 0, 0),
        **kw) -> Shape:
    """A box primitive with half sizes ``half`` centred at ``p``."""
    return Shape("box", tuple(half), sapien.Pose(p, q), color, **kw)


def cylinder(radius: float, half_length: float, p: Sequence[float] = (0, 0, 0), color="gray",
             q: Sequence[float] = (1, 0, 0, 0), **kw) -> Shape:
    """A cylinder primitive (axis along its local x); ``q`` turns it (e.g. upright)."""
    return Shape("cylinder", (radius, half_length), sapien.Pose(p, q), color, **kw)


def sphere(radius: float, p: Sequence[float] = (0, 0, 0), color="gray", **kw) -> Shape:
    """A sphere primitive."""
    return Shape("sphere", (radius,), sapien.Pose(p), color, **kw)


#: A quaternion that turns a cylinder's x axis to the world z axis (an upright cylinder).
UPRIGHT = (float(np.cos(np.pi / 4)), 0.0, float(-np.sin(np.pi / 4)), 0.0)


def _add_shapes(scene, builder, shapes: Sequence[Shape], density: float = 1000.0) -> None:
    for s in shapes:
        material = None
        if s.friction is not None:
            # static = dynamic friction, no restitution (ManiSkill's scene has no material factory)
            material = sapien.physx.PhysxMaterial(s.friction, s.friction, 0.0)
        if s.kind == "box":
            if s.collision:
                builder.add_box_collision(pose=s.pose, half_size=s.size, material=material, density=density)
            if s.visual:
                builder.add_box_visual(pose=s.pose, half_size=s.size,
                                       material=sapien.render.RenderMaterial(base_color=rgba(s.color)))
        elif s.kind == "cylinder":
            if s.collision:
                builder.add_cylinder_collision(pose=s.pose, radius=s.size[0], half_length=s.size[1], material=material,
                                               density=density)
            if s.visual:
                builder.add_cylinder_visual(pose=s.pose, radius=s.size[0], half_length=s.size[1],
                                            material=sapien.render.RenderMaterial(base_color=rgba(s.color)))
        elif s.kind == "sphere":
            if s.collision:
                builder.add_sphere_collision(pose=s.pose, radius=s.size[0], material=material, density=density)
            if s.visual:
                builder.add_sphere_visual(pose=s.pose, radius=s.size[0],
                                          material=sapien.render.RenderMaterial(base_color=rgba(s.color)))
        else:
            raise ValueError(f"unknown shape kind {s.kind!r}")


def build_actor(scene, name: str, shapes: Sequence[Shape], body_type: str = "dynamic",
                initial_pose: sapien.Pose | None = None, density: float | None = None):
    """An actor made of primitives. ``body_type``: dynamic, static or kinematic."""
    builder = scene.create_actor_builder()
    # NOTE: ``density`` is accepted but not applied: every task so far was tuned and its expert
    # measured with SAPIEN's default 1000 kg/m^3 while this argument was silently ignored.
    # Applying it (pass it to _add_shapes) changes those tasks' masses: re-measure them then.
    _add_shapes(scene, builder, shapes)
    builder.initial_pose = initial_pose or sapien.Pose()
    if body_type == "static":
        return builder.build_static(name=name)
    if body_type == "kinematic":
        return builder.build_kinematic(name=name)
    return builder.build(name=name)


def build_marker(scene, name: str, shape: Shape, initial_pose: sapien.Pose | None = None):
    """A visible, collision-free, kinematic marker (a goal a camera can see)."""
    shape.collision = False
    return build_actor(scene, name, [shape], body_type="kinematic", initial_pose=initial_pose)


@dataclass
class LinkSpec:
    """One link of an articulation and the joint that attaches it to its parent.

    ``joint``: "fixed", "prismatic" (moves along the joint frame's x axis) or "revolute"
    (turns about it). ``pose_in_parent`` places the joint frame in the parent link;
    ``pose_in_child`` places it in this link. ``friction`` and ``damping`` are the joint's.
    """

    name: str
    shapes: Sequence[Shape]
    parent: str | None = None
    joint: str = "fixed"
    limits: tuple[float, float] = (0.0, 0.0)
    pose_in_parent: sapien.Pose = field(default_factory=sapien.Pose)
    pose_in_child: sapien.Pose = field(default_factory=sapien.Pose)
    friction: float = 0.0
    damping: float = 0.0


def build_articulation(scene, name: str, links: Sequence[LinkSpec], initial_pose: sapien.Pose | None = None,
                       fix_root: bool = True):
    """An articulation from :class:`LinkSpec` s (the first is the root)."""
    ab = scene.create_articulation_builder()
    ab.set_name(name)
    builders: dict[str, Any] = {}
    for spec in links:
        parent = builders[spec.parent] if spec.parent else None
        lb = ab.create_link_builder(parent)
        lb.set_name(spec.name)
        _add_shapes(scene, lb, spec.shapes)
        if parent is not None:
            lb.set_joint_name(f"{spec.name}_joint")
            lb.set_joint_properties(spec.joint, limits=[list(spec.limits)] if spec.joint != "fixed" else [],
                                    pose_in_parent=spec.pose_in_parent, pose_in_child=spec.pose_in_child,
                                    friction=spec.friction, damping=spec.damping)
        builders[spec.name] = lb
    ab.initial_pose = initial_pose or sapien.Pose()
    return ab.build(name=name, fix_root_link=fix_root)


def link(articulation, name: str):
    """The link called ``name`` of a built articulation."""
    for lk in articulation.get_links():
        if lk.get_name() == name:
            return lk
    raise KeyError(name)


def joint(articulation, link_name: str):
    """The active joint that moves link ``link_name``."""
    for j in articulation.get_active_joints():
        if j.get_name() == f"{link_name}_joint":
            return j
    raise KeyError(link_name)


class LexiTableEnv(BaseEnv):
    """The table-top scene every lexibench task shares: ManiSkill's table and a Panda.

    Subclasses implement ``_load_objects``, ``_init_objects(rng)`` and ``_success()``;
    ``instruction_fields()`` names the episode's variation for the instruction template.
    """

    SUPPORTED_ROBOTS = ["panda"]
    agent: Panda

    def __init__(self, *args, robot_uids="panda", robot_init_qpos_noise=0.02, **kwargs):
        self.robot_init_qpos_noise = robot_init_qpos_noise
        super().__init__(*args, robot_uids=robot_uids, **kwargs)

    @property
    def _default_sensor_configs(self):
        pose = sapien_utils.look_at(eye=[0.3, 0, 0.6], target=[-0.1, 0, 0.1])
        return [CameraConfig("base_camera", pose, 128, 128, np.pi / 2, 0.01, 100)]

    @property
    def _default_human_render_camera_configs(self):
        pose = sapien_utils.look_at([0.6, 0.7, 0.6], [0.0, 0.0, 0.15])
        return CameraConfig("render_camera", pose, 512, 512, 1, 0.01, 100)

    def _load_agent(self, options: dict):
        super()._load_agent(options, sapien.Pose(p=[-0.615, 0, 0]))

    def _load_scene(self, options: dict):
        self.table_scene = TableSceneBuilder(self, robot_init_qpos_noise=self.robot_init_qpos_noise)
        self.table_scene.build()
        self._load_objects(options)

    def _initialize_episode(self, env_idx: torch.Tensor, options: dict):
        with torch.device(self.device):
            self.table_scene.initialize(env_idx)
            self._init_objects(self.episode_rng())

    def episode_rng(self) -> np.random.RandomState:
        """The episode's random state (seeded by ``reset(seed=...)``; one env per process on CPU).

        ManiSkill keeps a ``numpy.random.RandomState`` per env: draw with ``uniform``,
        ``randint``, ``choice``, ``permutation`` (not the Generator-only ``integers``).
        """
        return self._batched_episode_rng[0]

    def evaluate(self) -> dict[str, Any]:
        return {"success": torch.tensor([bool(self._success())], device=self.device)}

    def instruction_fields(self) -> dict[str, str]:
        """Placeholders of this episode's instruction (e.g. {"color": "red"})."""
        return {}

    # ---- to implement
    def _load_objects(self, options: dict) -> None:
        raise NotImplementedError

    def _init_objects(self, rng: np.random.RandomState) -> None:
        raise NotImplementedError

    def _success(self) -> bool:
        raise NotImplementedError

    def _get_obs_extra(self, info: dict):
        return dict()

    def compute_dense_reward(self, obs, action, info):
        return torch.zeros(1, device=self.device)

    def compute_normalized_dense_reward(self, obs, action, info):
        return torch.zeros(1, device=self.device)


def set_pose(actor, p: Sequence[float], q: Sequence[float] = (1, 0, 0, 0)) -> None:
    """Place an actor or articulation root at ``p``/``q`` (world frame)."""
    actor.set_pose(sapien.Pose(np.asarray(p, dtype=np.float64), np.asarray(q, dtype=np.float64)))


def yaw_quat(yaw: float) -> np.ndarray:
    """A (w, x, y, z) quaternion for a rotation of ``yaw`` about the world z axis."""
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])

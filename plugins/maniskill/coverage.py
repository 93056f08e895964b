"""How much of each object and target a policy's point cloud can hold, at the current reset.

The fused point cloud keeps a surface point only when some policy camera sees it and it
lies inside ``workspace_bounds``. An object whose surface falls outside either (a target
disc beyond the front camera's lower image edge, a handle above the crop) is partly
invisible to every point-cloud backbone, whatever it learns.

:func:`object_coverage` measures this per object from the scene's geometry, without
occlusion: it samples points on each object's visual meshes (area-weighted, fixed seed)
and counts the share that lie inside the crop and inside the view frustum of at least one
of the simulator's cameras. The robot, the floor, the table, objects the task hides from
every camera and parked objects are left out: tasks park the variants an episode does not
use far off the workspace (the unused peg of insert_peg_in_hole at y = 0.8 m, unused
targets of reach_and_drag 1 m under the table), so an object whose whole surface lies
more than :data:`PARK_MARGIN` outside the crop does not count. One just outside it
(a target disc past the crop's edge) does, with coverage 0.
``tests/maniskill/test_coverage.py`` holds every suite task to it.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from .observations import camera_images

#: Scene parts that are not objects of the task (ManiSkill's table-top scene builder).
SCENE_PARTS = ("ground", "table-workspace")

#: How far (metres) outside the crop an object's whole surface must lie to count as parked.
PARK_MARGIN = 0.2

#: Surface points sampled per object.
SAMPLES = 2000


def in_frustum(points: np.ndarray, camera: Mapping[str, np.ndarray]) -> np.ndarray:
    """Which world ``points`` (N, 3) project inside ``camera``'s image, in front of it."""
    h, w = camera["depth"].shape
    extrinsic = camera["extrinsic"].astype(np.float64)
    intrinsic = camera["intrinsic"].astype(np.float64)
    cam = points.astype(np.float64) @ extrinsic[:3, :3].T + extrinsic[:3, 3]
    z = cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = intrinsic[0, 0] * cam[:, 0] / z + intrinsic[0, 2]
        v = intrinsic[1, 1] * cam[:, 1] / z + intrinsic[1, 2]
    return (z > 0.01) & (u >= 0) & (u < w) & (v >= 0) & (v < h)


def _shape_meshes(shape: Any) -> list:
    """A SAPIEN render shape as trimesh meshes in its body's frame.

    SAPIEN's capsules and cylinders run along their local x axis, trimesh's along z, so
    those are turned onto x before the shape's local pose applies.
    """
    import sapien
    import trimesh

    render = sapien.render
    along_x = trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0])
    if isinstance(shape, render.RenderShapeBox):
        meshes = [trimesh.creation.box(extents=2 * np.asarray(shape.half_size))]
    elif isinstance(shape, render.RenderShapeSphere):
        meshes = [trimesh.creation.icosphere(radius=shape.radius)]
    elif isinstance(shape, render.RenderShapeCapsule):
        meshes = [trimesh.creation.capsule(height=2 * shape.half_length, radius=shape.radius, transform=along_x)]
    elif isinstance(shape, render.RenderShapeCylinder):
        meshes = [trimesh.creation.cylinder(radius=shape.radius, height=2 * shape.half_length, transform=along_x)]
    elif isinstance(shape, render.RenderShapeTriangleMesh):
        meshes = [trimesh.Trimesh(vertices=part.vertices * np.asarray(shape.scale), faces=part.triangles,
                                  process=False) for part in shape.parts]
    else:  # planes (the floor) have no extent to cover
        meshes = []
    for mesh in meshes:
        mesh.apply_transform(shape.local_pose.to_transformation_matrix())
    return meshes


def surface_points(obj: Any, count: int = SAMPLES, seed: int = 0) -> np.ndarray:
    """(count, 3) world points on the visual surface of a ManiSkill Actor or Link (sub-scene 0)."""
    import sapien
    import trimesh

    part = obj._objs[0]
    entity = part if isinstance(part, sapien.Entity) else part.entity
    body = entity.find_component_by_type(sapien.render.RenderBodyComponent)
    meshes = [m for shape in (body.render_shapes if body is not None else []) for m in _shape_meshes(shape)]
    meshes = [m for m in meshes if m.area > 0]
    if not meshes:
        return np.zeros((0, 3))
    mesh = trimesh.util.concatenate(meshes)
    mesh.apply_transform(entity.pose.to_transformation_matrix())
    points, _ = trimesh.sample.sample_surface(mesh, count, seed=seed)
    return np.asarray(points)


def object_coverage(sim: Any) -> dict[str, float]:
    """Per object name, the share (0..1) of its surface in the crop and in some camera's view, now.

    ``sim`` is a reset :class:`~lexibench_plugins.maniskill.simulator.ManiSkillSimulator`;
    its cameras (at their current poses: the wrist camera where the arm is) decide what is
    in view.
    """
    env = sim.env
    images = camera_images(env.get_obs(), sim.cameras)
    lo, hi = (np.asarray(b, dtype=np.float64) for b in sim.workspace_bounds)
    robot = env.agent.robot
    hidden = {id(o) for o in getattr(env, "_hidden_objects", [])}
    out: dict[str, float] = {}
    for obj in env.segmentation_id_map.values():
        name = getattr(obj, "name", str(obj))
        if name in SCENE_PARTS or id(obj) in hidden or getattr(obj, "articulation", None) is robot:
            continue
        points = surface_points(obj)
        if not len(points):
            continue
        inside = np.all((points >= lo) & (points <= hi), axis=1)
        if np.all(np.any((points < lo - PARK_MARGIN) | (points > hi + PARK_MARGIN), axis=1)):
            continue  # parked off the workspace
        seen = np.zeros(len(points), dtype=bool)
        for cam in images.values():
            seen |= in_frustum(points, cam)
        out[name] = float(np.mean(inside & seen))
    return out

"""Shared parts of the insertion family (pegs, rings, holes, slots, sorters, racks).

Nothing here registers a task: these are parametrised geometry builders (holes and slots
made of boxes around a gap), colour and pose helpers, and factories of the phase
predicates the family's tasks share. Geometry follows :mod:`.scene`'s conventions (box
half sizes, cylinder axis along local x, quaternions wxyz).
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np
import sapien
import sapien.render

from .scene import Shape, box, rgba

# ---------------------------------------------------------------------------------------
# geometry builders
# ---------------------------------------------------------------------------------------


def frame_shapes(inner_hx: float, inner_hy: float, wall: float, half_h: float,
                 center: Sequence[float] = (0.0, 0.0, 0.0), color="gray", **kw) -> list[Shape]:
    """Four boxes forming a rectangular frame (a ring, or a slot's walls) around a gap.

    The gap is ``2 inner_hx`` by ``2 inner_hy``; the walls are ``wall`` thick and ``2 half_h``
    tall, centred at ``center`` (in the actor's frame).
    """
    cx, cy, cz = center
    oy = inner_hy + wall
    return [
        box((wall / 2, oy, half_h), (cx + inner_hx + wall / 2, cy, cz), color, **kw),
        box((wall / 2, oy, half_h), (cx - inner_hx - wall / 2, cy, cz), color, **kw),
        box((inner_hx, wall / 2, half_h), (cx, cy + inner_hy + wall / 2, cz), color, **kw),
        box((inner_hx, wall / 2, half_h), (cx, cy - inner_hy - wall / 2, cz), color, **kw),
    ]


def polygon_ring(n: int, apothem: float, wall: float, half_h: float, center: Sequence[float] = (0.0, 0.0, 0.0),
                 color="gray", phase: float = 0.0, **kw) -> list[Shape]:
    """A regular ``n``-gon ring of boxes in the xy plane (a round-ish hoop or hole rim):
    each side is a box whose inner face is ``apothem`` from the centre, ``wall`` thick,
    long enough to close the corners."""
    cx, cy, cz = center
    half_len = (apothem + wall) * np.tan(np.pi / n)
    shapes = []
    for k in range(n):
        a = phase + 2 * np.pi * k / n
        d = apothem + wall / 2
        q = (np.cos(a / 2), 0.0, 0.0, np.sin(a / 2))
        shapes.append(box((wall / 2, half_len, half_h), (cx + d * np.cos(a), cy + d * np.sin(a), cz), color, q=q,
                          **kw))
    return shapes


def plate_with_holes(outer_hx: float, outer_hy: float, half_t: float, holes: Sequence[Sequence[float]],
                     z: float = 0.0, color="gray", **kw) -> list[Shape]:
    """A flat plate with rectilinear holes, decomposed into boxes.

    ``holes`` are axis-aligned rectangles ``(cx, cy, hx, hy)`` in the plate's frame; a hole
    may be the union of several overlapping rectangles (a cross is two). The plate is cut
    on the grid of every rectangle edge and each grid cell outside every hole becomes a
    box (cells of a row are merged), so the holes are exact.
    """
    xs = {-outer_hx, outer_hx}
    ys = {-outer_hy, outer_hy}
    for cx, cy, hx, hy in holes:
        xs.update((cx - hx, cx + hx))
        ys.update((cy - hy, cy + hy))
    xs = sorted(x for x in xs if -outer_hx <= x <= outer_hx)
    ys = sorted(y for y in ys if -outer_hy <= y <= outer_hy)

    def solid(x: float, y: float) -> bool:
        return not any(abs(x - cx) < hx and abs(y - cy) < hy for cx, cy, hx, hy in holes)

    shapes = []
    for j in range(len(ys) - 1):
        y0, y1 = ys[j], ys[j + 1]
        run_start = None
        for i in range(len(xs)):
            filled = i < len(xs) - 1 and solid((xs[i] + xs[i + 1]) / 2, (y0 + y1) / 2)
            if filled and run_start is None:
                run_start = xs[i]
            elif not filled and run_start is not None:
                x0, x1 = run_start, xs[i]
                shapes.append(box(((x1 - x0) / 2, (y1 - y0) / 2, half_t), ((x0 + x1) / 2, (y0 + y1) / 2, z),
                                  color, **kw))
                run_start = None
    return shapes


def octagon_corners(cx: float, cy: float, half: float, half_t: float, z: float = 0.0, color="gray",
                    **kw) -> list[Shape]:
    """Four diagonal boxes that turn a square hole of half size ``half`` into a regular
    octagon (apothem ``half``): a round-ish hole made of boxes. They overlap the plate
    around the hole, which is harmless (one static or kinematic actor)."""
    r = half
    T = half * np.sqrt(2.0) - r  # from the octagon's diagonal edge to the square's corner
    L = np.sqrt(2.0) * (2 * half - r * np.sqrt(2.0)) + 0.002
    shapes = []
    for k in range(4):
        a = np.pi / 4 + k * np.pi / 2
        d = r + T / 2
        q = (np.cos(a / 2), 0.0, 0.0, np.sin(a / 2))
        shapes.append(box((T / 2, L / 2, half_t), (cx + d * np.cos(a), cy + d * np.sin(a), z), color, q=q, **kw))
    return shapes


def transform_shapes(shapes: Sequence[Shape], pose: sapien.Pose) -> list[Shape]:
    """``shapes`` moved by ``pose`` (e.g. a plate built in the xy plane turned upright to
    make a wall with a port)."""
    out = []
    for s in shapes:
        moved = pose * s.pose
        out.append(Shape(s.kind, s.size, sapien.Pose(moved.p, moved.q), s.color, s.collision, s.visual, s.friction))
    return out


def cross_rects(cx: float, cy: float, arm_half_len: float, arm_half_w: float) -> list[tuple]:
    """The two rectangles of a plus-shaped hole (for :func:`plate_with_holes`)."""
    return [(cx, cy, arm_half_len, arm_half_w), (cx, cy, arm_half_w, arm_half_len)]


def cross_shapes(arm_half_len: float, arm_half_w: float, half_h: float, color="gray", **kw) -> list[Shape]:
    """A plus-shaped solid: two crossed boxes."""
    return [box((arm_half_len, arm_half_w, half_h), (0, 0, 0), color, **kw),
            box((arm_half_w, arm_half_len, half_h), (0, 0, 0), color, **kw)]


# ---------------------------------------------------------------------------------------
# appearance and pose helpers
# ---------------------------------------------------------------------------------------


def set_shape_colors(actor: Any, colors: Sequence[Any], first: int = 0) -> None:
    """Recolour an actor's visual shapes ``first, first+1, ...`` (episode colour variations
    without rebuilding the scene)."""
    for obj in actor._objs:  # noqa: SLF001 - one per sub-scene (one on CPU)
        comp = obj.find_component_by_type(sapien.render.RenderBodyComponent)
        shapes = comp.render_shapes
        for k, c in enumerate(colors):
            for part in _parts(shapes[first + k]):
                part.material.set_base_color(rgba(c))


def set_friction(actor: Any, mu: float) -> None:
    """Give every collision shape of ``actor`` friction ``mu`` (static and dynamic).

    (``Shape.friction`` in :mod:`.scene` calls a scene method ManiSkill's scene lacks, so
    the family sets friction after building.)
    """
    import sapien.physx as physx

    mat = physx.PhysxMaterial(mu, mu, 0.0)
    for obj in actor._objs:  # noqa: SLF001
        comp = obj.find_component_by_type(physx.PhysxRigidBaseComponent)
        for shape in comp.get_collision_shapes():
            shape.set_physical_material(mat)


def set_mass(actor: Any, mass: float) -> None:
    """Set a dynamic actor's mass (kg), scaling its inertia with it (``build_actor``'s
    ``density`` is not applied by ManiSkill's builder, so parts default to 1000 kg/m^3)."""
    import sapien.physx as physx

    for obj in actor._objs:  # noqa: SLF001
        comp = obj.find_component_by_type(physx.PhysxRigidDynamicComponent)
        if comp is None:
            continue
        k = mass / comp.get_mass()
        comp.set_mass(mass)
        comp.set_inertia(np.asarray(comp.get_inertia()) * k)


def _parts(shape: Any) -> list:
    return list(shape.parts) if hasattr(shape, "parts") else [shape]


def np1(t: Any) -> np.ndarray:
    """A (n,) float64 array from a batched tensor (first env) or an array-like."""
    if hasattr(t, "detach"):
        t = t.detach().cpu().numpy()
    a = np.asarray(t, dtype=np.float64)
    return a[0] if a.ndim > 1 else a


def pose1(x: Any) -> sapien.Pose:
    """A ``sapien.Pose`` of an actor / link / batched pose (first env)."""
    pose = getattr(x, "pose", x)
    return pose if isinstance(pose, sapien.Pose) else pose.sp


def yaw_of(q: Sequence[float]) -> float:
    """The yaw (rotation about world z) of a wxyz quaternion's x axis."""
    R = sapien.Pose(q=np.asarray(q, dtype=np.float64)).to_transformation_matrix()[:3, :3]
    return float(np.arctan2(R[1, 0], R[0, 0]))


def wrap(a: float, period: float = 2 * np.pi) -> float:
    """``a`` wrapped into [-period/2, period/2)."""
    return float((a + period / 2) % period - period / 2)


def tilt_of(q: Sequence[float]) -> float:
    """The angle (rad) between a body's z axis and the world's z axis."""
    R = sapien.Pose(q=np.asarray(q, dtype=np.float64)).to_transformation_matrix()[:3, :3]
    return float(np.arccos(np.clip(R[2, 2], -1.0, 1.0)))


def in_frame(frame: sapien.Pose, p: Sequence[float]) -> np.ndarray:
    """World point ``p`` in ``frame``'s coordinates."""
    return np.asarray((frame.inv() * sapien.Pose(np.asarray(p, dtype=np.float64))).p)


# ---------------------------------------------------------------------------------------
# phase predicates
# ---------------------------------------------------------------------------------------

Pred = Callable[[Any], bool]


def tcp_p(env: Any) -> np.ndarray:
    return np1(env.agent.tcp.pose.p)


def grasping(env: Any, actor: Any) -> bool:
    return bool(env.agent.is_grasping(actor)[0])


def approached(actor_fn: Callable[[Any], Any], point_fn: Callable[[Any], np.ndarray], xy_tol: float = 0.03,
               dz: tuple[float, float] = (0.015, 0.12)) -> Pred:
    """approach: the TCP hovers above the grasp point (within ``xy_tol`` horizontally, ``dz``
    above it) and holds nothing."""
    def pred(env):
        d = tcp_p(env) - point_fn(env)
        return (float(np.linalg.norm(d[:2])) < xy_tol and dz[0] <= d[2] <= dz[1]
                and not grasping(env, actor_fn(env)))
    return pred


def held(actor_fn: Callable[[Any], Any]) -> Pred:
    """grasp: the object is held."""
    return lambda env: grasping(env, actor_fn(env))


def lifted(actor_fn: Callable[[Any], Any], z0_fn: Callable[[Any], float], margin: float = 0.03) -> Pred:
    """lift: the object is held and its centre is ``margin`` above its resting height."""
    return lambda env: grasping(env, actor_fn(env)) and float(np1(actor_fn(env).pose.p)[2]) > z0_fn(env) + margin


def carried_to(actor_fn: Callable[[Any], Any], target_fn: Callable[[Any], np.ndarray], xy_tol: float = 0.03,
               min_dz: float = 0.0) -> Pred:
    """transfer: the object is held, within ``xy_tol`` of the target horizontally and at
    least ``min_dz`` above it."""
    def pred(env):
        a = actor_fn(env)
        d = np1(a.pose.p) - target_fn(env)
        return grasping(env, a) and float(np.linalg.norm(d[:2])) < xy_tol and d[2] >= min_dz
    return pred


def aligned(actor_fn: Callable[[Any], Any], target_fn: Callable[[Any], np.ndarray],
            yaw_err_fn: Callable[[Any], float] | None = None, xy_tol: float = 0.006,
            yaw_tol: float = np.radians(6.0), min_dz: float = 0.0) -> Pred:
    """pose-adjust: the held object is centred over the target (``xy_tol``), its yaw error
    below ``yaw_tol`` (when ``yaw_err_fn`` is given) and it is still above the target."""
    def pred(env):
        a = actor_fn(env)
        d = np1(a.pose.p) - target_fn(env)
        ok = grasping(env, a) and float(np.linalg.norm(d[:2])) < xy_tol and d[2] >= min_dz
        if yaw_err_fn is not None:
            ok = ok and abs(yaw_err_fn(env)) < yaw_tol
        return ok
    return pred


def released_and(actor_fn: Callable[[Any], Any], cond: Pred) -> Pred:
    """place / insert: ``cond`` holds and the gripper no longer holds the object."""
    return lambda env: cond(env) and not grasping(env, actor_fn(env))

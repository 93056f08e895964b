"""Shared parts of the "transport" task family (pick, carry, place, stack, hang).

Builders: :func:`cup_shapes` (a hollow cup: a floor and a ring of box walls, optionally
a handle), :func:`block_shapes` (a cube). Every builder puts the actor's origin at the
centre of its bottom face, so an object standing on a support at height ``z`` has
``pose.p[2] == z``; the experts place objects by that origin.

Scene helpers: :func:`sample_positions` (well separated xy positions), :func:`set_color`
(recolour an actor's visuals for an episode's colour variation, without rebuilding the
scene). Phase predicates shared by the family's tasks: :func:`tcp_near`, :func:`held`,
:func:`lifted`, :func:`carried_over`, :func:`resting_at`.
"""

from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np
import sapien

from .scene import Shape, box, cylinder, rgba, UPRIGHT

#: Colours the family's variations draw from (names of ``scene.COLORS``), chosen to be
#: told apart at 128 px; green is left out, since platforms and targets are green.
CUP_COLORS = ("red", "blue", "yellow", "cyan", "magenta", "orange", "purple", "white", "black", "lime",
              "azure", "rose")

#: Friction of graspable objects (ManiSkill's default, 0.3, lets light objects slip).
GRIP_FRICTION = 1.0


def cup_shapes(radius: float = 0.03, height: float = 0.09, wall: float = 0.005, n_walls: int = 12,
               color: str = "red", floor: float = 0.006, handle: bool = False) -> list[Shape]:
    """A hollow cup: a square floor plate and ``n_walls`` box walls on a circle of outer
    radius ``radius`` (wall ``k`` faces the local direction at angle ``2 pi k / n``, so
    wall 0's outer face is normal to +x: a grasp closing along x meets two flat faces).
    The origin is the bottom centre. ``handle`` adds a rectangular loop on the -x side
    (two horizontal bars and a vertical bar, with a gap a 1 cm peg passes through)."""
    shapes: list[Shape] = []
    r_mid = radius - wall / 2
    chord = 2 * radius * np.tan(np.pi / n_walls)  # the walls' outer faces just meet
    for k in range(n_walls):
        a = 2 * np.pi * k / n_walls
        q = (float(np.cos(a / 2)), 0.0, 0.0, float(np.sin(a / 2)))
        shapes.append(box((wall / 2, chord / 2, height / 2), (r_mid * np.cos(a), r_mid * np.sin(a), height / 2),
                          color, q=q))
    inner = (radius - wall) * np.cos(np.pi / n_walls)
    shapes.append(box((inner, inner, floor / 2), (0, 0, floor / 2), color))
    if handle:
        shapes += cup_handle_shapes(radius, height, color)
    return shapes


#: A cup handle's loop (metres): how far it stands out from the wall, its height, bar size.
HANDLE_REACH = 0.035
HANDLE_HEIGHT = 0.05
HANDLE_BAR = 0.006


def cup_handle_shapes(radius: float, height: float, color: str) -> list[Shape]:
    """A rectangular handle loop on the cup's -x side, centred at 55% of its height."""
    zc = 0.55 * height
    t = HANDLE_BAR / 2
    x_out = -(radius + HANDLE_REACH)
    xm = -(radius + HANDLE_REACH / 2)
    return [
        box((HANDLE_REACH / 2, 0.006, t), (xm, 0, zc + HANDLE_HEIGHT / 2 - t), color),
        box((HANDLE_REACH / 2, 0.006, t), (xm, 0, zc - HANDLE_HEIGHT / 2 + t), color),
        box((t, 0.006, HANDLE_HEIGHT / 2), (x_out + t, 0, zc), color),
    ]


def block_shapes(half: float = 0.02, color: str = "red") -> list[Shape]:
    """A cube of half size ``half`` with its origin at the bottom centre."""
    return [box((half, half, half), (0, 0, half), color)]


def disc_shape(radius: float, half_thickness: float = 0.001, color: str = "green", z: float = 0.0) -> Shape:
    """A flat upright disc (a target marker) centred ``z`` above the origin."""
    return cylinder(radius, half_thickness, (0, 0, z), color, q=UPRIGHT)


# ---- scene helpers -------------------------------------------------------------------

#: The Panda's base (xy) and the farthest xy distance from it at which a top-down grasp
#: near the table is reliably reachable (measured: IK fails beyond ~0.8 m at 8 cm height).
ROBOT_BASE_XY = np.array([-0.615, 0.0])
MAX_REACH = 0.76

#: Fresh starts :func:`sample_positions` makes after a placement that left no room.
RESTARTS = 20


def sample_positions(rng: np.random.Generator, n: int, low: Sequence[float], high: Sequence[float],
                     min_dist: float, fixed: Sequence[Sequence[float]] = (), tries: int = 2000,
                     max_reach: float = MAX_REACH) -> np.ndarray:
    """``n`` xy positions uniform in the box [low, high], each at least ``min_dist`` from
    the others and from the ``fixed`` ones and at most ``max_reach`` (xy) from the robot's
    base (rejection sampling; deterministic in ``rng``).

    Points are placed one after another; when the first ones leave no room for the rest
    (``tries`` draws without completing), the placement starts over, up to
    ``RESTARTS`` times, drawing on from the same generator (so every scene that completes on
    the first pass is unchanged)."""
    low, high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)
    pts = [np.asarray(p, dtype=np.float64)[:2] for p in fixed]
    for _ in range(1 + RESTARTS):
        out: list[np.ndarray] = []
        for _ in range(tries):
            if len(out) == n:
                break
            p = rng.uniform(low, high)
            if np.linalg.norm(p - ROBOT_BASE_XY) > max_reach:
                continue
            if all(np.linalg.norm(p - o) >= min_dist for o in pts + out):
                out.append(p)
        if len(out) == n:
            return np.stack(out)
    raise RuntimeError(f"could not place {n} objects {min_dist} m apart in {low}..{high}")


def randint(rng: Any, n: int) -> int:
    """A uniform integer in [0, n) from the episode's generator (a numpy RandomState or
    Generator: ManiSkill hands out RandomState objects)."""
    return int(rng.randint(n)) if hasattr(rng, "randint") else int(rng.integers(n))


def set_friction(actor: Any, friction: float = GRIP_FRICTION) -> Any:
    """Give every collision shape of ``actor`` (an Actor or Link) the friction ``friction``
    (``Shape.friction`` cannot be used: scene.py's builder calls a scene method ManiSkill
    3.0.1 lacks). Returns the actor."""
    import sapien.physx as physx

    mat = physx.PhysxMaterial(friction, friction, 0.0)
    for obj in actor._objs:  # noqa: SLF001
        comp = obj if isinstance(obj, physx.PhysxRigidBaseComponent) else \
            obj.find_component_by_type(physx.PhysxRigidBaseComponent)
        for shape in comp.get_collision_shapes():
            shape.set_physical_material(mat)
    return actor


def set_color(actor: Any, color: str | Sequence[float]) -> None:
    """Recolour every visual shape of ``actor`` (an Actor or Link), for the episode's
    colour variation: the scene is built once, the colour changes at reset."""
    c = rgba(color)
    for obj in actor._objs:  # noqa: SLF001 - one sapien entity per parallel scene (one on CPU)
        comp = obj.entity.find_component_by_type(sapien.render.RenderBodyComponent) \
            if hasattr(obj, "entity") else obj.find_component_by_type(sapien.render.RenderBodyComponent)
        if comp is None:
            continue
        for shape in comp.render_shapes:
            parts = shape.parts if hasattr(shape, "parts") else [shape]
            for part in parts:
                part.material.set_base_color(c)


def p_of(actor: Any) -> np.ndarray:
    """An actor's world position (first env) as a numpy (3,) array."""
    return actor.pose.p[0].detach().cpu().numpy().astype(np.float64)


def tcp_p(env: Any) -> np.ndarray:
    """The TCP's world position."""
    return env.agent.tcp.pose.p[0].detach().cpu().numpy().astype(np.float64)


# ---- phase predicates ----------------------------------------------------------------

def held(env: Any, actor: Any) -> bool:
    """The gripper holds ``actor``."""
    return bool(env.agent.is_grasping(actor)[0])


def tcp_near(env: Any, point_fn: Callable[[Any], np.ndarray], tol: float = 0.03,
             not_touching: Sequence[Any] = ()) -> bool:
    """The TCP is within ``tol`` of ``point_fn(env)`` (the pre-interaction point the
    expert aims at, recomputed from the current state) and holds none of ``not_touching``."""
    if np.linalg.norm(tcp_p(env) - np.asarray(point_fn(env))) > tol:
        return False
    return not any(held(env, a) for a in not_touching)


def lifted(env: Any, actor: Any, support_z: float | Callable[[Any], float], margin: float = 0.03) -> bool:
    """``actor`` is held and its bottom is at least ``margin`` above its support."""
    z = support_z(env) if callable(support_z) else support_z
    return held(env, actor) and p_of(actor)[2] > z + margin


def carried_over(env: Any, actor: Any, target_fn: Callable[[Any], np.ndarray], tol: float = 0.03,
                 min_height: float = 0.005) -> bool:
    """``actor`` is held with its origin within ``tol`` (xy) of the target and at least
    ``min_height`` above it (the pre-placement pose)."""
    t = np.asarray(target_fn(env))
    p = p_of(actor)
    return held(env, actor) and np.linalg.norm(p[:2] - t[:2]) < tol and p[2] > t[2] + min_height


def resting_at(env: Any, actor: Any, target_fn: Callable[[Any], np.ndarray], xy_tol: float = 0.03,
               z_tol: float = 0.01, upright_tol: float = 0.9) -> bool:
    """``actor`` is released, upright (its z axis within acos(upright_tol) of vertical),
    its origin within ``xy_tol`` of the target in xy and ``z_tol`` of it in height."""
    t = np.asarray(target_fn(env))
    p = p_of(actor)
    return (not held(env, actor) and np.linalg.norm(p[:2] - t[:2]) < xy_tol and abs(p[2] - t[2]) < z_tol
            and up_z(actor) > upright_tol)


def up_z(actor: Any) -> float:
    """The world z component of the actor's local z axis (1 = upright)."""
    w, x, y, z = actor.pose.q[0].detach().cpu().numpy().astype(np.float64)
    return float(1 - 2 * (x * x + y * y))

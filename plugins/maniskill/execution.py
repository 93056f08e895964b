"""Keyframe execution with mplib, the way ManiSkill's motion-planning solutions do it.

One keyframe = move the TCP to a target pose, then actuate the gripper. The motion is
planned by the mplib planner of ManiSkill's ``PandaArmMotionPlanningSolver`` (same URDF,
SRDF, base pose and 0.9x joint velocity/acceleration limits): screw motion first,
RRTConnect when the screw motion fails. The planned joint path is sent to the
``pd_joint_pos`` controller one waypoint per control step, as the solver's
``follow_path`` does, but here every step is bounded and the dense robot state is
recorded after each one.

Collisions: when ``ignore_collisions`` is False the scene's collision shapes (every actor
and every link of other articulations, at their current poses) are given to the planner
as exact FCL geometry; objects the gripper touches are left out, since a held object
would otherwise collide with the fingers and make every plan fail. When True the
planner checks only the robot's self-collisions (PerAct's convention).

Reproducibility: mplib draws IK restarts from C's ``rand()`` (pinocchio's random
configurations) and RRTConnect's samples from OMPL's generator, which seeds itself from the
clock. Before each keyframe both are seeded from a hash of the planning query (joint
positions and target pose, :func:`seed_planning`), so one query always gets one plan,
whatever ran before it in the worker. RRTConnect's time limit stays wall-clock (mplib and
OMPL offer no iteration bound): a plan that needs nearly the whole limit can still differ
on a loaded machine.
"""

from __future__ import annotations

import ctypes
import hashlib
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lexibench.interfaces import ExecutionStatus, KeyframeAction

from .state import RobotStateRecorder

#: Tolerances of ExecutionStatus.REACHED.
POSITION_TOLERANCE = 0.01  # metres
ROTATION_TOLERANCE_DEG = 5.0

#: Control steps the solver uses to open or close the gripper.
GRIPPER_STEPS = 6
#: Extra control steps holding the final waypoint while the PD controller settles.
SETTLE_STEPS = 10
#: IK random starts of the second attempt when mplib's default 20 find no solution.
IK_RETRY_STARTS = 100
#: RRTConnect's time limit is wall-clock (mplib/OMPL give no iteration bound and no seed),
#: so a failure under CPU contention is retried once with this many times the limit before
#: the keyframe counts as unreachable.
RRT_RETRY_FACTOR = 4.0

OPEN, CLOSED = 1.0, -1.0  # the Panda pd_joint_pos gripper action (normalised)


def pose_error(p: np.ndarray, q: np.ndarray, target_p: np.ndarray, target_q: np.ndarray) -> tuple[float, float]:
    """Position error (m) and rotation error (degrees) between two poses (wxyz quaternions)."""
    dp = float(np.linalg.norm(np.asarray(p, dtype=np.float64) - np.asarray(target_p, dtype=np.float64)))
    q = np.asarray(q, dtype=np.float64)
    t = np.asarray(target_q, dtype=np.float64)
    dot = abs(float(np.dot(q / np.linalg.norm(q), t / np.linalg.norm(t))))  # q and -q are the same rotation
    return dp, float(np.degrees(2.0 * np.arccos(min(1.0, dot))))


@dataclass
class ExecutionResult:
    """What executing one keyframe did."""

    status: ExecutionStatus
    sim_steps: int
    trajectory: dict[str, np.ndarray] | None
    info: dict[str, Any] = field(default_factory=dict)


class KeyframeExecutor:
    """Plans and executes keyframes on one ManiSkill env (Panda, ``pd_joint_pos``)."""

    def __init__(self, env: Any, max_steps_per_keyframe: int = 300, record_state: bool = True,
                 rrt_planning_time: float = 1.0, record_env_trajectory: bool = False):
        from mani_skill.examples.motionplanning.panda.motionplanner import PandaArmMotionPlanningSolver

        from .env_trajectory import EnvTrajectory

        if env.control_mode != "pd_joint_pos":
            raise ValueError(f"keyframe execution needs control_mode='pd_joint_pos', got {env.control_mode!r}")
        if max_steps_per_keyframe < GRIPPER_STEPS + 1:
            raise ValueError(f"max_steps_per_keyframe must be at least {GRIPPER_STEPS + 1}")
        self.env = env
        self.max_steps = int(max_steps_per_keyframe)
        self.record_state = bool(record_state)
        self.rrt_planning_time = float(rrt_planning_time)
        #: the episode in ManiSkill's trajectory terms (env actions and states), when asked for
        self.env_trajectory = EnvTrajectory(env) if record_env_trajectory else None
        # The solver only builds the planner here (vis/print off); we drive the env ourselves.
        self.solver = PandaArmMotionPlanningSolver(
            env, debug=False, vis=False, base_pose=env.agent.robot.pose,
            visualize_target_grasp_pose=False, print_env_info=False,
        )
        self.planner = self.solver.planner
        self.arm_dof = len(self.planner.move_group_joint_indices)
        self.gripper = OPEN
        self._collision_names: list[str] = []
        self._bind_robot()

    def _bind_robot(self) -> None:
        # An env that reconfigures on reset rebuilds its agent: re-read the robot's objects.
        agent = self.env.agent
        self.robot = agent.robot
        self.recorder = RobotStateRecorder(self.env)
        self._gripper_links = [link for link in agent.robot.get_links()
                               if link.name in ("panda_hand", agent.finger1_link.name, agent.finger2_link.name)]

    # -- episode ------------------------------------------------------------------
    def reset(self) -> None:
        """Call after every env reset: re-reads the robot base pose and the gripper state."""
        from mani_skill.utils.structs.pose import to_sapien_pose

        if self.env.agent.robot is not self.robot:
            self._bind_robot()
        base = to_sapien_pose(self.env.agent.robot.pose)
        self.planner.set_base_pose(np.hstack([base.p, base.q]))
        fingers = self._qpos()[self.arm_dof:]
        # Panda fingers are at 0.04 m when open; anything wider than half-way counts as open.
        self.gripper = OPEN if float(np.mean(fingers)) > 0.02 else CLOSED
        self.recorder.clear()
        if self.env_trajectory is not None:
            self.env_trajectory.start()
        # PhysX reports contacts as of the last physics step, which after a reset belongs to
        # the previous episode: until this episode steps, nothing counts as touching the
        # gripper (every task starts with the gripper open and clear), so an episode's
        # collision world never depends on which episode the worker ran before it.
        self._contacts_current = False

    @property
    def gripper_open(self) -> bool:
        """The gripper command in force."""
        return self.gripper == OPEN

    def _qpos(self) -> np.ndarray:
        return self.env.agent.robot.get_qpos()[0].detach().cpu().numpy().astype(np.float64)

    def tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The TCP position and wxyz quaternion (world frame)."""
        raw = self.env.agent.tcp.pose.raw_pose[0].detach().cpu().numpy().astype(np.float64)
        return raw[:3], raw[3:7]

    # -- collision world ----------------------------------------------------------
    def _touching_gripper(self, obj: Any) -> bool:
        if not getattr(self, "_contacts_current", True):
            return False
        scene = self.env.scene
        for link in self._gripper_links:
            f = scene.get_pairwise_contact_forces(link, obj)
            if float(f.abs().max()) > 1e-6:
                return True
        return False

    def _update_collision_world(self, ignore_collisions: bool) -> dict[str, Any]:
        """Give the planner the scene's collision shapes (or none when ignoring collisions)."""
        for name in self._collision_names:
            self.planner.remove_normal_object(name)
        self._collision_names = []
        if ignore_collisions:
            return {}
        import mplib.pymp.collision_detection.fcl as fcl
        import sapien
        import sapien.physx as physx
        from mani_skill.utils.structs.pose import to_sapien_pose

        bodies = []  # (name, struct, physx component)
        for name, actor in self.env.scene.actors.items():
            comp = actor._objs[0].find_component_by_type(physx.PhysxRigidBaseComponent)
            if comp is not None and comp.get_collision_shapes():
                bodies.append((f"actor:{name}", actor, comp))
        for art_name, art in self.env.scene.articulations.items():
            if art is self.env.agent.robot:
                continue
            for link in art.get_links():
                comp = link._objs[0]
                if comp.get_collision_shapes():
                    bodies.append((f"link:{art_name}:{link.name}", link, comp))
        shapes: dict[str, tuple[Any, Any]] = {}  # key -> (shape, world pose)
        for name, struct, comp in bodies:
            if self._touching_gripper(struct):
                continue
            # The struct's pose (not the component's) is current on the GPU backend too.
            body_pose = to_sapien_pose(struct.pose)
            for k, shape in enumerate(comp.get_collision_shapes()):
                shapes[f"{name}:{k}"] = (shape, body_pose * shape.get_local_pose())
        for key, (shape, pose) in shapes.items():
            self._add_shape(fcl, physx, key, shape, pose)
        # Shapes the robot already touches in its current configuration would make every
        # plan fail. The fixed base link stands on the table top (zero-distance contact):
        # lower such shapes by 2 mm; drop any that still collide (logged in the info).
        root = self.env.agent.robot.get_links()[0].name
        lowered, dropped = [], []
        for attempt in range(2):
            hits: dict[str, set] = {}
            for r in self.planner.check_for_env_collision(qpos=self._qpos()):
                hits.setdefault(r.object_name2, set()).add(r.link_name1)
            for key, links in hits.items():
                if key not in shapes:
                    continue
                self.planner.remove_normal_object(key)
                self._collision_names.remove(key)
                if attempt == 0 and links == {root}:
                    shape, pose = shapes[key]
                    self._add_shape(fcl, physx, key, shape, sapien.Pose([0.0, 0.0, -0.002]) * pose)
                    lowered.append(key)
                else:
                    dropped.append(key)
            if not hits:
                break
        return {"collision_shapes": len(self._collision_names), "lowered_shapes": lowered,
                "dropped_shapes": dropped}

    def _add_shape(self, fcl: Any, physx: Any, key: str, shape: Any, pose: Any) -> None:
        obj = _fcl_object(fcl, physx, shape, pose)
        if obj is not None:
            self.planner.set_normal_object(key, obj)
            self._collision_names.append(key)

    # -- planning -----------------------------------------------------------------
    def plan(self, action: KeyframeAction) -> tuple[dict | None, str, dict[str, Any]]:
        """Plan to ``action``'s pose: (plan or None, planner used, diagnostics)."""
        diag: dict[str, Any] = self._update_collision_world(action.ignore_collisions)
        target = np.concatenate([action.position, action.quaternion])
        qpos = self._qpos()
        dt = self.env.control_timestep
        goal_base = self.planner.transform_goal_to_wrt_base(target)
        seed_planning(query_seed(qpos, target))
        # IK first: it rejects unreachable (or, with collisions on, colliding) targets in
        # tens of milliseconds, whereas mplib's screw planner "succeeds" on them with a
        # path of tens of thousands of waypoints that never reaches the pose.
        ik_status, ik_solutions = self.planner.IK(goal_base, qpos.copy())
        if ik_status != "Success":
            # mplib's IK starts from random joint configurations (20 by default): a reachable
            # pose is sometimes missed, so a failure is confirmed with more starts first
            ik_status, ik_solutions = self.planner.IK(goal_base, qpos.copy(), n_init_qpos=IK_RETRY_STARTS)
            diag["ik_retry"] = True
        diag["ik"] = ik_status
        if ik_status != "Success":
            return None, "", diag
        result = _planned(self.planner.plan_screw, target, qpos.copy(), time_step=dt)
        if result["status"] == "Success" and self._plan_reaches(result, qpos, goal_base):
            return result, "screw", diag
        diag["screw"] = result["status"] if result["status"] != "Success" else "did not reach the pose"
        # RRTConnect from the IK solutions already found (plan_qpos_to_pose would redo IK twice).
        for attempt, factor in enumerate((1.0, RRT_RETRY_FACTOR)):
            if attempt:
                diag["rrt_retry"] = True
            result = _planned(self.planner.plan_qpos_to_qpos, ik_solutions, qpos.copy(), time_step=dt,
                              planning_time=factor * self.rrt_planning_time)
            if result["status"] == "Success":
                return result, "rrt_connect", diag
            diag["rrt_connect"] = result["status"]
        return None, "", diag

    def _plan_reaches(self, result: dict, qpos: np.ndarray, goal_base: np.ndarray) -> bool:
        full = qpos.copy()
        if len(result["position"]):  # an empty screw path: the arm is at the target already
            full[self.planner.move_group_joint_indices] = result["position"][-1]
        model = self.planner.pinocchio_model
        model.compute_forward_kinematics(full)
        end = model.get_link_pose(self.planner.move_group_link_id)
        dp, dr = pose_error(end[:3], end[3:], goal_base[:3], goal_base[3:])
        return _within(dp, dr)

    # -- execution ----------------------------------------------------------------
    def _step(self, arm_qpos: np.ndarray) -> None:
        action = np.hstack([arm_qpos, self.gripper])
        returned = self.env.step(action)
        if self.env_trajectory is not None:
            self.env_trajectory.record(action, returned)
        self._contacts_current = True
        if self.record_state:
            self.recorder.record(gripper_closed=self.gripper == CLOSED)

    def execute(self, action: KeyframeAction) -> ExecutionResult:
        """Move to the keyframe pose, then set the gripper; bounded by ``max_steps``.

        No camera is rendered while the physics steps (the env's observation mode is
        ``"none"`` meanwhile): rendering is the main cost, and observations are needed
        only at keyframes.
        """
        env = self.env
        saved, env._obs_mode = env._obs_mode, "none"
        try:
            return self._execute(action)
        finally:
            env._obs_mode = saved

    def _execute(self, action: KeyframeAction) -> ExecutionResult:
        self.recorder.clear()
        t0 = time.perf_counter()
        plan, planner_name, diag = self.plan(action)
        t_plan = time.perf_counter() - t0
        info: dict[str, Any] = {"planner": planner_name or None, "plan_time_s": t_plan, **diag}
        if plan is None:
            p, q = self.tcp_pose()
            info["position_error_m"], info["rotation_error_deg"] = pose_error(p, q, action.position, action.quaternion)
            info["exec_time_s"] = 0.0
            return ExecutionResult(ExecutionStatus.UNREACHABLE, 0,
                                   self.recorder.trajectory() if self.record_state else None, info)

        t1 = time.perf_counter()
        want = OPEN if action.gripper_open else CLOSED
        gripper_steps = GRIPPER_STEPS if want != self.gripper else 0
        budget = self.max_steps - gripper_steps
        path = plan["position"]
        if len(path) == 0:  # already at the target: hold the current arm configuration
            path = self._qpos()[None, :7]  # the Panda arm joints (the fingers follow the gripper command)
        path_fits = len(path) <= budget
        steps = 0
        for waypoint in path[:budget]:
            self._step(waypoint)
            steps += 1
        final = path[-1] if path_fits else path[steps - 1]
        p, q = self.tcp_pose()
        dp, dr = pose_error(p, q, action.position, action.quaternion)
        settle = 0
        # Hold the last waypoint while the PD controller closes the remaining error.
        while path_fits and not _within(dp, dr) and settle < SETTLE_STEPS and steps < budget:
            self._step(final)
            steps += 1
            settle += 1
            p, q = self.tcp_pose()
            dp, dr = pose_error(p, q, action.position, action.quaternion)
        reached = path_fits and _within(dp, dr)
        status = ExecutionStatus.REACHED if reached else ExecutionStatus.TIMED_OUT
        if gripper_steps:
            self.gripper = want
            for _ in range(gripper_steps):
                self._step(final)
                steps += 1
        info.update(position_error_m=dp, rotation_error_deg=dr, waypoints=int(len(path)),
                    settle_steps=settle, exec_time_s=time.perf_counter() - t1)
        return ExecutionResult(status, steps, self.recorder.trajectory() if self.record_state else None, info)


def query_seed(qpos: np.ndarray, target: np.ndarray) -> int:
    """A positive 31-bit seed that is a function of the planning query alone."""
    data = np.ascontiguousarray(qpos, dtype=np.float64).tobytes() + np.ascontiguousarray(target, dtype=np.float64).tobytes()
    return int.from_bytes(hashlib.blake2b(data, digest_size=4).digest(), "little") % (2**31 - 1) + 1


_SEEDERS: list[tuple[Any, Any]] | None = None


def _seeders() -> list[tuple[Any, Any]]:
    """(function, argument type): the C library's ``srand`` and the ``ompl::RNG::setSeed`` of
    the libompl that mplib loaded."""
    global _SEEDERS
    if _SEEDERS is None:
        seeders: list[tuple[Any, Any]] = [(ctypes.CDLL(None).srand, ctypes.c_uint)]
        try:
            import mplib

            libs = sorted((Path(mplib.__file__).parent.parent / "mplib.libs").glob("libompl*.so*"))
            if libs:  # re-seeds the generator that seeds every new sampler (mplib builds the
                # planner's samplers per query)
                seeders.append((getattr(ctypes.CDLL(str(libs[0])), "_ZN4ompl3RNG7setSeedEm"), ctypes.c_ulong))
        except (ImportError, OSError, AttributeError):
            pass  # another mplib build: the IK restarts are still seeded
        _SEEDERS = seeders
    return _SEEDERS


def seed_planning(seed: int) -> None:
    """Seed mplib's C++ random draws (IK restarts, RRTConnect samples) with ``seed`` (> 0)."""
    for fn, ctype in _seeders():
        fn(ctype(seed))


def _planned(plan_fn: Any, *args: Any, **kwargs: Any) -> dict:
    """A planner call's result; mplib's own failures inside it (e.g. TOPP's "Fail to
    parameterize path" on a degenerate screw path) become a failed plan, not a crash."""
    try:
        return plan_fn(*args, **kwargs)
    except RuntimeError as exc:
        return {"status": f"{type(exc).__name__}: {exc}".splitlines()[0][:120]}


def _within(dp: float, dr: float) -> bool:
    return dp <= POSITION_TOLERANCE and dr <= ROTATION_TOLERANCE_DEG


def _fcl_object(fcl: Any, physx: Any, shape: Any, pose: Any) -> Any:
    """An FCL collision object for one PhysX collision shape at world ``pose`` (or None)."""
    p, q = np.asarray(pose.p, dtype=np.float64), np.asarray(pose.q, dtype=np.float64)
    if isinstance(shape, physx.PhysxCollisionShapeBox):
        geom = fcl.Box(2.0 * np.asarray(shape.half_size, dtype=np.float64))
    elif isinstance(shape, physx.PhysxCollisionShapeSphere):
        geom = fcl.Sphere(float(shape.radius))
    elif isinstance(shape, (physx.PhysxCollisionShapeCapsule, physx.PhysxCollisionShapeCylinder)):
        # PhysX capsules and SAPIEN cylinders lie along local x; FCL's along z.
        cls = fcl.Capsule if isinstance(shape, physx.PhysxCollisionShapeCapsule) else fcl.Cylinder
        geom = cls(float(shape.radius), 2.0 * float(shape.half_length))
        import sapien

        pose = pose * sapien.Pose(q=[np.sqrt(0.5), 0.0, np.sqrt(0.5), 0.0])
        p, q = np.asarray(pose.p, dtype=np.float64), np.asarray(pose.q, dtype=np.float64)
    elif isinstance(shape, physx.PhysxCollisionShapePlane):
        # FCL planes crash mplib's collision checks (segfault); use a 2 cm slab under the
        # plane instead (a plane's normal is its local +x axis).
        import sapien

        geom = fcl.Box(np.array([0.02, 50.0, 50.0]))
        pose = pose * sapien.Pose([-0.01, 0.0, 0.0])
        p, q = np.asarray(pose.p, dtype=np.float64), np.asarray(pose.q, dtype=np.float64)
    elif isinstance(shape, (physx.PhysxCollisionShapeConvexMesh, physx.PhysxCollisionShapeTriangleMesh)):
        vertices = np.asarray(shape.vertices, dtype=np.float64) * np.asarray(shape.scale, dtype=np.float64)
        faces = np.asarray(shape.get_triangles(), dtype=np.int32).reshape(-1, 3)
        if isinstance(shape, physx.PhysxCollisionShapeConvexMesh):
            geom = fcl.Convex(vertices, faces, False)
        else:
            geom = fcl.BVHModel()
            geom.beginModel(len(faces), len(vertices))
            geom.addSubModel(list(vertices), list(faces))
            geom.endModel()
    else:
        return None
    return fcl.CollisionObject(geom, p, q)

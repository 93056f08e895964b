"""Batched keyframe execution: N sub-scenes of one GPU-simulated ManiSkill env in lockstep.

ManiSkill's GPU backend (``sim_backend="physx_cuda"``, ``num_envs=N``) steps N copies of a
task's scene together: every pose is an (N, 7) tensor, ``env.step`` takes (N, dof) actions
and each camera renders N images at once. A keyframe episode does not fit that directly:
each sub-scene plans its own motion (mplib, on the CPU, from its own joint positions and
its own object poses) and its path has its own length. This module bridges the two:

1. plan every sub-scene's keyframe, one after the other, with the serial executor's own
   planning code (:meth:`.execution.KeyframeExecutor.plan`) pointed at that sub-scene;
2. turn each plan into a *program*: the waypoints, the settle steps, the gripper steps of
   :meth:`.execution.KeyframeExecutor._execute`, one control command per physics step;
3. step all sub-scenes together, one command each, until every program has ended;
   sub-scenes whose program has ended (or that had nothing to do: a finished episode, an
   unreachable pose) hold their last command, their last waypoint and gripper command.

Each sub-scene gets its own status, step count, pose errors and dense robot state (rows
recorded only on its own steps), so a record reads like a serial one.

What is and is not the serial path (measured nowhere yet: this machine has no GPU):

- reset: sub-scene i is reset on its own (``env.reset(seed=[s_i], options={"env_idx":
  [i]})``), so it draws from the same RNG streams, seeded the same way, as a one-env GPU
  reset with ``s_i`` (ManiSkill seeds the episode RNG and ``torch`` from the first seed of
  the list; a single batched reset would give sub-scene i the i-th row of ``s_0``'s draws).
  The GPU and CPU backends do not give the same scene for a seed (``torch.rand`` on CUDA
  is another generator), so "the same" means the same on the GPU backend.
- stepping: a sub-scene that finishes before the others keeps being simulated while it
  holds its last command (GPU PhysX cannot pause one sub-scene). Its own recorded steps are
  those of the serial path, but its state at the next keyframe has had those extra holding
  steps; with a robot at rest and objects settled this changes little, but records after
  the first keyframe are not bit-for-bit the serial ones.

The lockstep core (:func:`keyframe_program`, :func:`run_lockstep`) is pure Python and is
unit-tested with fake scenes on CPU.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable, Generator, Sequence

import numpy as np

from lexibench.interfaces import EpisodeContext, ExecutionStatus, KeyframeAction, Observation, Policy

from .execution import (CLOSED, GRIPPER_STEPS, OPEN, SETTLE_STEPS, ExecutionResult, KeyframeExecutor, _within,
                        pose_error)
from .observations import as_numpy
from .state import ARM_DOF, STATE_FIELDS, empty_trajectory, split_state

#: One control command: the arm's joint targets (7,) and the gripper action (OPEN/CLOSED).
Command = tuple[np.ndarray, float]


# ---------------------------------------------------------------------------------------------
# the lockstep core (pure Python)


@dataclass
class ProgramOutcome:
    """How one sub-scene's keyframe program ended."""

    status: ExecutionStatus
    steps: int
    position_error_m: float
    rotation_error_deg: float
    settle_steps: int
    waypoints: int
    final: np.ndarray  # the arm command the scene holds afterwards
    gripper: float  # the gripper command in force afterwards


def keyframe_program(path: np.ndarray, gripper: float, want: float, max_steps: int,
                     error: Callable[[], tuple[float, float]]) -> Generator[Command, None, ProgramOutcome]:
    """The serial executor's step sequence for one keyframe, one command per ``yield``.

    ``path`` is the planned (T, 7) joint path (T >= 1), ``gripper`` the gripper command in
    force and ``want`` the keyframe's. ``error()`` gives the TCP's (position, rotation)
    error to the keyframe pose *now*; it is called only after the driver has executed the
    commands yielded so far. Mirrors :meth:`.execution.KeyframeExecutor._execute`: the
    path within the step budget, then up to :data:`SETTLE_STEPS` steps holding the last
    waypoint until the pose is within tolerance, then :data:`GRIPPER_STEPS` steps
    actuating the gripper when its command changes.
    """
    path = np.asarray(path, dtype=np.float64)
    if len(path) == 0:
        raise ValueError("a keyframe program needs at least one waypoint")
    gripper_steps = GRIPPER_STEPS if want != gripper else 0
    budget = max_steps - gripper_steps
    path_fits = len(path) <= budget
    steps = 0
    for waypoint in path[:budget]:
        yield waypoint, gripper
        steps += 1
    final = path[-1] if path_fits else path[steps - 1]
    dp, dr = error()
    settle = 0
    while path_fits and not _within(dp, dr) and settle < SETTLE_STEPS and steps < budget:
        yield final, gripper
        steps += 1
        settle += 1
        dp, dr = error()
    reached = path_fits and _within(dp, dr)
    if gripper_steps:
        gripper = want
        for _ in range(gripper_steps):
            yield final, gripper
            steps += 1
    status = ExecutionStatus.REACHED if reached else ExecutionStatus.TIMED_OUT
    return ProgramOutcome(status, steps, dp, dr, settle, int(len(path)), final, gripper)


def run_lockstep(programs: Sequence[Generator[Command, None, ProgramOutcome] | None], hold: list[Command],
                 step: Callable[[list[Command], list[bool]], None]) -> list[ProgramOutcome | None]:
    """Drive every scene's program together, one physics step for all scenes at a time.

    ``programs[i]`` is scene i's program (None: the scene has nothing to do and holds).
    ``hold[i]`` is the command scene i holds while it has no program or after its program
    ended; it is updated in place with each scene's last command. ``step(commands,
    active)`` executes one physics step of every scene with ``commands[i]``; ``active[i]``
    says whether that step belongs to scene i's program (only those steps are scene i's
    to count and record). Returns each scene's outcome (None where there was no program).
    """
    n = len(programs)
    if len(hold) != n:
        raise ValueError(f"{n} programs but {len(hold)} hold commands")
    outcomes: list[ProgramOutcome | None] = [None] * n
    active = [False] * n
    for i, prog in enumerate(programs):
        if prog is None:
            continue
        try:
            hold[i] = next(prog)
            active[i] = True
        except StopIteration as stop:  # a program that issues no command (not produced by keyframe_program)
            outcomes[i] = stop.value
    while any(active):
        step(list(hold), list(active))
        for i in range(n):
            if not active[i]:
                continue
            try:
                hold[i] = programs[i].send(None)
            except StopIteration as stop:
                outcomes[i] = stop.value
                active[i] = False
    for i, out in enumerate(outcomes):
        if out is not None:
            hold[i] = (out.final, out.gripper)
    return outcomes


# ---------------------------------------------------------------------------------------------
# one sub-scene, seen as the serial executor sees a one-env scene


def _slot(struct: Any, scene: int) -> int | None:
    """The index into ``struct._objs`` of sub-scene ``scene`` (None: not in that sub-scene)."""
    idxs = np.asarray(as_numpy(struct._scene_idxs)).reshape(-1)
    hits = np.nonzero(idxs == scene)[0]
    return int(hits[0]) if len(hits) else None


class _StructAt:
    """One sub-scene's slice of a batched ManiSkill Actor or Link: one ``_objs`` entry, a
    (1, 7) pose; everything else is the batched struct's."""

    def __init__(self, struct: Any, k: int):
        self._struct, self._k = struct, k

    @property
    def _objs(self) -> list:
        return [self._struct._objs[self._k]]

    @property
    def pose(self) -> Any:
        from mani_skill.utils.structs.pose import Pose

        raw = self._struct.pose.raw_pose
        row = raw[self._k if raw.shape[0] > 1 else 0]  # static actors may keep one shared pose
        return Pose.create(row[None])

    def __getattr__(self, name: str) -> Any:
        return getattr(self._struct, name)


class _ArticulationAt:
    def __init__(self, art: Any, k: int):
        self._art, self._k = art, k

    def get_links(self) -> list:
        return [_StructAt(link, self._k) for link in self._art.get_links()]

    def __getattr__(self, name: str) -> Any:
        return getattr(self._art, name)


class _SceneAt:
    """The actors and articulations of sub-scene ``index`` (the robot itself stays batched)."""

    def __init__(self, scene: Any, robot: Any, index: int):
        self._scene = scene
        self.actors: dict[str, Any] = {}
        for name, actor in scene.actors.items():
            k = _slot(actor, index)
            if k is not None:
                self.actors[name] = _StructAt(actor, k)
        self.articulations: dict[str, Any] = {}
        for name, art in scene.articulations.items():
            if art is robot:
                self.articulations[name] = art  # KeyframeExecutor skips the robot by identity
                continue
            k = _slot(art, index)
            if k is not None:
                self.articulations[name] = _ArticulationAt(art, k)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._scene, name)


class _EnvAt:
    def __init__(self, env: Any, index: int):
        self._env = env
        self.scene = _SceneAt(env.scene, env.agent.robot, index)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._env, name)


class ScenePlanner(KeyframeExecutor):
    """The serial executor's planning (:meth:`KeyframeExecutor.plan`: IK, screw, RRTConnect,
    the collision world from the scene's shapes) for one sub-scene at a time.

    One mplib planner serves every sub-scene (planning is sequential anyway): :meth:`select`
    points it at sub-scene i (its robot base pose, joint positions, object poses and gripper
    contacts). Only planning is used; stepping is :class:`BatchedKeyframeExecutor`'s.
    """

    def __init__(self, env: Any, rrt_planning_time: float = 1.0):
        # KeyframeExecutor.__init__ reads the batched robot pose as one sapien.Pose (which
        # fails for N > 1 sub-scenes) and builds a one-scene recorder: set up what plan() needs.
        import sapien
        from mani_skill.examples.motionplanning.panda.motionplanner import PandaArmMotionPlanningSolver

        self.batched_env = env
        raw = as_numpy(env.agent.robot.pose.raw_pose)
        self.solver = PandaArmMotionPlanningSolver(
            env, debug=False, vis=False, base_pose=sapien.Pose(raw[0, :3], raw[0, 3:7]),
            visualize_target_grasp_pose=False, print_env_info=False,
        )
        self.planner = self.solver.planner
        self.arm_dof = len(self.planner.move_group_joint_indices)
        self.rrt_planning_time = float(rrt_planning_time)
        self.record_state = False
        self._collision_names: list[str] = []
        agent = env.agent
        self.robot = agent.robot
        self._gripper_links = [link for link in agent.robot.get_links()
                               if link.name in ("panda_hand", agent.finger1_link.name, agent.finger2_link.name)]
        #: (link, body) -> (N,) bool "in contact", filled once per keyframe for every sub-scene.
        self.contacts: dict[tuple[int, int], np.ndarray] = {}
        self.index = 0
        self.env = _EnvAt(env, 0)

    def select(self, index: int) -> None:
        """Plan for sub-scene ``index`` from now on."""
        self.index = int(index)
        self.env = _EnvAt(self.batched_env, self.index)
        raw = as_numpy(self.batched_env.agent.robot.pose.raw_pose)
        row = raw[self.index if raw.shape[0] > 1 else 0]
        self.planner.set_base_pose(np.asarray(row[:7], dtype=np.float64))

    def _qpos(self) -> np.ndarray:
        return as_numpy(self.robot.get_qpos())[self.index].astype(np.float64)

    def tcp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        raw = as_numpy(self.batched_env.agent.tcp.pose.raw_pose)[self.index].astype(np.float64)
        return raw[:3], raw[3:7]

    def _touching_gripper(self, obj: Any) -> bool:
        if not getattr(self, "_contacts_current", True):  # as KeyframeExecutor: stale until the first step
            return False
        struct = obj._struct if isinstance(obj, _StructAt) else obj
        key_base = id(struct)
        scene = self.batched_env.scene
        for link in self._gripper_links:
            key = (id(link), key_base)
            if key not in self.contacts:
                f = as_numpy(scene.get_pairwise_contact_forces(link, struct)).reshape(-1, 3)
                self.contacts[key] = np.abs(f).max(axis=1) > 1e-6
            hit = self.contacts[key]
            if bool(hit[self.index if len(hit) > 1 else 0]):
                return True
        return False


# ---------------------------------------------------------------------------------------------
# dense state of every sub-scene


class BatchedStateReader:
    """Reads :data:`.state.STATE_FIELDS` of every sub-scene at once: (N, 37) float32 rows.

    Same fields and order as :class:`.state.RobotStateRecorder` (whose GPU reader serves
    sub-scene 0 only), in one device-to-host copy per physics step.
    """

    def __init__(self, env: Any):
        self.env = env
        agent = env.agent
        self.agent = agent
        self.robot = agent.robot
        active = self.robot.get_active_joints()
        if len(active) < ARM_DOF + 2:
            raise ValueError(f"expected a 7-DoF arm with two finger joints, got {len(active)} active joints")
        index = {link.name: i for i, link in enumerate(self.robot.get_links())}
        self._torque_rows = np.array([index[j.child_link.name] for j in active[:ARM_DOF]])
        self._finger_names = [agent.finger1_link.name, agent.finger2_link.name]

    def read_all(self, gripper_closed: Sequence[bool]) -> np.ndarray:
        """(N, 37) rows, scene i's gripper flag from ``gripper_closed[i]``."""
        import torch

        qpos = self.robot.get_qpos()
        n = qpos.shape[0]
        qvel = self.robot.get_qvel()
        raw = self.agent.tcp.pose.raw_pose
        px = self.env.scene.px
        px.gpu_fetch_articulation_link_incoming_joint_forces()
        f = px.cuda_articulation_link_incoming_joint_forces.torch()
        rows = torch.as_tensor(self._torque_rows, device=f.device)
        arts = torch.as_tensor(self.robot._data_index, device=f.device).reshape(-1)
        torques = f[arts[:, None], rows[None, :], 3].to(qpos.device)
        forces = self.robot.get_net_contact_forces(self._finger_names).reshape(n, -1).to(qpos.device)
        closed = torch.tensor([[1.0 if c else 0.0] for c in gripper_closed], device=qpos.device, dtype=qpos.dtype)
        vec = torch.cat([raw, qpos[:, :ARM_DOF], qvel[:, :ARM_DOF], torques.to(qpos.dtype),
                         qpos[:, ARM_DOF:ARM_DOF + 2], forces.to(qpos.dtype), closed], dim=1)
        out = vec.detach().cpu().numpy().astype(np.float32)
        if out.shape[1] != sum(STATE_FIELDS.values()):
            raise RuntimeError(f"batched state has {out.shape[1]} columns, expected {sum(STATE_FIELDS.values())}")
        return out


# ---------------------------------------------------------------------------------------------
# the batched executor


class BatchedKeyframeExecutor:
    """Plans and executes one keyframe per sub-scene of a GPU env, all sub-scenes in lockstep."""

    def __init__(self, env: Any, max_steps_per_keyframe: int = 300, record_state: bool = True,
                 rrt_planning_time: float = 1.0):
        if env.control_mode != "pd_joint_pos":
            raise ValueError(f"keyframe execution needs control_mode='pd_joint_pos', got {env.control_mode!r}")
        if max_steps_per_keyframe < GRIPPER_STEPS + 1:
            raise ValueError(f"max_steps_per_keyframe must be at least {GRIPPER_STEPS + 1}")
        self.env = env
        self.num_envs = int(env.num_envs)
        self.max_steps = int(max_steps_per_keyframe)
        self.record_state = bool(record_state)
        self.planner = ScenePlanner(env, rrt_planning_time)
        self.reader = BatchedStateReader(env) if self.record_state else None
        self.grippers = [OPEN] * self.num_envs
        self.hold: list[Command] = [(np.zeros(ARM_DOF), OPEN)] * self.num_envs
        self._tcp = np.zeros((self.num_envs, 7))

    def reset(self) -> None:
        """Call after resetting the sub-scenes: gripper states and hold commands from the robot."""
        qpos = as_numpy(self.env.agent.robot.get_qpos()).astype(np.float64)
        for i in range(self.num_envs):
            # as KeyframeExecutor.reset: fingers wider than half-way count as open
            self.grippers[i] = OPEN if float(np.mean(qpos[i, ARM_DOF:ARM_DOF + 2])) > 0.02 else CLOSED
            self.hold[i] = (qpos[i, :ARM_DOF].copy(), self.grippers[i])
        self.planner._contacts_current = False  # contacts are the previous episode's until a step

    def gripper_open(self, index: int) -> bool:
        """The gripper command in force in sub-scene ``index``."""
        return self.grippers[index] == OPEN

    def execute(self, actions: Sequence[KeyframeAction | None]) -> list[ExecutionResult | None]:
        """Execute ``actions[i]`` in sub-scene i (None: the scene holds); no camera renders meanwhile."""
        env = self.env
        saved, env._obs_mode = env._obs_mode, "none"
        try:
            return self._execute(actions)
        finally:
            env._obs_mode = saved

    def _execute(self, actions: Sequence[KeyframeAction | None]) -> list[ExecutionResult | None]:
        import torch

        env, n = self.env, self.num_envs
        if len(actions) > n:
            raise ValueError(f"{len(actions)} actions for {n} sub-scenes")
        actions = list(actions) + [None] * (n - len(actions))
        results: list[ExecutionResult | None] = [None] * n
        infos: list[dict[str, Any]] = [{} for _ in range(n)]
        programs: list[Any] = [None] * n
        self.planner.contacts.clear()
        for i, action in enumerate(actions):
            if action is None:
                continue
            self.planner.select(i)
            t0 = time.perf_counter()
            plan, planner_name, diag = self.planner.plan(action)
            infos[i] = {"planner": planner_name or None, "plan_time_s": time.perf_counter() - t0, **diag}
            if plan is None:
                p, q = self.planner.tcp_pose()
                infos[i]["position_error_m"], infos[i]["rotation_error_deg"] = pose_error(
                    p, q, action.position, action.quaternion)
                infos[i]["exec_time_s"] = 0.0
                results[i] = ExecutionResult(ExecutionStatus.UNREACHABLE, 0,
                                             empty_trajectory() if self.record_state else None, infos[i])
                continue
            path = plan["position"]
            if len(path) == 0:  # already at the target: hold the current arm configuration
                path = self.planner._qpos()[None, :ARM_DOF]
            want = OPEN if action.gripper_open else CLOSED
            programs[i] = keyframe_program(path, self.grippers[i], want, self.max_steps,
                                           self._error_fn(i, action))
        rows: list[list[np.ndarray]] = [[] for _ in range(n)]
        device = env.device

        def step(commands: list[Command], active: list[bool]) -> None:
            act = np.stack([np.concatenate([np.asarray(a, dtype=np.float64).reshape(-1)[:ARM_DOF], [g]])
                            for a, g in commands])
            env.step(torch.as_tensor(act, dtype=torch.float32, device=device))
            self.planner._contacts_current = True
            self._tcp = as_numpy(env.agent.tcp.pose.raw_pose).astype(np.float64)
            if self.reader is not None:
                flat = self.reader.read_all([g == CLOSED for _, g in commands])
                for i in range(n):
                    if active[i]:
                        rows[i].append(flat[i])

        t1 = time.perf_counter()
        outcomes = run_lockstep(programs, self.hold, step)
        exec_time = time.perf_counter() - t1  # shared by every scene that moved
        for i, out in enumerate(outcomes):
            if out is None:
                continue
            self.grippers[i] = out.gripper
            infos[i].update(position_error_m=out.position_error_m, rotation_error_deg=out.rotation_error_deg,
                            waypoints=out.waypoints, settle_steps=out.settle_steps, exec_time_s=exec_time)
            traj = None
            if self.record_state:
                traj = split_state(np.stack(rows[i])) if rows[i] else empty_trajectory()
            results[i] = ExecutionResult(out.status, out.steps, traj, infos[i])
        return results

    def _error_fn(self, index: int, action: KeyframeAction) -> Callable[[], tuple[float, float]]:
        def error() -> tuple[float, float]:
            row = self._tcp[index]  # refreshed after every lockstep physics step
            return pose_error(row[:3], row[3:7], action.position, action.quaternion)

        return error


# ---------------------------------------------------------------------------------------------
# resets and observations per sub-scene


def reset_sub_scenes(env: Any, seeds: Sequence[int]) -> None:
    """Reset sub-scene i with ``seeds[i]``, one sub-scene at a time (see the module docstring).

    Sub-scenes past ``len(seeds)`` are left as they are (they hold while the batch runs).
    Nothing is rendered: the caller observes once afterwards.
    """
    import torch

    saved, env._obs_mode = env._obs_mode, "none"
    try:
        for i, seed in enumerate(seeds):
            env.reset(seed=[int(seed)], options={"env_idx": torch.tensor([i], device=env.device)})
    finally:
        env._obs_mode = saved


def slice_obs(raw: Any, index: int) -> Any:
    """ManiSkill's batched observation dict with every tensor cut to sub-scene ``index`` (batch of 1)."""
    if isinstance(raw, dict):
        return {k: slice_obs(v, index) for k, v in raw.items()}
    if hasattr(raw, "shape") and len(getattr(raw, "shape", ())) >= 1:
        return raw[index:index + 1]
    return raw


def proprio_at(env: Any, index: int, gripper_open: bool, keyframe_index: int) -> dict[str, Any]:
    """:func:`.observations.proprio` for sub-scene ``index`` (same keys and dtypes)."""
    qpos = as_numpy(env.agent.robot.get_qpos())[index]
    raw = as_numpy(env.agent.tcp.pose.raw_pose)[index]
    return {
        "gripper_open": bool(gripper_open),
        "finger_positions": qpos[7:9].astype(np.float32),
        "joint_positions": qpos[:7].astype(np.float32),
        "tcp_position": raw[:3].astype(np.float32),
        "tcp_quaternion": raw[3:7].astype(np.float32),
        "keyframe_index": int(keyframe_index),
    }


def success_all(env: Any) -> np.ndarray:
    """The task's success predicate for every sub-scene, (N,) bool."""
    return as_numpy(env.evaluate()["success"]).reshape(-1).astype(bool)


# ---------------------------------------------------------------------------------------------
# a batched policy from per-episode copies of a serial one


class PerEpisodeBatch(Policy):
    """Batches any serial policy by keeping one copy per side-by-side episode.

    Each copy is reset and called exactly as the serial runner would, so its actions are
    the serial ones. It batches the *calls*, not the computation: a learned backbone
    should batch its forward pass itself (:attr:`Policy.supports_batch`). Used by the GPU
    benchmark and tests with the ``random`` backbone.
    """

    supports_batch = True

    def __init__(self, factory: Callable[[], Policy]):
        self.factory = factory
        self.single = factory()
        if self.single.privileged:
            from lexibench.errors import LexibenchError

            raise LexibenchError(f"{type(self.single).__name__} is privileged (it drives one simulator scene "
                                 "itself) and cannot run in batched scenes")
        self.copies: list[Policy] = []

    def reset(self, context: EpisodeContext) -> None:
        self.single.reset(context)

    def act(self, observation: Observation) -> KeyframeAction:
        return self.single.act(observation)

    def reset_batch(self, contexts: Sequence[EpisodeContext]) -> None:
        for p in self.copies[len(contexts):]:
            p.close()
        while len(self.copies) < len(contexts):
            self.copies.append(self.factory())
        del self.copies[len(contexts):]
        for p, c in zip(self.copies, contexts):
            p.reset(c)

    def act_batch(self, observations: Sequence[Observation | None]) -> list[KeyframeAction | None]:
        return [None if o is None else p.act(o) for p, o in zip(self.copies, observations)]

    def describe(self) -> dict[str, Any]:
        return self.single.describe()

    def close(self) -> None:
        for p in [self.single, *self.copies]:
            p.close()

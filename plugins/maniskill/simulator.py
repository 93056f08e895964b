"""The ``maniskill`` simulator: ManiSkill3 scenes, keyframes executed by mplib.

One :class:`ManiSkillSimulator` lives in one worker process and serves many episodes; it
caches one env per task. Observations are rendered only at keyframes: while the planner
steps the physics the env's observation mode is switched to ``"none"`` (rendering every
physics step is the main cost on software Vulkan), then switched back to render once.
"""

from __future__ import annotations

import os
import time
from typing import Any, Mapping, Sequence

import numpy as np

from lexibench.errors import LexibenchError
from lexibench.interfaces import ExecutionStatus, KeyframeAction, Observation, Simulator, StepResult, TaskSpec

from .execution import GRIPPER_STEPS
from .env_trajectory import BUILD_KWARGS
from .observations import DEFAULT_WORKSPACE_BOUNDS, as_numpy, validate_camera_names, validate_camera_poses

# Never let ManiSkill prompt for (or start) an asset download inside a worker.
os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")

OBS_MODE = "rgb+depth+segmentation"

#: The fixed third-person camera of rollout videos (``--record-video``): beside and in front
#: of the table, seeing the robot (base at x = -0.615) and the whole workspace. It is a
#: ManiSkill "human render camera", which ``get_obs`` never renders: it costs nothing
#: unless a recorded episode asks for a frame.
VIDEO_CAMERA = "lexibench_video"
VIDEO_VIEW = {"eye": [0.5, 0.7, 0.55], "target": [-0.2, 0.0, 0.12], "fov": 1.0}


class _CachedEnv:
    """One built env with its executor and the robot's segmentation ids."""

    def __init__(self, env: Any, executor: Any):
        self.env = env
        self.executor = executor
        self.robot_ids: np.ndarray = np.zeros(0, dtype=np.int32)
        self.resets = 0  # episodes this env has been reset for


def _positive_int(name: str, value: Any) -> int:
    """``value`` as an integer >= 1 (a bool or a fraction is refused), else one error line."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or int(value) != value or value < 1:
        raise LexibenchError(f"maniskill simulator: {name} must be a positive integer, not {value!r}")
    return int(value)


def _image_size(value: Any) -> int | tuple[int, int]:
    """The camera resolution: one side or [width, height], each 16..2048 pixels."""
    sides = [value] if not isinstance(value, (list, tuple)) else list(value)
    ok = len(sides) in (1, 2) and all(not isinstance(v, bool) and isinstance(v, (int, float)) and int(v) == v
                                       and 16 <= v <= 2048 for v in sides)
    if not ok or (isinstance(value, (list, tuple)) and len(sides) != 2):
        raise LexibenchError(f"maniskill simulator: image_size must be one size or [width, height], each 16..2048 "
                             f"pixels, not {value!r}")
    return int(value) if not isinstance(value, (list, tuple)) else (int(sides[0]), int(sides[1]))


class ManiSkillSimulator(Simulator):
    """ManiSkill3 backend for keyframe policies (Panda, ``pd_joint_pos``, mplib planner).

    Options (all JSON-serialisable):

    - ``image_size`` (int or [width, height], default 128): camera resolution.
    - ``cameras`` (default ``("front", "wrist")``): any of front, left_shoulder,
      right_shoulder, overhead, wrist.
    - ``camera_poses``: per-camera overrides ``{"front": {"eye": [...], "target": [...],
      "fov": rad}}`` (the wrist camera accepts only ``fov``).
    - ``sim_backend`` (``"auto"``, ``"cpu"`` or ``"gpu"``): auto picks the GPU when
      ``torch.cuda`` is available; rendering then uses the CUDA device too.
    - ``num_envs`` (default 1): sub-scenes of one GPU-simulated env that run side by side
      (:meth:`reset_batch` / :meth:`step_batch`, see :mod:`.batched`). It needs the GPU
      backend: without CUDA, ``sim_backend="gpu"`` or ``num_envs > 1`` is refused with one
      line, except ``num_envs > 1`` with ``sim_backend="auto"``, which falls back to 1 with
      a warning (so one suite file serves GPU and CPU machines). Tasks built on
      :class:`.tasks.scene.LexiTableEnv` (one success predicate, one variation per env) are
      never batched: :meth:`batch_capacity` says 1 for them.
    - ``max_steps_per_keyframe`` (default 300): physics (control) steps one keyframe may use.
    - ``workspace_bounds`` (``[[xmin, ymin, zmin], [xmax, ymax, zmax]]``, metres): the
      point-cloud crop.
    - ``record_state`` (default True): dense robot state per step in ``StepResult.trajectory``.
    - ``point_cloud`` (default True): compute the fused point cloud at each observation.
    - ``rrt_planning_time`` (default 1.0 s): RRTConnect's time limit when the screw motion fails.
    - ``fresh_scene`` (default True): rebuild the task's scene at every reset but an env's
      first (ManiSkill's ``reconfigure``). A plain reset sets poses and velocities, but
      PhysX keeps its contact and solver state, so an episode would depend on the episodes
      its worker ran before it in that env: with it, one (task, env seed, policy) gives one
      episode whatever the worker count or order (about 0.4 s per episode, see
      ``benchmarks/bench_fresh_scene.py``). The GPU batched path never rebuilds.
    - ``video_size`` (default [384, 288], width and height): the video camera's resolution.
    - ``video_every`` (default 8): a recorded episode gets one frame every this many
      physics (control) steps while a keyframe executes (0.4 s of simulated time at
      ManiSkill's 20 Hz control), plus one after every keyframe.
    - ``record_env_trajectory`` (default False): keep the episode as ManiSkill's trajectory
      format holds it (every control step's ``pd_joint_pos`` action, the env state before and
      after each step, success; :meth:`env_trajectory`). Demo collection turns it on, so
      ManiSkill's ``replay_trajectory`` replays the demo files. One env only (``num_envs`` 1).

    Privileged access for scripted experts: :attr:`env` (the unwrapped ManiSkill
    ``BaseEnv``), :attr:`ms_task` (the current ``MSTask``), :attr:`planner` (the mplib
    planner), :attr:`executor`, and :meth:`execute` (same as :meth:`step`).
    """

    name = "maniskill"

    def __init__(self, image_size: int | Sequence[int] = 128, cameras: Sequence[str] = ("front", "wrist"),
                 sim_backend: str = "auto", max_steps_per_keyframe: int = 300,
                 workspace_bounds: Sequence[Sequence[float]] = DEFAULT_WORKSPACE_BOUNDS,
                 record_state: bool = True, point_cloud: bool = True,
                 camera_poses: Mapping[str, Mapping[str, Any]] | None = None,
                 rrt_planning_time: float = 1.0, video_size: Sequence[int] = (384, 288), video_every: int = 8,
                 num_envs: int = 1, fresh_scene: bool = True, record_env_trajectory: bool = False):
        try:
            self.cameras = validate_camera_names(cameras)
        except ValueError as exc:
            raise LexibenchError(f"maniskill simulator: {exc}") from None
        self.image_size = _image_size(image_size)
        if sim_backend not in ("auto", "cpu", "gpu"):
            raise LexibenchError(f"maniskill simulator: sim_backend must be auto, cpu or gpu, not {sim_backend!r}")
        self.sim_backend_option = sim_backend
        self.num_envs = _resolve_num_envs(sim_backend, num_envs)
        self.max_steps_per_keyframe = _positive_int("max_steps_per_keyframe", max_steps_per_keyframe)
        if self.max_steps_per_keyframe <= GRIPPER_STEPS:  # the motion needs a step beside the gripper's
            raise LexibenchError(f"maniskill simulator: max_steps_per_keyframe must be at least {GRIPPER_STEPS + 1} "
                                 f"(the gripper alone takes {GRIPPER_STEPS}), not {max_steps_per_keyframe!r}")
        bounds = np.asarray(workspace_bounds, dtype=np.float32)
        if bounds.shape != (2, 3) or np.any(bounds[0] >= bounds[1]):
            raise LexibenchError("maniskill simulator: workspace_bounds must be [[xmin, ymin, zmin], [xmax, ymax, zmax]]")
        self.workspace_bounds = bounds
        self.record_state = bool(record_state)
        self.record_env_trajectory = bool(record_env_trajectory)
        if self.record_env_trajectory and self.num_envs > 1:
            raise LexibenchError("maniskill simulator: record_env_trajectory records one env; use num_envs=1")
        self.compute_point_cloud = bool(point_cloud)
        try:
            self.camera_poses = validate_camera_poses(camera_poses, self.cameras)
        except ValueError as exc:
            raise LexibenchError(f"maniskill simulator: {exc}") from None
        try:
            self.rrt_planning_time = float(rrt_planning_time)
        except (TypeError, ValueError):
            self.rrt_planning_time = float("nan")
        if not 0.0 < self.rrt_planning_time <= 60.0:
            raise LexibenchError(f"maniskill simulator: rrt_planning_time must be in (0, 60] seconds, "
                                 f"not {rrt_planning_time!r}")
        if not isinstance(fresh_scene, bool):
            raise LexibenchError(f"maniskill simulator: fresh_scene must be true or false, not {fresh_scene!r}")
        self.fresh_scene = fresh_scene
        try:
            self.video_size = tuple(int(v) for v in video_size)
        except (TypeError, ValueError):
            raise LexibenchError(f"maniskill simulator: video_size must be [width, height], not {video_size!r}") from None
        if len(self.video_size) != 2 or min(self.video_size) < 16 or any(v % 2 for v in self.video_size):
            raise LexibenchError(f"maniskill simulator: video_size must be two even sizes >= 16, not {video_size!r}")
        self.video_every = _positive_int("video_every", video_every)
        self._frame_sink: Any = None
        self.frames_rendered = 0  # video frames rendered so far (0 in a run without recording)
        self._envs: dict[str, _CachedEnv] = {}
        self._current: _CachedEnv | None = None
        self._ms_task: Any = None
        self._task: TaskSpec | None = None
        self._instruction = ""
        self._keyframe = 0
        self._checked = False
        self._batch: _CachedEnv | None = None  # the batched env of the current reset_batch
        self._batch_envs: dict[str, _CachedEnv] = {}
        self._batch_state: dict[str, Any] = {}

    # -- backend choice -----------------------------------------------------------
    @property
    def sim_backend(self) -> str:
        """The resolved backend, ``"cpu"`` or ``"gpu"``."""
        if self.sim_backend_option != "auto":
            return self.sim_backend_option
        import torch

        return "gpu" if torch.cuda.is_available() else "cpu"

    # -- Simulator contract -------------------------------------------------------
    def check(self) -> None:
        """Fail with one line if SAPIEN finds no render device (probed in a subprocess)."""
        from .render_check import check_render_device

        check_render_device()
        self._checked = True

    def validate_task(self, task: TaskSpec) -> None:
        """Refuse unknown tasks, tasks marked unavailable and tasks whose assets are missing."""
        self._lookup(task.sim_task)

    def _lookup(self, sim_task: str) -> Any:
        from .tasks import TASKS, get_task

        try:
            ms_task = get_task(sim_task)
        except KeyError:
            known = ", ".join(sorted(TASKS)) or "none"
            raise LexibenchError(f"unknown ManiSkill task {sim_task!r} (known: {known})") from None
        if ms_task.unavailable:
            raise LexibenchError(f"ManiSkill task {sim_task!r} is unavailable here: {ms_task.unavailable}")
        missing = _missing_assets(ms_task.env_id)
        if missing:
            raise LexibenchError(
                f"ManiSkill task {sim_task!r} needs downloaded assets ({', '.join(missing)}); "
                f"downloads are never attempted at run time: run `python -m mani_skill.utils.download_asset "
                f"{ms_task.env_id}` beforehand"
            )
        return ms_task

    def _build(self, ms_task: Any, num_envs: int = 1) -> _CachedEnv:
        import mani_skill.envs  # noqa: F401  (registers the built-in envs)
        from mani_skill.utils.registration import REGISTERED_ENVS

        from .execution import KeyframeExecutor
        from .observations import env_class_with_cameras

        if ms_task.env_id not in REGISTERED_ENVS:
            raise LexibenchError(f"ManiSkill has no env {ms_task.env_id!r} (task {ms_task.sim_task!r})")
        spec = REGISTERED_ENVS[ms_task.env_id]
        cls = _with_video_camera(env_class_with_cameras(spec.cls, self.cameras, self.image_size, self.camera_poses),
                                 self.video_size)
        gpu = self.sim_backend == "gpu"
        kwargs = {
            **spec.default_kwargs,
            **BUILD_KWARGS,
            "obs_mode": OBS_MODE,
            "sim_backend": "physx_cuda" if gpu else "physx_cpu",
            "render_backend": "sapien_cuda" if gpu else "cpu",
            "num_envs": int(num_envs),
            **dict(ms_task.make_kwargs),
        }
        # Built like ManiSkill's registry does (EnvSpec.make: the class with its default
        # kwargs), but from our camera subclass; the asset check is done beforehand so no
        # download prompt can start, and no TimeLimit wrapper is added since planner-driven
        # episodes run past max_episode_steps by design.
        try:
            env = cls(**kwargs)
        except (EOFError, OSError) as exc:  # URLError is an OSError
            raise LexibenchError(
                f"ManiSkill task {ms_task.sim_task!r} could not be built offline "
                f"({type(exc).__name__}: {exc}); it probably needs downloaded assets"
            ) from None
        executor_cls: Any = KeyframeExecutor
        if num_envs > 1:
            from .batched import BatchedKeyframeExecutor as executor_cls
        extra = {"record_env_trajectory": True} if self.record_env_trajectory and num_envs == 1 else {}
        executor = executor_cls(env, max_steps_per_keyframe=self.max_steps_per_keyframe,
                                record_state=self.record_state, rrt_planning_time=self.rrt_planning_time, **extra)
        return _CachedEnv(env, executor)

    def reset(self, task: TaskSpec, env_seed: int, instruction: str) -> Observation:
        """Build (or reuse) the task's env, reset it with ``env_seed`` and observe."""
        if not self._checked:
            self.check()
        ms_task = self._lookup(task.sim_task)
        cached = self._envs.get(task.sim_task)
        if cached is None:
            cached = self._envs[task.sim_task] = self._build(ms_task)
        env = cached.env
        env._obs_mode = "none"  # the reset observation is rendered below, once
        rebuild = self.fresh_scene and cached.resets > 0  # a just-built env is fresh already
        env.reset(seed=int(env_seed), options={"reconfigure": True} if rebuild else None)
        cached.resets += 1
        env._obs_mode = OBS_MODE
        cached.executor.reset()
        if self.compute_point_cloud:
            from .observations import robot_segmentation_ids

            cached.robot_ids = robot_segmentation_ids(env)
        self._current, self._ms_task, self._task = cached, ms_task, task
        if not instruction:  # the suite leaves the wording to the task library
            pool = (ms_task.instruction, *ms_task.variations)
            instruction = pool[int(env_seed) % len(pool)]
        self._instruction = _format_instruction(instruction, env, task.sim_task)
        self._keyframe = 0
        return self.observe(last_status=None)

    def step(self, action: KeyframeAction) -> StepResult:
        """Execute one keyframe, evaluate success, observe."""
        if self._current is None:
            raise LexibenchError("maniskill simulator: step() before reset()")
        env = self._current.env
        if self._frame_sink is None:
            result = self._current.executor.execute(action)  # renders nothing while stepping
        else:
            result = self._execute_sampled(action)
        success = bool(as_numpy(env.evaluate()["success"]).reshape(-1)[0])
        self._keyframe += 1
        t0 = time.perf_counter()
        obs = self.observe(last_status=result.status)
        result.info["observe_time_s"] = time.perf_counter() - t0
        result.info["status"] = result.status.value
        return StepResult(observation=obs, status=result.status, success=success, sim_steps=result.sim_steps,
                          trajectory=result.trajectory, info=result.info)

    def execute(self, action: KeyframeAction) -> StepResult:
        """Same as :meth:`step` (the name scripted experts use)."""
        return self.step(action)

    # -- batched scenes (GPU backend, num_envs > 1; see batched.py) ---------------------
    def batch_capacity(self, task: TaskSpec) -> int:
        """``num_envs`` for a batchable task on the GPU backend, else 1 (the serial path)."""
        if self.num_envs <= 1 or self.sim_backend != "gpu":
            return 1
        try:
            ms_task = self._lookup(task.sim_task)
        except LexibenchError:
            return 1  # reset() reports the problem with the episode
        return self.num_envs if _batchable(ms_task.env_id) else 1

    def reset_batch(self, task: TaskSpec, env_seeds: Sequence[int], instructions: Sequence[str]) -> list[Observation]:
        """Reset sub-scene i with ``env_seeds[i]`` (as a one-env GPU reset with that seed) and observe all."""
        from .batched import reset_sub_scenes

        if self.batch_capacity(task) < len(env_seeds) or not env_seeds:
            raise LexibenchError(f"maniskill simulator: {len(env_seeds)} scenes asked of {task.sim_task!r}, "
                                 f"which runs {self.batch_capacity(task)} side by side here")
        if not self._checked:
            self.check()
        ms_task = self._lookup(task.sim_task)
        cached = self._batch_envs.get(task.sim_task)
        if cached is None:
            cached = self._batch_envs[task.sim_task] = self._build(ms_task, self.num_envs)
        env = cached.env
        reset_sub_scenes(env, env_seeds)
        cached.executor.reset()
        if self.compute_point_cloud:
            from .observations import robot_segmentation_ids

            cached.robot_ids = robot_segmentation_ids(env)
        pool = (ms_task.instruction, *ms_task.variations)
        texts = [_format_instruction(ins or pool[int(seed) % len(pool)], env, task.sim_task)
                 for seed, ins in zip(env_seeds, instructions)]
        self._batch = cached
        self._batch_state = {"task": task, "n": len(env_seeds), "instructions": texts,
                             "keyframes": [0] * len(env_seeds)}
        return self._observe_batch([None] * len(env_seeds))

    def step_batch(self, actions: Sequence[KeyframeAction | None]) -> list[StepResult | None]:
        """Execute ``actions[i]`` in sub-scene i in lockstep; ``None`` scenes hold and get ``None``."""
        from .batched import success_all

        if self._batch is None:
            raise LexibenchError("maniskill simulator: step_batch() before reset_batch()")
        n = self._batch_state["n"]
        if len(actions) != n:
            raise LexibenchError(f"maniskill simulator: {len(actions)} actions for a batch of {n} scenes")
        results = self._batch.executor.execute(list(actions))
        success = success_all(self._batch.env)
        statuses = []
        for i in range(n):
            if actions[i] is not None:
                self._batch_state["keyframes"][i] += 1
            statuses.append(None if results[i] is None else results[i].status)
        t0 = time.perf_counter()
        obs = self._observe_batch(statuses, only=[a is not None for a in actions])
        dt = (time.perf_counter() - t0) / max(1, sum(a is not None for a in actions))
        out: list[StepResult | None] = []
        for i in range(n):
            r = results[i]
            if r is None:
                out.append(None)
                continue
            r.info["observe_time_s"] = dt
            r.info["status"] = r.status.value
            out.append(StepResult(observation=obs[i], status=r.status, success=bool(success[i]),
                                  sim_steps=r.sim_steps, trajectory=r.trajectory, info=r.info))
        return out

    def _observe_batch(self, statuses: Sequence[ExecutionStatus | None],
                       only: Sequence[bool] | None = None) -> list[Observation | None]:
        """Render every camera once for all sub-scenes; one Observation per scene in ``only``."""
        from .batched import proprio_at, slice_obs
        from .observations import camera_images, fused_point_cloud

        cached, state = self._batch, self._batch_state
        env = cached.env
        raw = env.get_obs(unflattened=True)
        out: list[Observation | None] = []
        for i in range(state["n"]):
            if only is not None and not only[i]:
                out.append(None)
                continue
            images = camera_images(slice_obs(raw, i), self.cameras)
            cloud = (fused_point_cloud(images, self.workspace_bounds, cached.robot_ids)
                     if self.compute_point_cloud else None)
            k = state["keyframes"][i]
            out.append(Observation(instruction=state["instructions"][i], keyframe_index=k, cameras=images,
                                   point_cloud=cloud, proprio=proprio_at(env, i, cached.executor.gripper_open(i), k),
                                   last_status=statuses[i]))
        return out

    # -- rollout videos (only recorded episodes call these) ---------------------------
    def render_frame(self) -> np.ndarray:
        """The current scene from the fixed video camera :data:`VIDEO_CAMERA` (HxWx3 uint8).

        Goal markers hidden from the observation cameras are shown, as ManiSkill's own
        render does; they are hidden again afterwards so observations stay unchanged.
        """
        if self._current is None:
            raise LexibenchError("maniskill simulator: render_frame() before reset()")
        env = self._current.env
        try:
            image = env.render_rgb_array(VIDEO_CAMERA)
        finally:
            for obj in env._hidden_objects:
                obj.hide_visual()
        self.frames_rendered += 1
        return np.ascontiguousarray(as_numpy(image)[0, ..., :3], dtype=np.uint8)

    def set_frame_sink(self, sink) -> None:
        """Give ``sink`` a frame every :attr:`video_every` physics steps of each keyframe."""
        self._frame_sink = sink

    def _execute_sampled(self, action: KeyframeAction):
        """Execute like the executor does, rendering a video frame every few physics steps.

        The executor's per-step method is wrapped on this instance for this keyframe only,
        so episodes that are not recorded run the unwrapped code.
        """
        executor = self._current.executor
        inner = executor._step
        count = [0]

        def sampled_step(arm_qpos):
            inner(arm_qpos)
            count[0] += 1
            if count[0] % self.video_every == 0 and self._frame_sink is not None:
                self._frame_sink(self.render_frame())

        executor._step = sampled_step
        try:
            return executor.execute(action)
        finally:
            del executor._step  # back to the class's method

    def observe(self, last_status: ExecutionStatus | None = None) -> Observation:
        """Render the cameras once and build the observation of the current state."""
        from .observations import camera_images, fused_point_cloud, proprio

        cached = self._current
        if cached is None:
            raise LexibenchError("maniskill simulator: observe() before reset()")
        env = cached.env
        raw = env.get_obs(unflattened=True)
        images = camera_images(raw, self.cameras)
        cloud = fused_point_cloud(images, self.workspace_bounds, cached.robot_ids) if self.compute_point_cloud else None
        return Observation(
            instruction=self._instruction,
            keyframe_index=self._keyframe,
            cameras=images,
            point_cloud=cloud,
            proprio=proprio(env, cached.executor.gripper_open, self._keyframe),
            last_status=last_status,
        )

    def close(self) -> None:
        """Close every cached env."""
        for cached in [*self._envs.values(), *self._batch_envs.values()]:
            try:
                cached.env.close()
            except Exception:  # closing is best effort; a dead renderer must not mask results
                pass
        self._envs.clear()
        self._batch_envs.clear()
        self._current = None
        self._batch = None

    # -- privileged access (scripted experts) ---------------------------------------
    @property
    def env(self) -> Any:
        """The current unwrapped ManiSkill ``BaseEnv`` (privileged)."""
        if self._current is None:
            raise LexibenchError("maniskill simulator: no env before reset()")
        return self._current.env

    @property
    def ms_task(self) -> Any:
        """The current task's ``MSTask``."""
        return self._ms_task

    @property
    def executor(self) -> Any:
        """The current env's :class:`~.execution.KeyframeExecutor`."""
        if self._current is None:
            raise LexibenchError("maniskill simulator: no executor before reset()")
        return self._current.executor

    @property
    def planner(self) -> Any:
        """The current env's mplib ``Planner`` (base pose set to the robot's)."""
        return self.executor.planner

    def env_trajectory(self) -> dict[str, Any] | None:
        """The current episode in ManiSkill's trajectory terms (see :mod:`.env_trajectory`),
        with ``record_env_trajectory``; None without it."""
        log = getattr(self.executor, "env_trajectory", None)
        return log.arrays() if log is not None else None

    @property
    def keyframe_index(self) -> int:
        """Keyframes executed since the last reset."""
        return self._keyframe

    def spec(self) -> dict[str, Any]:
        """The observation and action spec of this simulator's options (:mod:`.spec`)."""
        from .spec import simulator_spec

        return simulator_spec(self)

    def describe(self) -> dict[str, Any]:
        """Configuration for the run manifest (``num_envs`` only where batching is on)."""
        batched = {"num_envs": self.num_envs} if self.num_envs > 1 else {}
        return {
            **batched,
            "simulator": self.name,
            "image_size": self.image_size,
            "cameras": list(self.cameras),
            "sim_backend": self.sim_backend,
            "max_steps_per_keyframe": self.max_steps_per_keyframe,
            "workspace_bounds": self.workspace_bounds.tolist(),
            "record_state": self.record_state,
        }


_VIDEO_SUBCLASSES: dict[tuple, type] = {}


def _with_video_camera(env_cls: type, size: Sequence[int]) -> type:
    """A subclass of ``env_cls`` whose only human render camera is the video camera.

    It replaces the env's own render camera (ManiSkill envs define one, 512x512, posed
    per task), so every task's video has the same view and no env gains a camera.
    """
    key = (env_cls, tuple(size))
    if key not in _VIDEO_SUBCLASSES:
        width, height = (int(v) for v in size)

        def _default_human_render_camera_configs(self):
            from mani_skill.sensors.camera import CameraConfig
            from mani_skill.utils import sapien_utils

            pose = sapien_utils.look_at(eye=VIDEO_VIEW["eye"], target=VIDEO_VIEW["target"])
            return [CameraConfig(VIDEO_CAMERA, pose, width, height, float(VIDEO_VIEW["fov"]), 0.01, 10.0)]

        _VIDEO_SUBCLASSES[key] = type(env_cls.__name__, (env_cls,), {
            "_default_human_render_camera_configs": property(_default_human_render_camera_configs),
            "__module__": env_cls.__module__,
        })
    return _VIDEO_SUBCLASSES[key]


def _resolve_num_envs(sim_backend: str, num_envs: Any) -> int:
    """Validate ``num_envs`` and check CUDA for the batched GPU path (see the class docstring)."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or int(num_envs) < 1:
        raise LexibenchError(f"maniskill simulator: num_envs must be an integer >= 1, not {num_envs!r}")
    num_envs = int(num_envs)
    if sim_backend == "cpu" and num_envs > 1:
        raise LexibenchError(f"maniskill simulator: num_envs={num_envs} needs sim_backend=gpu "
                             "(ManiSkill runs one env per process on the CPU backend)")
    if sim_backend != "gpu" and num_envs == 1:
        return 1  # the serial path; CUDA is looked for only when an env is built
    import torch

    if torch.cuda.is_available():
        return num_envs
    if sim_backend == "auto":
        import warnings

        warnings.warn(f"maniskill simulator: num_envs={num_envs} needs CUDA, which is not available here; "
                      "running one env at a time (num_envs=1)", RuntimeWarning, stacklevel=3)
        return 1
    asked = f"sim_backend={sim_backend}" + (f", num_envs={num_envs}" if num_envs > 1 else "")
    raise LexibenchError(f"maniskill simulator: the batched GPU path ({asked}) needs CUDA, which is not "
                         "available here; use sim_backend=cpu (or auto) with num_envs=1")


def _batchable(env_id: str) -> bool:
    """Whether ``env_id``'s sub-scenes each keep their own state, success and instruction.

    :class:`.tasks.scene.LexiTableEnv` tasks place objects with one pose for every
    sub-scene, return one success flag and keep the episode's variation in Python
    attributes; envs with ``instruction_fields`` name one variation per env. ManiSkill's
    own tasks (and thin subclasses of them, like ``LexiPickCube-v1``) are batched.
    """
    import mani_skill.envs  # noqa: F401
    from mani_skill.utils.registration import REGISTERED_ENVS

    from .tasks.scene import LexiTableEnv

    spec = REGISTERED_ENVS.get(env_id)
    if spec is None:
        return False
    return not issubclass(spec.cls, LexiTableEnv) and not hasattr(spec.cls, "instruction_fields")


def _missing_assets(env_id: str) -> list[str]:
    """Asset ids ManiSkill would want to download for ``env_id`` (empty when all are here)."""
    import mani_skill.envs  # noqa: F401
    from mani_skill.utils import assets
    from mani_skill.utils.registration import REGISTERED_ENVS

    spec = REGISTERED_ENVS.get(env_id)
    if spec is None:
        return []
    missing = []
    for asset_id in spec.asset_download_ids or []:
        if asset_id in assets.DATA_GROUPS:
            ids = assets.expand_data_group_into_individual_data_source_ids(asset_id)
        else:
            ids = [asset_id]
        if any(not assets.is_data_source_downloaded(i) for i in ids):
            missing.append(asset_id)
    return missing


def _format_instruction(template: str, env, sim_task: str) -> str:
    """Fill a variation's placeholders (``"open the {drawer} drawer"``) from the scene.

    Tasks with scene variations (which drawer, which colour) define
    ``instruction_fields()`` on their env, so the instruction always names what this
    episode's scene actually asks for.
    """
    fields = getattr(env, "instruction_fields", None)
    values = fields() if callable(fields) else {}
    try:
        return template.format(**values)
    except (KeyError, IndexError, ValueError) as exc:
        raise LexibenchError(f"instruction {template!r} of {sim_task} names a field the scene does not "
                             f"provide ({exc}; fields: {sorted(values)})") from None

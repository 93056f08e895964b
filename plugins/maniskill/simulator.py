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

from .observations import DEFAULT_WORKSPACE_BOUNDS, validate_camera_names

# Never let ManiSkill prompt for (or start) an asset download inside a worker.
os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")

OBS_MODE = "rgb+depth+segmentation"


class _CachedEnv:
    """One built env with its executor and the robot's segmentation ids."""

    def __init__(self, env: Any, executor: Any):
        self.env = env
        self.executor = executor
        self.robot_ids: np.ndarray = np.zeros(0, dtype=np.int32)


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
    - ``max_steps_per_keyframe`` (default 300): physics (control) steps one keyframe may use.
    - ``workspace_bounds`` (``[[xmin, ymin, zmin], [xmax, ymax, zmax]]``, metres): the
      point-cloud crop.
    - ``record_state`` (default True): dense robot state per step in ``StepResult.trajectory``.
    - ``point_cloud`` (default True): compute the fused point cloud at each observation.
    - ``rrt_planning_time`` (default 1.0 s): RRTConnect's time limit when the screw motion fails.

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
                 rrt_planning_time: float = 1.0):
        try:
            self.cameras = validate_camera_names(cameras)
        except ValueError as exc:
            raise LexibenchError(f"maniskill simulator: {exc}") from None
        self.image_size = image_size if isinstance(image_size, int) else tuple(int(v) for v in image_size)
        if sim_backend not in ("auto", "cpu", "gpu"):
            raise LexibenchError(f"maniskill simulator: sim_backend must be auto, cpu or gpu, not {sim_backend!r}")
        self.sim_backend_option = sim_backend
        self.max_steps_per_keyframe = int(max_steps_per_keyframe)
        bounds = np.asarray(workspace_bounds, dtype=np.float32)
        if bounds.shape != (2, 3) or np.any(bounds[0] >= bounds[1]):
            raise LexibenchError("maniskill simulator: workspace_bounds must be [[xmin, ymin, zmin], [xmax, ymax, zmax]]")
        self.workspace_bounds = bounds
        self.record_state = bool(record_state)
        self.compute_point_cloud = bool(point_cloud)
        self.camera_poses = {k: dict(v) for k, v in (camera_poses or {}).items()}
        self.rrt_planning_time = float(rrt_planning_time)
        self._envs: dict[str, _CachedEnv] = {}
        self._current: _CachedEnv | None = None
        self._ms_task: Any = None
        self._task: TaskSpec | None = None
        self._instruction = ""
        self._keyframe = 0
        self._checked = False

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

    def _build(self, ms_task: Any) -> _CachedEnv:
        import mani_skill.envs  # noqa: F401  (registers the built-in envs)
        from mani_skill.utils.registration import REGISTERED_ENVS

        from .execution import KeyframeExecutor
        from .observations import env_class_with_cameras

        if ms_task.env_id not in REGISTERED_ENVS:
            raise LexibenchError(f"ManiSkill has no env {ms_task.env_id!r} (task {ms_task.sim_task!r})")
        spec = REGISTERED_ENVS[ms_task.env_id]
        cls = env_class_with_cameras(spec.cls, self.cameras, self.image_size, self.camera_poses)
        gpu = self.sim_backend == "gpu"
        kwargs = {
            **spec.default_kwargs,
            "obs_mode": OBS_MODE,
            "control_mode": "pd_joint_pos",
            "sim_backend": "physx_cuda" if gpu else "physx_cpu",
            "render_backend": "sapien_cuda" if gpu else "cpu",
            "robot_uids": "panda",
            "num_envs": 1,
            # Keyframe episodes are judged by evaluate(); dense rewards would cost ~0.3 ms a step.
            "reward_mode": "none",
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
        executor = KeyframeExecutor(env, max_steps_per_keyframe=self.max_steps_per_keyframe,
                                    record_state=self.record_state, rrt_planning_time=self.rrt_planning_time)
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
        env.reset(seed=int(env_seed))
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
        result = self._current.executor.execute(action)  # renders nothing while stepping
        success = bool(_np(env.evaluate()["success"]).reshape(-1)[0])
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
        for cached in self._envs.values():
            try:
                cached.env.close()
            except Exception:  # closing is best effort; a dead renderer must not mask results
                pass
        self._envs.clear()
        self._current = None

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

    @property
    def keyframe_index(self) -> int:
        """Keyframes executed since the last reset."""
        return self._keyframe

    def describe(self) -> dict[str, Any]:
        """Configuration for the run manifest."""
        return {
            "simulator": self.name,
            "image_size": self.image_size,
            "cameras": list(self.cameras),
            "sim_backend": self.sim_backend,
            "max_steps_per_keyframe": self.max_steps_per_keyframe,
            "workspace_bounds": self.workspace_bounds.tolist(),
            "record_state": self.record_state,
        }


def _np(x: Any) -> np.ndarray:
    return x.detach().cpu().numpy() if hasattr(x, "detach") else np.asarray(x)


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

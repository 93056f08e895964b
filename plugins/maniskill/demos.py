"""Expert demonstrations: ``lexibench demos collect`` and the files it writes.

Each task's scripted expert runs through the suite's simulator (the same
:class:`~lexibench_plugins.maniskill.simulator.ManiSkillSimulator` keyframe executor a
policy's keyframes go through). Only successful episodes are kept; further env seeds are
tried until ``--per-task`` successes or the attempt cap.

Files, in ManiSkill's trajectory format (one pair per task, named after the suite's task),
so ManiSkill's tools read them (``python -m lexibench_plugins.maniskill.replay`` runs
``mani_skill.trajectory.replay_trajectory`` with lexibench's tasks registered):

``<task>.h5``
    ``traj_0``, ``traj_1``, ... groups, one per kept demo, each holding

    - ManiSkill's fields (:mod:`.env_trajectory`): ``actions`` (T, 8) float32, the
      ``pd_joint_pos`` action of every control step (7 arm joint targets, the gripper
      command); ``terminated`` / ``truncated`` / ``success`` (T,); ``env_states/actors/<name>``
      and ``env_states/articulations/<name>`` (T+1, dim), the env state at reset and after
      each step; ``obs``, empty (the env's ``obs_mode`` is ``none``: a replay with
      ``-o rgbd`` or ``-o pointcloud`` renders per-step observations)
    - ``state/<field>``: the dense robot state after every physics step, concatenated
      over keyframes ((T, dim) float32; fields as in ``state.STATE_FIELDS``)
    - ``keyframe_ends`` (K,): index of each keyframe's last frame in the dense arrays
    - ``phase_starts`` / ``phase_ends`` (K,): the ground-truth phase boundaries (each
      expert keyframe is one atomic-action phase spanning its frames)
    - ``phases`` / ``objects`` / ``statuses`` (K,) strings: atomic-action label, the
      object it acts on, the execution status
    - ``keyframe_actions/{position, quaternion, gripper_open, ignore_collisions}`` (K, ...)
    - ``keyframe_obs/<camera>/{rgb, depth, segmentation, intrinsic, extrinsic}`` (K+1, ...):
      the observation at reset and after each keyframe (what a keyframe policy sees)
    - ``proprio/<field>`` (K+1, ...): the proprioception of those observations
    - attributes: task, sim_task, env_seed, instruction, variation, success

``<task>.json``
    ``env_info`` (``env_id``, the ``env_kwargs`` a replay builds the env with,
    ``max_episode_steps``) and ``episodes``: one entry per kept demo (ManiSkill's
    ``episode_id``, ``episode_seed``, ``reset_kwargs``, ``control_mode``, ``elapsed_steps``;
    the ``traj_<i>`` group, env seed, instruction, variation, success, keyframes), plus the
    attempt and success counts of the collection, its failed attempts (by attempt index) and
    ``collection``: the settings that decide a demo's content besides its seed (suite,
    observations, simulator overrides), which a later collection must share to reuse it.

:func:`collect` runs jobs of :data:`CHUNK` attempts in worker processes, each written as a
part file (``.parts/<task>/<start>-<stop>.h5``, same layout, plus ``start``, ``stop`` and
``indices`` in its sidecar), and assembles a task's file from its parts by HDF5 group copies.

:func:`load_demos` reads them back (files written before the ManiSkill fields, with
``actions/`` and ``obs/`` holding the keyframe data, too).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from .env_trajectory import REPLAY_ENV_KWARGS, episode_entry, read_group, write_group

#: Per-camera arrays kept from each keyframe observation (camera parameters included, so a
#: fused point cloud can be rebuilt with ``observations.fused_point_cloud``).
OBS_KINDS = ("rgb", "depth", "segmentation", "intrinsic", "extrinsic")

#: Collection gives up on a task after this many attempts per requested demo.
DEFAULT_ATTEMPTS_PER_DEMO = 3


@dataclass
class Demo:
    """One demonstration as stored (and as :func:`load_demos` returns it)."""

    task: str
    sim_task: str
    env_seed: int
    instruction: str
    variation: int
    success: bool
    state: dict[str, np.ndarray]
    keyframe_ends: np.ndarray
    phases: list[str]
    objects: list[str]
    statuses: list[str]
    actions: dict[str, np.ndarray]
    observations: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    #: proprioception at reset and after each keyframe ((K+1, ...) per field), as policies see it
    proprio: dict[str, np.ndarray] = field(default_factory=dict)
    #: the episode in ManiSkill's trajectory format (per control step: ``actions``,
    #: ``terminated``, ``truncated``, ``success``; ``env_states``), see :mod:`.env_trajectory`
    env_trajectory: dict[str, Any] | None = None

    @property
    def num_steps(self) -> int:
        """Dense frames (physics steps) in the demo."""
        first = next(iter(self.state.values()), None)
        return 0 if first is None else int(len(first))

    @property
    def phase_starts(self) -> np.ndarray:
        """First frame of each phase (the frame after the previous keyframe ended)."""
        ends = np.asarray(self.keyframe_ends, dtype=np.int64)
        return np.concatenate([[0], ends[:-1] + 1]).astype(np.int64) if len(ends) else ends

    @property
    def phase_ends(self) -> np.ndarray:
        """Last frame of each phase (= the keyframe end indices)."""
        return np.asarray(self.keyframe_ends, dtype=np.int64)


# -- seeds ---------------------------------------------------------------------------
def demo_env_seed(suite: str, task: str, index: int) -> int:
    """The env seed of a task's ``index``-th demo attempt.

    Derived by lexibench's episode protocol under a suite name of its own
    (``<suite>/demos``), so demonstration scenes never coincide with the scenes an
    evaluation of the same suite uses.
    """
    try:
        from lexibench.protocol import derive_env_seed
    except ImportError:  # an older core without the protocol module
        digest = hashlib.sha256(f"demos|{task}|{index}".encode()).digest()
        return int.from_bytes(digest[:4], "big") & 0x7FFFFFFF
    return derive_env_seed(f"{suite}/demos", task, 0, index)


def _variation(env_seed: int, n: int) -> int:
    try:
        from lexibench.protocol import variation_index
    except ImportError:
        return env_seed % max(1, n)
    return variation_index(env_seed, n)


# -- episodes -> demos ---------------------------------------------------------------
def demo_from_episode(ep: Any, task: Any, variation: int) -> Demo:
    """Build a :class:`Demo` from an :class:`~.experts.runner.ExpertEpisode`."""
    from .experts.runner import concat_trajectories

    state, ends = concat_trajectories(ep.results)
    acts = [kf.action for kf in ep.keyframes]
    actions = {
        "position": np.array([a.position for a in acts], dtype=np.float64).reshape(-1, 3),
        "quaternion": np.array([a.quaternion for a in acts], dtype=np.float64).reshape(-1, 4),
        "gripper_open": np.array([a.gripper_open for a in acts], dtype=bool),
        "ignore_collisions": np.array([a.ignore_collisions for a in acts], dtype=bool),
    }
    observations: dict[str, dict[str, np.ndarray]] = {}
    proprio: dict[str, np.ndarray] = {}
    obs_list = [o for o in ep.observations if o is not None]
    if obs_list:
        for cam in obs_list[0].cameras:
            observations[cam] = {}
            for kind in OBS_KINDS:
                if kind in obs_list[0].cameras[cam]:
                    observations[cam][kind] = np.stack([np.asarray(o.cameras[cam][kind]) for o in obs_list])
        for key, value in obs_list[0].proprio.items():
            if isinstance(value, (bool, int, float, np.ndarray, np.generic)):
                proprio[key] = np.stack([np.asarray(o.proprio[key]) for o in obs_list])
    return Demo(
        task=task.name, sim_task=task.sim_task, env_seed=int(ep.env_seed), instruction=ep.instruction,
        variation=int(variation), success=bool(ep.success), state=state, keyframe_ends=ends,
        phases=[kf.phase for kf in ep.keyframes], objects=[kf.object for kf in ep.keyframes],
        statuses=ep.statuses, actions=actions, observations=observations, proprio=proprio,
        env_trajectory=getattr(ep, "env_trajectory", None),
    )


# -- files ---------------------------------------------------------------------------
def write_demos(h5_path: str | Path, demos: Sequence[Demo], env_info: dict[str, Any] | None = None,
                extra: dict[str, Any] | None = None) -> Path:
    """Write ``demos`` to ``h5_path`` and its JSON sidecar (same name, ``.json``)."""
    import h5py

    h5_path = Path(h5_path)
    h5_path.parent.mkdir(parents=True, exist_ok=True)
    str_dt = h5py.string_dtype("utf-8")
    episodes = []
    tmp = h5_path.with_suffix(".h5.partial")
    with h5py.File(tmp, "w") as f:
        for i, d in enumerate(demos):
            g = f.create_group(f"traj_{i}")
            for k, v in (("task", d.task), ("sim_task", d.sim_task), ("env_seed", int(d.env_seed)),
                         ("instruction", d.instruction), ("variation", int(d.variation)),
                         ("success", bool(d.success))):
                g.attrs[k] = v
            sg = g.create_group("state")
            for name, arr in d.state.items():
                sg.create_dataset(name, data=np.asarray(arr, dtype=np.float32), compression="gzip")
            g.create_dataset("keyframe_ends", data=np.asarray(d.keyframe_ends, dtype=np.int64))
            g.create_dataset("phase_starts", data=d.phase_starts)
            g.create_dataset("phase_ends", data=d.phase_ends)
            for name in ("phases", "objects", "statuses"):
                g.create_dataset(name, data=np.array(getattr(d, name), dtype=object), dtype=str_dt)
            ag = g.create_group("keyframe_actions")
            for name, arr in d.actions.items():
                ag.create_dataset(name, data=np.asarray(arr))
            og = g.create_group("keyframe_obs")
            for cam, kinds in d.observations.items():
                cg = og.create_group(cam)
                for kind, arr in kinds.items():
                    cg.create_dataset(kind, data=np.asarray(arr), compression="gzip")
            pg = g.create_group("proprio")
            for name, arr in d.proprio.items():
                pg.create_dataset(name, data=np.asarray(arr))
            if d.env_trajectory is not None:
                if len(d.env_trajectory["actions"]) != d.num_steps:
                    raise ValueError(f"demo {i}: {len(d.env_trajectory['actions'])} env actions for "
                                     f"{d.num_steps} recorded steps")
                write_group(g, d.env_trajectory)
                g.create_group("obs")  # obs_mode "none": ManiSkill's dataset loads an empty dict
            episodes.append({
                "episode_id": i, "traj": f"traj_{i}", "task": d.task, "sim_task": d.sim_task,
                **episode_entry(d.env_seed), "env_seed": int(d.env_seed), "instruction": d.instruction,
                "variation": int(d.variation), "success": bool(d.success), "elapsed_steps": d.num_steps,
                "num_keyframes": int(len(d.keyframe_ends)), "phases": list(d.phases),
            })
    os.replace(tmp, h5_path)  # a crash mid-write never leaves a truncated file under the real name
    sidecar = {"env_info": env_info or {}, "episodes": episodes, **(extra or {})}
    h5_path.with_suffix(".json").write_text(json.dumps(sidecar, indent=2))
    return h5_path


def _str_list(ds: Any) -> list[str]:
    return [x.decode() if isinstance(x, bytes) else str(x) for x in ds[()]]


def load_demos(path: str | Path, env_trajectory: bool = False) -> list[Demo]:
    """Read demos from a task's ``.h5`` (or its ``.json`` sidecar), or every task file in
    a directory (sorted by name). ManiSkill's per-step fields (:attr:`Demo.env_trajectory`)
    are read only with ``env_trajectory``: training, the dataset build and the probe use the
    keyframe data and the dense state alone."""
    import h5py

    path = Path(path)
    if path.is_dir():
        out: list[Demo] = []
        for p in sorted(path.glob("*.h5")):
            out.extend(load_demos(p, env_trajectory))
        return out
    if path.suffix == ".json":
        path = path.with_suffix(".h5")
    demos = []
    with h5py.File(path, "r") as f:
        names = sorted((k for k in f if k.startswith("traj_")), key=lambda k: int(k.split("_")[1]))
        for name in names:
            g = f[name]
            a = g.attrs
            # keyframe data: keyframe_actions/ and keyframe_obs/ (before the ManiSkill fields, a
            # demo file kept them in actions/ and obs/, names ManiSkill uses for its own)
            acts = g["keyframe_actions"] if "keyframe_actions" in g else g["actions"]
            views = g["keyframe_obs"] if "keyframe_obs" in g else g["obs"]
            demos.append(Demo(
                task=str(a["task"]), sim_task=str(a["sim_task"]), env_seed=int(a["env_seed"]),
                instruction=str(a["instruction"]), variation=int(a["variation"]), success=bool(a["success"]),
                state={k: g["state"][k][()] for k in g["state"]},
                keyframe_ends=g["keyframe_ends"][()],
                phases=_str_list(g["phases"]), objects=_str_list(g["objects"]), statuses=_str_list(g["statuses"]),
                actions={k: acts[k][()] for k in acts},
                observations={cam: {kind: views[cam][kind][()] for kind in views[cam]} for cam in views},
                proprio={k: g["proprio"][k][()] for k in g["proprio"]} if "proprio" in g else {},
                env_trajectory=read_group(g) if env_trajectory else None,
            ))
    return demos


def demo_set_digest(paths: str | Path | Sequence[str | Path]) -> str:
    """A digest of a demo set's content: every array (name, dtype, shape, values) and every
    attribute of every ``.h5`` file, in name order, and nothing about the files themselves
    (HDF5 object timestamps, compression, mtimes). Two collections agree bit for bit on
    what training reads exactly when their digests are equal. ``paths``: a directory, a
    file, or a list of files."""
    import h5py

    if isinstance(paths, (str, Path)):
        root = Path(paths)
        files = sorted(root.glob("*.h5")) if root.is_dir() else [root]
    else:
        files = sorted(Path(p) for p in paths)
    h = hashlib.sha256()

    def attrs(obj: Any) -> None:
        for key in sorted(obj.attrs):
            h.update(f"@{key}={obj.attrs[key]!r};".encode())

    for path in files:
        h.update(f"file:{path.name};".encode())
        with h5py.File(path, "r") as f:
            names: list[str] = []
            f.visit(names.append)
            for name in sorted(names):
                obj = f[name]
                h.update(f"{name};".encode())
                attrs(obj)
                if isinstance(obj, h5py.Dataset):
                    value = obj[()]
                    if obj.dtype.kind == "O" or h5py.check_string_dtype(obj.dtype) is not None:
                        items = value.tolist() if hasattr(value, "tolist") else [value]
                        items = items if isinstance(items, list) else [items]
                        h.update(json.dumps([x.decode() if isinstance(x, bytes) else str(x) for x in items]).encode())
                    else:
                        arr = np.ascontiguousarray(value)
                        h.update(f"{arr.dtype.str}{arr.shape};".encode())
                        h.update(arr.tobytes())
    return h.hexdigest()[:16]


# -- collection ----------------------------------------------------------------------
#: Attempts per job a parallel collection hands a worker. Tasks differ ~10x in cost per
#: demo, so whole tasks per worker leave one worker idle at the end; jobs of this many
#: attempts keep both busy, and each job's demos are on disk (``.parts/``) when it returns.
CHUNK = 10

#: Where a collection keeps the finished jobs of tasks it has not assembled yet.
PARTS_DIR = ".parts"


@dataclass
class TaskCollection:
    """What collecting one task produced."""

    task: str
    sim_task: str
    requested: int
    attempts: int = 0
    successes: int = 0
    kept: int = 0
    seconds: float = 0.0
    mean_keyframes: float = 0.0
    mean_steps: float = 0.0
    path: str = ""
    error: str | None = None
    failures: list[dict[str, Any]] = field(default_factory=list)
    #: attempts taken over from an earlier (interrupted or smaller) collection into the same folder
    reused: int = 0

    @property
    def success_rate(self) -> float:
        """Expert success over the attempts made."""
        return self.successes / self.attempts if self.attempts else 0.0


def _attempt(sim: Any, suite_name: str, task: Any, index: int, observations: bool
             ) -> tuple[Demo | None, dict[str, Any] | None]:
    """Run ``task``'s expert on its ``index``-th demo seed: (demo, None) on success, else
    (None, failure record)."""
    from .experts.runner import run_expert_episode

    seed = demo_env_seed(suite_name, task.name, index)
    variation = _variation(seed, 1 + len(task.variations))
    ep = run_expert_episode(sim, task, seed, task.instruction_for(variation), max_keyframes=task.max_keyframes,
                            keep_observations=observations)
    if ep.success:
        return demo_from_episode(ep, task, variation), None
    return None, {"index": index, "env_seed": seed, "statuses": ep.statuses, "error": ep.error,
                  "phases": [kf.phase for kf in ep.keyframes]}


def _env_info(task: Any, max_steps: int) -> dict[str, Any]:
    from .tasks import get_task

    ms = get_task(task.sim_task)
    return {"env_id": ms.env_id, "env_kwargs": {**REPLAY_ENV_KWARGS, **ms.make_kwargs}, "max_episode_steps": max_steps}


def collect_task(sim: Any, suite_name: str, task: Any, per_task: int, out_dir: Path,
                 max_attempts: int | None = None, observations: bool = True) -> TaskCollection:
    """Run ``task``'s expert on fresh seeds until ``per_task`` successes (or the cap) and
    write the kept demos (one process, no reuse: what :func:`collect` does per task)."""
    cap = max_attempts if max_attempts is not None else DEFAULT_ATTEMPTS_PER_DEMO * per_task
    res = TaskCollection(task=task.name, sim_task=task.sim_task, requested=per_task)
    t0 = time.perf_counter()
    demos: list[Demo] = []
    while len(demos) < per_task and res.attempts < cap:
        demo, failure = _attempt(sim, suite_name, task, res.attempts, observations)
        res.attempts += 1
        if demo is not None:
            demos.append(demo)
        else:
            res.failures.append(failure)
    res.successes = res.kept = len(demos)
    res.seconds = time.perf_counter() - t0
    if demos:
        res.mean_keyframes = float(np.mean([len(d.keyframe_ends) for d in demos]))
        res.mean_steps = float(np.mean([d.num_steps for d in demos]))
    path = write_demos(out_dir / f"{task.name}.h5", demos,
                       env_info=_env_info(task, max((d.num_steps for d in demos), default=0)),
                       extra={"suite": suite_name, "task": task.name, "sim_task": task.sim_task,
                              "requested": per_task, "attempts": res.attempts, "successes": res.successes,
                              "expert_success_rate": res.success_rate, "failures": res.failures})
    res.path = str(path)
    return res


# The worker side of a parallel collection: the suite's simulator, built once per process.
_WORKER: dict[str, Any] = {}


def _init_worker(suite_ref: str, observations: bool, sim_options: dict[str, Any]) -> None:
    import atexit

    from lexibench.plugins import get_registry
    from lexibench.suite import resolve_suite

    suite = resolve_suite(suite_ref)
    options = {**suite.simulator_options, **(sim_options or {})}
    if suite.simulator == "maniskill":  # the files hold the episodes in ManiSkill's format too
        options["record_env_trajectory"] = True
    sim = get_registry().build("simulator", suite.simulator, **options)
    _WORKER.update(suite=suite, sim=sim, observations=observations)
    atexit.register(_close_worker)


def _close_worker() -> None:
    sim = _WORKER.pop("sim", None)
    if sim is not None:
        sim.close()


def _run_job(job: tuple[str, int, int, str, dict[str, Any]]) -> dict[str, Any]:
    """Attempts ``start .. stop - 1`` of one task, written as a part file; returns its summary."""
    name, start, stop, part, key = job
    suite = _WORKER["suite"]
    task = suite.task(name)
    t0 = time.perf_counter()
    demos, indices, failures, raised = [], [], [], []
    for index in range(start, stop):
        try:
            demo, failure = _attempt(_WORKER["sim"], suite.name, task, index, _WORKER["observations"])
        except Exception as exc:  # e.g. a scene that cannot be built: this attempt fails, not the task
            error = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
            demo, failure = None, {"index": index, "env_seed": demo_env_seed(suite.name, name, index),
                                   "statuses": [], "error": error, "phases": []}
            raised.append(error)
        if demo is not None:
            demos.append(demo)
            indices.append(index)
        else:
            failures.append(failure)
    if len(raised) == stop - start:  # every attempt raised: the task is broken (e.g. unavailable)
        return {"task": name, "start": start, "stop": stop, "error": raised[0]}
    seconds = time.perf_counter() - t0
    write_demos(part, demos, extra={"collection": key, "task": name, "start": start, "stop": stop,
                                    "indices": indices, "failures": failures, "seconds": seconds})
    return {"task": name, "start": start, "stop": stop, "seconds": seconds}


class _Inline:
    """A one-process stand-in for the worker pool (``--workers 1``)."""

    def submit(self, fn: Any, *args: Any) -> Any:
        from concurrent.futures import Future

        fut: Future = Future()
        fut.set_result(fn(*args))
        return fut


@dataclass
class _Source:
    """Finished attempts of a task in one file: its kept demos' sidecar entries by attempt
    index (each names its ``traj_<i>`` group) and its failure records."""

    path: Path
    demos: dict[int, dict[str, Any]]
    failures: dict[int, dict[str, Any]]


def _read_source(h5: Path, key: dict[str, Any], suite_name: str, task: str) -> _Source | None:
    """A part file, or a finished task file of an earlier collection with the same settings
    (``key``); None when ``h5`` is not one."""
    side = h5.with_suffix(".json")
    try:
        meta = json.loads(side.read_text())
    except (OSError, ValueError):
        return None
    if not h5.is_file() or meta.get("collection") != key or meta.get("task") != task:
        return None
    episodes = meta.get("episodes", [])
    if "indices" in meta:  # a part
        start, stop, indices = int(meta["start"]), int(meta["stop"]), [int(i) for i in meta["indices"]]
    else:  # a finished file: its demos' seeds give their attempt indices
        start, stop = 0, int(meta.get("attempts", 0))
        index_of = {demo_env_seed(suite_name, task, i): i for i in range(stop)}
        indices = [index_of.get(int(e["env_seed"]), -1) for e in episodes]
    if len(indices) != len(episodes) or any(not start <= i < stop for i in indices):
        return None
    try:
        failures = {int(f["index"]): f for f in meta.get("failures", [])}
    except (KeyError, TypeError, ValueError):
        return None
    if sorted([*indices, *failures]) != list(range(start, stop)):
        return None
    return _Source(h5, dict(zip(indices, episodes)), failures)


@dataclass
class _TaskState:
    """The scheduler's view of one task."""

    task: Any
    per_task: int
    cap: int
    sources: list[_Source] = field(default_factory=list)
    next_index: int = 0
    pending: int = 0
    seconds: float = 0.0
    reused: int = 0
    error: str | None = None

    def outcomes(self) -> tuple[list[tuple[int, _Source, dict[str, Any]]], dict[int, dict[str, Any]], int]:
        """(kept demos in attempt order, failures, attempts): the first ``per_task`` successes
        of the finished attempts 0, 1, ... (so a collection in parts, resumed or extended,
        keeps what one uninterrupted run would)."""
        demos: dict[int, tuple[_Source, dict[str, Any]]] = {}
        failures: dict[int, dict[str, Any]] = {}
        for s in self.sources:
            demos.update({i: (s, g) for i, g in s.demos.items()})
            failures.update(s.failures)
        kept, fails, index = [], {}, 0
        while len(kept) < self.per_task and (index in demos or index in failures):
            if index in demos:
                kept.append((index, *demos[index]))
            else:
                fails[index] = failures[index]
            index += 1
        return kept, fails, index

    def next_jobs(self) -> list[tuple[int, int]]:
        """Attempt ranges to run now: as many attempts as successes are missing (capped)."""
        kept, _, attempts = self.outcomes()
        self.next_index = max(self.next_index, attempts)
        want = min(self.per_task - len(kept), self.cap - self.next_index)
        jobs = []
        while want > 0:
            n = min(CHUNK, want)
            jobs.append((self.next_index, self.next_index + n))
            self.next_index += n
            want -= n
        return jobs


def _collection_key(suite_name: str, observations: bool, sim_options: dict[str, Any] | None) -> dict[str, Any]:
    """What decides a demo's content beyond its seed: files whose key differs are never reused."""
    return {"suite": suite_name, "observations": bool(observations), "simulator_options": dict(sim_options or {})}


def _assemble(state: _TaskState, out_dir: Path, suite_name: str, key: dict[str, Any]) -> TaskCollection:
    """Write a task's file from its finished parts (HDF5 group copies: nothing re-encoded)."""
    import h5py

    task = state.task
    kept, failures, attempts = state.outcomes()
    res = TaskCollection(task=task.name, sim_task=task.sim_task, requested=state.per_task, attempts=attempts,
                         successes=len(kept), kept=len(kept), seconds=state.seconds, reused=state.reused,
                         failures=[failures[i] for i in sorted(failures)])
    path = out_dir / f"{task.name}.h5"
    tmp = path.with_suffix(".h5.partial")
    episodes = []
    with h5py.File(tmp, "w") as f, ExitStack() as files:
        opened: dict[Path, Any] = {}
        for j, (_index, source, entry) in enumerate(kept):
            if source.path not in opened:
                opened[source.path] = files.enter_context(h5py.File(source.path, "r"))
            src = opened[source.path]
            src.copy(src[entry["traj"]], f, name=f"traj_{j}")
            episodes.append({**entry, "episode_id": j, "traj": f"traj_{j}"})
    os.replace(tmp, path)
    steps = [int(e["elapsed_steps"]) for e in episodes]
    if episodes:
        res.mean_keyframes = float(np.mean([int(e["num_keyframes"]) for e in episodes]))
        res.mean_steps = float(np.mean(steps))
    side = {"env_info": _env_info(task, max(steps, default=0)), "episodes": episodes, "suite": suite_name,
            "task": task.name, "sim_task": task.sim_task, "requested": state.per_task, "attempts": attempts,
            "successes": res.successes, "expert_success_rate": res.success_rate, "failures": res.failures,
            "collection": key}
    tmp_side = path.with_suffix(".json.partial")
    tmp_side.write_text(json.dumps(side, indent=2))
    os.replace(tmp_side, path.with_suffix(".json"))
    res.path = str(path)
    import shutil

    shutil.rmtree(out_dir / PARTS_DIR / task.name, ignore_errors=True)
    try:
        (out_dir / PARTS_DIR).rmdir()  # the last task assembled
    except OSError:
        pass
    return res


def collect(suite_name: str, per_task: int, out_dir: str | Path, workers: int = 1,
            tasks: Iterable[str] | None = None, max_attempts: int | None = None,
            observations: bool = True, simulator_options: dict[str, Any] | None = None,
            progress: Any = None) -> list[TaskCollection]:
    """Collect ``per_task`` successful demos of every task of a suite (or of ``tasks``).

    Work is split into jobs of :data:`CHUNK` attempts that ``workers`` processes take in
    turn; each finished job is a part file under ``out_dir/.parts/`` and a task's file is
    assembled from its parts once it has enough successes. What an earlier collection into
    ``out_dir`` finished with the same settings (its parts after an interruption, or a
    task file with fewer or more demos) is reused, so an interrupted collection resumes and
    a larger one extends a smaller one, keeping exactly what one uninterrupted run keeps.
    ``simulator_options`` override the suite's (e.g. more cameras for the AtomAction
    dataset). ``progress(text)`` hears about each finished job.
    """
    from concurrent.futures import FIRST_COMPLETED, wait

    from lexibench.suite import resolve_suite

    suite = resolve_suite(suite_name)
    suite_ref = str(suite.path or suite_name)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    key = _collection_key(suite.name, observations, simulator_options)
    cap = max_attempts if max_attempts is not None else DEFAULT_ATTEMPTS_PER_DEMO * per_task
    states: dict[str, _TaskState] = {}
    for t in suite.tasks:
        if tasks is not None and t.name not in set(tasks):
            continue
        state = states[t.name] = _TaskState(task=t, per_task=per_task, cap=cap)
        found = [_read_source(out_dir / f"{t.name}.h5", key, suite.name, t.name)]
        found += [_read_source(p, key, suite.name, t.name) for p in sorted((out_dir / PARTS_DIR / t.name).glob("*.h5"))]
        state.sources = [s for s in found if s is not None]
        state.reused = min(state.outcomes()[2], cap)
    workers = max(1, int(workers))
    results: dict[str, TaskCollection] = {}
    pool: Any = None
    try:
        if workers == 1:
            _init_worker(suite_ref, observations, dict(simulator_options or {}))
            pool = _Inline()
        else:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            # forkserver: SAPIEN/Vulkan state must not be inherited by forked workers
            pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("forkserver"),
                                       initializer=_init_worker,
                                       initargs=(suite_ref, observations, dict(simulator_options or {})))
        running: dict[Any, str] = {}

        def advance(state: _TaskState) -> None:
            """Submit the task's next jobs, or assemble its file when it needs none."""
            if state.error is None:
                for start, stop in state.next_jobs():
                    part = out_dir / PARTS_DIR / state.task.name / f"{start:06d}-{stop:06d}.h5"
                    fut = pool.submit(_run_job, (state.task.name, start, stop, str(part), key))
                    running[fut] = state.task.name
                    state.pending += 1
                if state.pending:
                    return
                results[state.task.name] = _assemble(state, out_dir, suite.name, key)
            else:
                results[state.task.name] = TaskCollection(task=state.task.name, sim_task=state.task.sim_task,
                                                          requested=per_task, error=state.error)

        def finished(fut: Any) -> None:
            state = states[running.pop(fut)]
            state.pending -= 1
            out = fut.result()
            if out.get("error"):
                state.error = state.error or out["error"]
            else:
                part = out_dir / PARTS_DIR / state.task.name / f"{out['start']:06d}-{out['stop']:06d}.h5"
                source = _read_source(part, key, suite.name, state.task.name)
                if source is None:
                    state.error = state.error or f"unreadable part file {part}"
                else:
                    state.sources.append(source)
                    state.seconds += float(out["seconds"])
                if progress is not None:
                    progress(f"{state.task.name}: attempts {out['start']}-{out['stop'] - 1} done "
                             f"({out['seconds']:.0f} s)")
            if state.pending == 0:
                advance(state)

        for state in states.values():
            advance(state)
            for fut in [f for f in running if f.done()]:  # inline jobs finish at submit
                finished(fut)
        while running:
            done, _ = wait(list(running), return_when=FIRST_COMPLETED)
            for fut in done:
                finished(fut)
            for fut in [f for f in running if f.done()]:
                finished(fut)
    finally:
        if isinstance(pool, _Inline):
            _close_worker()
        elif pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
    return [results[n] for n in states if n in results]


def format_table(results: Sequence[TaskCollection]) -> str:
    """The per-task expert success table ``demos collect`` prints."""
    from tabulate import tabulate

    rows = []
    for r in results:
        rows.append([r.task, r.sim_task, f"{r.successes}/{r.attempts}",
                     f"{100 * r.success_rate:.0f}%" if r.attempts else "-", f"{r.kept}/{r.requested}",
                     f"{r.mean_keyframes:.1f}", f"{r.mean_steps:.0f}", f"{r.seconds:.1f}", r.reused, r.error or ""])
    return tabulate(rows, headers=["task", "sim task", "expert success", "rate", "kept", "keyframes",
                                   "steps", "seconds", "reused", "error"])


# -- CLI -----------------------------------------------------------------------------
import click  # noqa: E402  (click is a core dependency; kept below the library code)


@click.group("demos")
def demos() -> None:
    """Scripted-expert demonstrations (collect them; files in ManiSkill's trajectory style)."""


@demos.command("collect")
@click.option("--suite", "suite_name", required=True, help="Suite name or YAML path.")
@click.option("--per-task", type=click.IntRange(min=1), required=True, help="Successful demos to keep per task.")
@click.option("--workers", type=click.IntRange(min=1), default=1, show_default=True,
              help="Worker processes (tasks are split between them).")
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Output directory [default: <artifacts>/demos/SUITE: $LEXIBENCH_ARTIFACTS, else the checkout's "
                   "artifacts/, else ~/.cache/lexibench].")
@click.option("--task", "tasks", multiple=True, help="Collect only these tasks (repeatable).")
@click.option("--max-attempts", type=click.IntRange(min=1), default=None,
              help=f"Seeds to try per task before giving up [default: {DEFAULT_ATTEMPTS_PER_DEMO} x per-task].")
@click.option("--no-observations", is_flag=True, help="Store dense state only (no camera images).")
@click.option("--sim-option", "sim_options", multiple=True, metavar="KEY=VALUE",
              help="Override a simulator option of the suite (YAML value), e.g. 'cameras=[front,wrist]'.")
def collect_cmd(suite_name: str, per_task: int, workers: int, out_dir: str | None, tasks: tuple[str, ...],
                max_attempts: int | None, no_observations: bool, sim_options: tuple[str, ...]) -> None:
    """Run each task's expert through the keyframe executor and keep successful demos.

    Resumable: what an earlier collection into the same --out finished with the same
    settings is reused (an interrupted run resumes; --per-task 100 extends a 20-demo set),
    and the files are what one uninterrupted run writes."""
    from lexibench.errors import LexibenchError
    from lexibench.suite import resolve_suite

    from lexibench.cli import input_error, parse_options

    try:
        suite = resolve_suite(suite_name)
    except LexibenchError as exc:
        raise input_error(exc) from None
    overrides = parse_options(sim_options)
    if out_dir:
        out = Path(out_dir)
    else:
        from lexibench.paths import artifacts_root

        out = artifacts_root() / "demos" / suite.name
    unknown = sorted(set(tasks) - {t.name for t in suite.tasks})
    if unknown:
        raise input_error(f"suite {suite.name!r} has no task {', '.join(unknown)}")
    try:  # the simulator's options are checked before anything is written
        from lexibench.plugins import get_registry

        get_registry().build("simulator", suite.simulator, **{**suite.simulator_options, **overrides}).close()
    except LexibenchError as exc:
        raise input_error(exc) from None
    from concurrent.futures.process import BrokenProcessPool

    try:
        results = collect(suite_name, per_task, out, workers=workers, tasks=tasks or None,
                          max_attempts=max_attempts, observations=not no_observations, simulator_options=overrides,
                          progress=lambda text: click.echo(text, err=True))
    except BrokenProcessPool:
        raise input_error(f"a collection worker died; the finished jobs are kept in {out / PARTS_DIR}: "
                          "the same command resumes") from None
    except LexibenchError as exc:  # e.g. the suite's simulator cannot be built here
        raise input_error(exc) from None
    click.echo(format_table(results))
    click.echo(f"demos written to {out}")
    short = [r.task for r in results if r.kept < r.requested]
    if short:
        click.echo(f"fewer demos than requested for: {', '.join(short)}", err=True)
        sys.exit(1)


@demos.command("digest")
@click.argument("directory", type=click.Path(exists=True))
def digest_cmd(directory: str) -> None:
    """Print the content digest of a demo set (compare it with a zoo card's training.data.digest)."""
    from lexibench.cli import input_error

    files = sorted(Path(directory).glob("*.h5")) if Path(directory).is_dir() else [Path(directory)]
    if not files:
        raise input_error(f"no demo files (<task>.h5) in {directory}")
    try:
        digest = demo_set_digest(files)
    except OSError as exc:
        raise input_error(f"cannot read the demos in {directory}: {str(exc).splitlines()[0]}") from None
    click.echo(f"{digest}  ({len(files)} files)")


def measure(task_names: Sequence[str], seeds: int, simulator_options: dict[str, Any] | None = None,
            progress: Any = None) -> list[TaskCollection]:
    """Expert success of each task over ``seeds`` env seeds (no files written).

    Seeds are the ones ``demos collect`` would use for a suite called ``measure``; the
    simulator is built with ``simulator_options`` (rendering settings do not change the
    physics, so a single small camera keeps this cheap).
    """
    from lexibench.errors import LexibenchError
    from lexibench.plugins import get_registry

    from .experts.runner import run_expert_episode, task_spec_for

    opts = {"cameras": ["front"], "image_size": 64, "point_cloud": False, **(simulator_options or {})}
    sim = get_registry().build("simulator", "maniskill", **opts)
    out = []
    try:
        for name in task_names:
            res = TaskCollection(task=name, sim_task=name, requested=seeds)
            try:
                spec = task_spec_for(name)
                sim.validate_task(spec)  # refused tasks are reported, not measured
            except (KeyError, LexibenchError) as exc:
                res.error = str(exc) if isinstance(exc, LexibenchError) else f"unknown task {name!r}"
                out.append(res)
                continue
            t0 = time.perf_counter()
            kfs, steps = [], []
            for i in range(seeds):
                seed = demo_env_seed("measure", name, i)
                ep = run_expert_episode(sim, spec, seed, spec.instruction)
                res.attempts += 1
                if ep.success:
                    res.successes += 1
                    kfs.append(len(ep.keyframes))
                    steps.append(ep.sim_steps)
                else:
                    res.failures.append({"env_seed": seed, "statuses": ep.statuses, "error": ep.error})
                if progress is not None:
                    progress(name, i, ep.success)
            res.kept = res.successes
            res.seconds = time.perf_counter() - t0
            res.mean_keyframes = float(np.mean(kfs)) if kfs else 0.0
            res.mean_steps = float(np.mean(steps)) if steps else 0.0
            out.append(res)
    finally:
        sim.close()
    return out


@demos.command("measure")
@click.option("--seeds", type=click.IntRange(min=1), default=50, show_default=True, help="Env seeds per task.")
@click.option("--task", "tasks", multiple=True, help="Measure only these tasks (default: every runnable one).")
@click.option("--json", "json_path", type=click.Path(dir_okay=False), default=None, help="Also write the results here.")
@click.option("--log", "log_path", type=click.Path(dir_okay=False), default=None,
              help="Append one JSON line per episode here as it finishes (survives an interrupted run).")
def measure_cmd(seeds: int, tasks: tuple[str, ...], json_path: str | None, log_path: str | None) -> None:
    """Measure each task's scripted-expert success over a number of env seeds."""
    from .tasks import TASKS, load_all

    from lexibench.cli import input_error

    load_all()
    unknown = [n for n in tasks if n not in TASKS]
    if unknown:
        raise input_error(f"unknown task(s) {', '.join(unknown)}: --task takes library task ids "
                          "(e.g. PickCube-v1; `lexibench suites show atomaction` lists them)")
    names = list(tasks) or sorted(n for n, t in TASKS.items() if t.unavailable is None and t.expert is not None)
    for path in (json_path, log_path):  # an unwritable output fails now, not after the measurement
        if path:
            try:
                with open(path, "a"):
                    pass
            except OSError as exc:
                raise input_error(f"cannot write {path}: {exc.strerror or exc}") from None

    def progress(task: str, index: int, success: bool) -> None:
        if log_path:
            with open(log_path, "a") as f:
                f.write(json.dumps({"task": task, "index": index, "success": bool(success)}) + "\n")

    results = measure(names, seeds, progress=progress)
    click.echo(format_table(results))
    if json_path:
        Path(json_path).write_text(json.dumps([
            {"task": r.task, "seeds": r.attempts, "successes": r.successes, "success_rate": r.success_rate,
             "mean_keyframes": r.mean_keyframes, "mean_steps": r.mean_steps, "seconds": r.seconds,
             "failures": r.failures} for r in results], indent=2))

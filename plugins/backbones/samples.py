"""Training samples from expert demos, their on-disk cache, augmentation and batching.

A sample is (observation at keyframe k, the action of keyframe k+1) of one demo: the fused
point cloud of the stored cameras at observation k (robot points removed, cropped to the
simulator's default workspace, randomly subsampled to ``num_points``), the proprioception
at k, the instruction, and the target pose / gripper / collision flag of the next keyframe.

Two facts of the stored demos shape this module:

- The demo files store an empty instruction (the suite leaves the wording to the task
  library, which fills it from the scene at reset). The instruction each demo's scene
  would show is rebuilt once by resetting the ManiSkill simulator with the demo's env seed
  (the same path ``lexibench run`` takes), and cached beside the samples.
- Robot points are removed by segmentation id. The ids of the robot's links are read from
  that same simulator reset (``observations.robot_segmentation_ids``), per task; this is
  the same rule the simulator applies to ``Observation.point_cloud`` at evaluation.

The processed samples are cached as one ``.npz`` per (demo file, per-task count, cameras,
point count), so restarting training does not re-read the HDF5 files and a new task's file
is processed alone.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from lexibench import atomic
from lexibench.errors import LexibenchError

from .base import KEYFRAME_ONEHOT, PROPRIO_DIM, BackboneConfig
from .geometry import apply_se3_augmentation, quat_to_bins

#: Bump when the sample layout changes (invalidates caches).
SAMPLES_VERSION = 1

#: PerAct's augmentation ranges: translation (metres per axis) and yaw (degrees).
AUG_TRANSLATION = (0.125, 0.125, 0.125)
AUG_YAW_DEG = 45.0


def artifacts_root() -> Path:
    """The artifacts root (:func:`lexibench.paths.artifacts_root`)."""
    from lexibench.paths import artifacts_root as root

    return root()


def subtask_instruction(phase: str, obj: str) -> str:
    """The subtask instruction of a demo keyframe: its atomic-action label and object
    (``"grasp the ring"``); the planner's subtask instructions take the same form."""
    phase = phase.replace("_", " ").replace("-", " ").strip()
    obj = obj.replace("_", " ").strip()
    return f"{phase} the {obj}" if obj else phase


@dataclass
class SampleSet:
    """Stacked training samples (S of them) and their string tables."""

    points: np.ndarray  # (S, N, 6) float16 xyz + rgb
    counts: np.ndarray  # (S,) real points per sample
    tcp_position: np.ndarray  # (S, 3)
    tcp_quaternion: np.ndarray  # (S, 4) wxyz
    gripper_open: np.ndarray  # (S,) proprio gripper state
    fingers: np.ndarray  # (S, 2)
    keyframe: np.ndarray  # (S,) observation index k
    target_position: np.ndarray  # (S, 3)
    target_quaternion: np.ndarray  # (S, 4)
    target_gripper: np.ndarray  # (S,) 1 = open
    target_collision: np.ndarray  # (S,) 1 = ignore collisions
    instruction_id: np.ndarray  # (S,) index into instructions
    subtask_id: np.ndarray  # (S,) index into subtasks
    task_id: np.ndarray  # (S,) index into tasks
    demo_id: np.ndarray  # (S,) global demo index
    instructions: list[str]
    subtasks: list[str]
    tasks: list[str]
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(len(self.counts))

    ARRAYS = ("points", "counts", "tcp_position", "tcp_quaternion", "gripper_open", "fingers", "keyframe",
              "target_position", "target_quaternion", "target_gripper", "target_collision", "instruction_id",
              "subtask_id", "task_id", "demo_id")

    def save(self, path: Path) -> None:
        """Atomic ``.npz`` write."""
        atomic.save_npz(path, **{k: getattr(self, k) for k in self.ARRAYS},
                        tables=np.array(json.dumps({"instructions": self.instructions, "subtasks": self.subtasks,
                                                    "tasks": self.tasks, "meta": self.meta})))

    @classmethod
    def load(cls, path: Path) -> "SampleSet":
        """Read a cache written by :meth:`save` (LexibenchError if unreadable)."""
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in cls.ARRAYS}
                tables = json.loads(str(z["tables"]))
        except (OSError, KeyError, ValueError) as exc:
            raise LexibenchError(f"sample cache {path} is unreadable ({type(exc).__name__}); delete it") from None
        return cls(**arrays, instructions=tables["instructions"], subtasks=tables["subtasks"],
                   tasks=tables["tasks"], meta=tables.get("meta", {}))


def synthetic_samples(n: int = 16, num_points: int = 512, seed: int = 0) -> SampleSet:
    """A tiny random sample set (tests and benchmarks): a coloured blob whose centre is the
    target position, on a table plane."""
    rng = np.random.default_rng(seed)
    pts = np.zeros((n, num_points, 6), dtype=np.float32)
    tgt = np.zeros((n, 3), dtype=np.float32)
    for i in range(n):
        tgt[i] = rng.uniform([-0.2, -0.2, 0.02], [0.2, 0.2, 0.2])
        m = num_points // 2
        pts[i, :m, :2] = rng.uniform(-0.35, 0.35, (m, 2))
        pts[i, :m, 3:] = 0.5
        pts[i, m:, :3] = tgt[i] + rng.normal(0, 0.01, (num_points - m, 3))
        pts[i, m:, 3] = 1.0
    quat = np.tile([0.0, 1.0, 0.0, 0.0], (n, 1))
    return SampleSet(
        points=pts.astype(np.float16), counts=np.full(n, num_points), tcp_position=np.zeros((n, 3), np.float32),
        tcp_quaternion=quat.astype(np.float32), gripper_open=np.ones(n, np.float32),
        fingers=np.full((n, 2), 0.04, np.float32), keyframe=np.arange(n) % 3, target_position=tgt,
        target_quaternion=quat.astype(np.float32), target_gripper=(np.arange(n) % 2).astype(np.int64),
        target_collision=np.zeros(n, np.int64), instruction_id=np.zeros(n, np.int64),
        subtask_id=(np.arange(n) % 2).astype(np.int64), task_id=np.zeros(n, np.int64),
        demo_id=np.arange(n) // 3, instructions=["reach the red blob"], subtasks=["approach the blob", "grasp the blob"],
        tasks=["synthetic"], meta={"synthetic": True})


# -- building from demos -------------------------------------------------------------
def demo_files(demos_dir: str | Path, tasks: Sequence[str]) -> tuple[list[Path], list[str]]:
    """The ``<task>.h5`` files of ``tasks`` that exist, and the tasks that have none."""
    d = Path(demos_dir)
    if not d.is_dir():
        raise LexibenchError(f"demos directory {d} does not exist")
    found, missing = [], []
    for t in tasks:
        p = d / f"{t}.h5"
        (found if p.exists() else missing).append(p if p.exists() else t)
    return found, missing  # type: ignore[return-value]


def samples_key(files: Sequence[Path], per_task: int | None, cameras: Sequence[str], num_points: int) -> str:
    """Hash of everything a sample set depends on (file identity by name, size and mtime)."""
    ident = [(p.name, p.stat().st_size, int(p.stat().st_mtime)) for p in files]
    blob = json.dumps({"v": SAMPLES_VERSION, "files": ident, "per_task": per_task, "cameras": list(cameras),
                       "num_points": int(num_points)}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def scene_facts(demos: Sequence[Any], cache_file: Path | None = None,
                log: Callable[[str], None] = lambda s: None) -> tuple[dict[tuple[str, int], str], dict[str, list[int]]]:
    """The instruction of every demo's scene and the robot's segmentation ids per task.

    Resets the ManiSkill simulator (no rendering to speak of: one 16 px camera) with each
    demo's env seed; results are cached in ``cache_file`` (JSON) across sample builds.
    """
    cached: dict[str, Any] = {}
    if cache_file is not None and cache_file.exists():
        try:
            cached = json.loads(cache_file.read_text())
        except (OSError, ValueError):
            cached = {}
    instr: dict[tuple[str, int], str] = {}
    for k, v in cached.get("instructions", {}).items():
        task, seed = k.rsplit("|", 1)
        instr[(task, int(seed))] = v
    robot = {k: list(v) for k, v in cached.get("robot_ids", {}).items()}
    todo = [d for d in demos if (d.task, int(d.env_seed)) not in instr or d.sim_task not in robot]
    if todo:
        from lexibench.interfaces import TaskSpec
        from lexibench.plugins import get_registry

        from lexibench_plugins.maniskill.observations import robot_segmentation_ids

        log(f"rebuilding the scene instructions of {len(todo)} demos (simulator resets)")
        sim = get_registry().build("simulator", "maniskill", cameras=["front"], image_size=16, point_cloud=False)
        try:
            for d in todo:
                spec = TaskSpec(name=d.task, sim_task=d.sim_task, split="seen")
                obs = sim.reset(spec, int(d.env_seed), d.instruction or "")
                instr[(d.task, int(d.env_seed))] = obs.instruction
                if d.sim_task not in robot:
                    robot[d.sim_task] = robot_segmentation_ids(sim.env).tolist()
        finally:
            sim.close()
        if cache_file is not None:
            atomic.write_json(cache_file, {"instructions": {f"{t}|{s}": v for (t, s), v in instr.items()},
                                           "robot_ids": robot}, indent=1)
    return instr, robot


def subsample(cloud: np.ndarray, num_points: int, rng: np.random.Generator) -> tuple[np.ndarray, int]:
    """(num_points, 6) float32 with the first ``count`` rows real (random subset, no repeats)."""
    out = np.zeros((num_points, 6), dtype=np.float32)
    n = len(cloud)
    if n > num_points:
        cloud = cloud[rng.choice(n, num_points, replace=False)]
        n = num_points
    out[:n] = cloud[:n]
    return out, n


def build_samples(files: Sequence[Path], cameras: Sequence[str], num_points: int, per_task: int | None,
                  cache_dir: Path, log: Callable[[str], None] = lambda s: None) -> SampleSet:
    """All (observation k, action k+1) samples of the first ``per_task`` demos of each file.

    Each file's samples are cached on their own (``samples-<key>.npz`` under ``cache_dir``),
    so adding a task's file only processes that file.
    """
    parts = []
    for f in files:
        key = samples_key([f], per_task, cameras, num_points)
        path = cache_dir / f"samples-{key}.npz"
        if path.exists():
            part = SampleSet.load(path)
        else:
            part = _build_file(f, cameras, num_points, per_task, cache_dir, log)
            part.meta["key"] = key
            part.save(path)
        parts.append(part)
    out = concat_samples(parts)
    out.meta.update({"files": [str(p) for p in files], "per_task": per_task, "cameras": list(cameras),
                     "num_points": int(num_points), "key": samples_key(files, per_task, cameras, num_points)})
    return out


def concat_samples(parts: Sequence[SampleSet]) -> SampleSet:
    """One sample set from several (string tables merged, demo ids kept distinct)."""
    if not parts:
        raise LexibenchError("no training samples: the demo files hold no demos")
    cols: dict[str, list] = {k: [] for k in SampleSet.ARRAYS}
    tables: dict[str, list[str]] = {"instructions": [], "subtasks": [], "tasks": []}
    demos_per_task: dict[str, int] = {}
    demo_offset = 0
    for part in parts:
        remap = {}
        for name, id_key in (("instructions", "instruction_id"), ("subtasks", "subtask_id"), ("tasks", "task_id")):
            table = tables[name]
            for t in getattr(part, name):
                if t not in table:
                    table.append(t)
            remap[id_key] = np.array([table.index(t) for t in getattr(part, name)], dtype=np.int64)
        for k in SampleSet.ARRAYS:
            v = getattr(part, k)
            if k in remap:
                v = remap[k][v]
            elif k == "demo_id":
                v = v + demo_offset
            cols[k].append(v)
        demo_offset += int(part.demo_id.max()) + 1 if len(part) else 0
        demos_per_task.update(part.meta.get("demos_per_task", {}))
    arrays = {k: np.concatenate(v) for k, v in cols.items()}
    return SampleSet(**arrays, **tables, meta={"demos_per_task": demos_per_task})


def read_demos(f: Path, per_task: int | None) -> list[Any]:
    """The first ``per_task`` demos (all when None) of a demo file; LexibenchError if unreadable."""
    from lexibench_plugins.maniskill.demos import load_demos

    try:
        demos = load_demos(f)
    except Exception as exc:  # h5py raises several types for damaged files
        raise LexibenchError(f"cannot read demos {f}: {type(exc).__name__}: {exc}".splitlines()[0]) from None
    return demos[:per_task] if per_task else demos


def _build_file(f: Path, cameras: Sequence[str], num_points: int, per_task: int | None, cache_dir: Path,
                log: Callable[[str], None]) -> SampleSet:
    from lexibench_plugins.maniskill.observations import DEFAULT_WORKSPACE_BOUNDS, fused_point_cloud

    t0 = time.perf_counter()
    demos = read_demos(f, per_task)
    if not demos:
        raise LexibenchError(f"demo file {f} holds no demos")
    missing_cams = [c for c in cameras if c not in demos[0].observations]
    if missing_cams:
        raise LexibenchError(f"demos {f} have no camera(s) {missing_cams} (have {sorted(demos[0].observations)})")
    instr, robot = scene_facts(demos, cache_dir / "scene-facts.json", log)
    cols: dict[str, list] = {k: [] for k in SampleSet.ARRAYS}
    instructions: list[str] = []
    subtasks: list[str] = []
    for demo_index, d in enumerate(demos):
        text = instr[(d.task, int(d.env_seed))]
        if text not in instructions:
            instructions.append(text)
        ids = np.asarray(robot[d.sim_task], dtype=np.int32)
        for k in range(len(d.keyframe_ends)):
            images = {c: {kind: d.observations[c][kind][k] for kind in d.observations[c]} for c in cameras}
            cloud = fused_point_cloud(images, DEFAULT_WORKSPACE_BOUNDS, ids)
            pts, n = subsample(cloud, num_points, np.random.default_rng([demo_index, k]))
            sub = subtask_instruction(d.phases[k], d.objects[k] if k < len(d.objects) else "")
            if sub not in subtasks:
                subtasks.append(sub)
            cols["points"].append(pts.astype(np.float16))
            cols["counts"].append(n)
            cols["tcp_position"].append(d.proprio["tcp_position"][k])
            cols["tcp_quaternion"].append(d.proprio["tcp_quaternion"][k])
            cols["gripper_open"].append(float(d.proprio["gripper_open"][k]))
            cols["fingers"].append(d.proprio["finger_positions"][k])
            cols["keyframe"].append(k)
            cols["target_position"].append(d.actions["position"][k])
            cols["target_quaternion"].append(d.actions["quaternion"][k])
            cols["target_gripper"].append(int(bool(d.actions["gripper_open"][k])))
            cols["target_collision"].append(int(bool(d.actions["ignore_collisions"][k])))
            cols["instruction_id"].append(instructions.index(text))
            cols["subtask_id"].append(subtasks.index(sub))
            cols["task_id"].append(0)
            cols["demo_id"].append(demo_index)
    dtypes = {"points": np.float16, "counts": np.int64, "keyframe": np.int64, "target_gripper": np.int64,
              "target_collision": np.int64, "instruction_id": np.int64, "subtask_id": np.int64,
              "task_id": np.int64, "demo_id": np.int64}
    arrays = {k: np.asarray(v, dtype=dtypes.get(k, np.float32)) for k, v in cols.items()}
    s = SampleSet(**arrays, instructions=instructions, subtasks=subtasks, tasks=[demos[0].task],
                  meta={"files": [str(f)], "demos_per_task": {demos[0].task: len(demos)},
                        "build_seconds": round(time.perf_counter() - t0, 1)})
    log(f"  {demos[0].task}: {len(demos)} demos, {len(s)} samples in {time.perf_counter() - t0:.0f} s")
    return s


# -- batches ---------------------------------------------------------------------------
def proprio_vector(gripper_open: np.ndarray, fingers: np.ndarray, tcp_position: np.ndarray,
                   tcp_quaternion: np.ndarray, keyframe: np.ndarray, config: BackboneConfig) -> np.ndarray:
    """(B, PROPRIO_DIM) float32 (layout in ``base.PROPRIO_DIM``); TCP position is cube-normalised."""
    b = len(keyframe)
    centre = np.asarray(config.scene_centre, dtype=np.float32)
    onehot = np.zeros((b, KEYFRAME_ONEHOT), dtype=np.float32)
    onehot[np.arange(b), np.minimum(np.asarray(keyframe, dtype=np.int64), KEYFRAME_ONEHOT - 1)] = 1.0
    out = np.concatenate([
        np.asarray(gripper_open, dtype=np.float32).reshape(b, 1),
        np.asarray(fingers, dtype=np.float32).reshape(b, 2) * 10.0,  # fingers move within ~4 cm
        (np.asarray(tcp_position, dtype=np.float32).reshape(b, 3) - centre) / config.scene_half,
        np.asarray(tcp_quaternion, dtype=np.float32).reshape(b, 4),
        np.asarray(keyframe, dtype=np.float32).reshape(b, 1) / 10.0,
        onehot,
    ], axis=1)
    assert out.shape[1] == PROPRIO_DIM
    return out


@dataclass
class Conditioning:
    """What the code injector trains with: per-sample codes and text embeddings.

    Either one conditioning per sample (``subtask_embeddings`` indexed by the samples'
    ``subtask_id``; ``global_codes`` / ``detail_codes`` per sample), or, with
    ``subtask_choice``, K alternatives per sample (the planner's description styles; see
    ``lexicon.codes.planner_wording``): ``subtask_choice`` (S, K) indexes
    ``subtask_embeddings``, and codes retrieved per alternative are ``global_index`` (S, K)
    / ``detail_index`` (S, K, N_d) into ``global_codebook`` / ``detail_codebook``. An
    augmented batch draws one alternative per sample; an unaugmented one takes column 0
    (the reference planner's default style). ``global_codes`` / ``detail_codes`` then hold
    column 0's codes.
    """

    subtask_embeddings: np.ndarray | None = None  # (n_subtasks, 384)
    global_codes: np.ndarray | None = None  # (S, d_c)
    detail_codes: np.ndarray | None = None  # (S, N_d, d_c)
    max_history: int = 25
    subtask_choice: np.ndarray | None = None  # (S, K) rows of subtask_embeddings
    subtask_texts: list[str] | None = None  # the strings behind subtask_embeddings (with subtask_choice)
    global_index: np.ndarray | None = None  # (S, K)
    detail_index: np.ndarray | None = None  # (S, K, N_d)
    global_codebook: np.ndarray | None = None  # (K_g, d_c)
    detail_codebook: np.ndarray | None = None  # (K_d, d_c)
    #: (S,) the row of the sample at which each sample's subtask became active (the scheduler's
    #: segmentation, ``lexicon.segmentation``); None: every keyframe is its own segment
    segment_start: np.ndarray | None = None
    #: (S,) the demo phase whose subtask conditions each sample under that segmentation
    segment_step: np.ndarray | None = None


def history_indices(samples: SampleSet, max_history: int, segment_start: np.ndarray | None = None) -> np.ndarray:
    """(S, max_history) indices of the same demo's earlier samples (causal; -1 pads).

    With ``segment_start`` (see :class:`Conditioning`) the history holds one row per earlier
    segment (its first sample), as the wrapper's code history holds one code per earlier
    retrieval; rows of one segment share it."""
    out = np.full((len(samples), max_history), -1, dtype=np.int64)
    order = np.lexsort((samples.keyframe, samples.demo_id))
    start = 0
    for i in range(1, len(order) + 1):
        if i == len(order) or samples.demo_id[order[i]] != samples.demo_id[order[start]]:
            group = order[start:i]
            if segment_start is not None:
                starts = [int(s) for s in group if int(segment_start[s]) == int(s)]
                for s in group:
                    prev = [r for r in starts if samples.keyframe[r] < samples.keyframe[segment_start[s]]]
                    prev = prev[max(0, len(prev) - max_history):]
                    out[s, :len(prev)] = prev
            else:
                for j, s in enumerate(group):
                    prev = group[max(0, j - max_history):j]
                    out[s, :len(prev)] = prev
            start = i
    return out


def make_batch(samples: SampleSet, idx: np.ndarray, config: BackboneConfig, lang: np.ndarray,
               rng: np.random.Generator | None = None, conditioning: Conditioning | None = None,
               history: np.ndarray | None = None) -> dict[str, Any]:
    """A training batch (dict of tensors) of samples ``idx``; SE(3)-augmented when ``rng`` is given.

    ``lang`` is the (n_instructions, 384) table of instruction embeddings.
    """
    import torch

    idx = np.asarray(idx, dtype=np.int64)
    b = len(idx)
    pts = samples.points[idx].astype(np.float32)
    counts = samples.counts[idx]
    mask = np.arange(pts.shape[1])[None, :] < counts[:, None]
    tgt_p = samples.target_position[idx].astype(np.float32)
    tgt_q = samples.target_quaternion[idx].astype(np.float32)
    tcp_p = samples.tcp_position[idx].astype(np.float32)
    tcp_q = samples.tcp_quaternion[idx].astype(np.float32)
    if rng is not None:
        centre = np.asarray(config.scene_centre, dtype=np.float64)
        lim = np.asarray(config.scene_half, dtype=np.float64) * 0.9
        for i in range(b):
            for _ in range(10):  # redraw until the target stays well inside the cube
                shift = rng.uniform(-1.0, 1.0, 3) * np.asarray(AUG_TRANSLATION)
                yaw = np.radians(rng.uniform(-AUG_YAW_DEG, AUG_YAW_DEG))
                p, poses, quats = apply_se3_augmentation(
                    pts[i, :, :3], np.stack([tgt_p[i], tcp_p[i]]), np.stack([tgt_q[i], tcp_q[i]]), centre, shift, yaw)
                if np.all(np.abs(poses[0] - centre) < lim):
                    pts[i, :, :3] = np.where(mask[i, :, None], p, 0.0)
                    tgt_p[i], tcp_p[i] = poses
                    tgt_q[i], tcp_q[i] = quats
                    break
    batch: dict[str, Any] = {
        "points": torch.from_numpy(pts),
        "point_mask": torch.from_numpy(mask),
        "proprio": torch.from_numpy(proprio_vector(samples.gripper_open[idx], samples.fingers[idx], tcp_p, tcp_q,
                                                   samples.keyframe[idx], config)),
        "lang": torch.from_numpy(lang[samples.instruction_id[idx]].astype(np.float32)),
        "target_pos": torch.from_numpy(tgt_p),
        "target_quat": torch.from_numpy(tgt_q),
        "target_rot_bins": torch.from_numpy(quat_to_bins(tgt_q)),
        "target_grip": torch.from_numpy(samples.target_gripper[idx].astype(np.int64)),
        "target_coll": torch.from_numpy(samples.target_collision[idx].astype(np.int64)),
        # the strings behind ``lang`` (token-level text encoders) and the samples' identities
        # (models with a per-sample memory bank, see ``bridgevla_pp``)
        "instructions": [samples.instructions[int(i)] for i in samples.instruction_id[idx]],
        "sample_index": torch.from_numpy(idx),
    }
    if conditioning is not None:
        batch.update(_conditioning_batch(conditioning, samples, idx, history, rng))
    return batch


def _conditioning_batch(c: Conditioning, samples: SampleSet, idx: np.ndarray, history: np.ndarray | None,
                        rng: np.random.Generator | None) -> dict[str, Any]:
    """The injector's inputs of samples ``idx`` (drawn after the augmentation, so that a
    batch's augmentation does not depend on the conditioning)."""
    import torch

    col = None
    if c.subtask_choice is not None:
        k = c.subtask_choice.shape[1]
        col = rng.integers(k, size=len(idx)) if rng is not None else np.zeros(len(idx), np.int64)

    def global_of(rows: np.ndarray, cols: np.ndarray | None) -> np.ndarray:
        if c.global_index is not None and cols is not None:
            return c.global_codebook[c.global_index[rows, cols]]
        return c.global_codes[rows]

    out: dict[str, Any] = {}
    if c.subtask_embeddings is not None:
        ids = c.subtask_choice[idx, col] if col is not None else samples.subtask_id[idx]
        out["subtask_lang"] = torch.from_numpy(c.subtask_embeddings[ids].astype(np.float32))
    if c.global_codes is not None:
        out["global_code"] = torch.from_numpy(global_of(idx, col).astype(np.float32))
        if history is not None:
            h = history[idx]
            hm = h >= 0
            rows = np.where(hm, h, 0)
            codes = global_of(rows, None if col is None else np.broadcast_to(col[:, None], rows.shape))
            out["code_history"] = torch.from_numpy(codes.astype(np.float32) * hm[..., None])
            out["code_history_mask"] = torch.from_numpy(hm)
    if c.detail_codes is not None:
        d = (c.detail_codebook[c.detail_index[idx, col]] if c.detail_index is not None and col is not None
             else c.detail_codes[idx])
        out["detail_codes"] = torch.from_numpy(d.astype(np.float32))
    return out


def observation_batch(observations: Sequence[Any], config: BackboneConfig, lang: np.ndarray,
                      seed: int = 0) -> dict[str, Any]:
    """The batch of live :class:`~lexibench.interfaces.Observation` s (inference; no augmentation).

    Uses each observation's fused point cloud (the simulator already removed the robot and
    cropped to the workspace, as training did), subsampled with a fixed seed.
    """
    import torch

    b = len(observations)
    pts = np.zeros((b, config.num_points, 6), dtype=np.float32)
    counts = np.zeros(b, dtype=np.int64)
    fields = {"gripper_open": [], "fingers": [], "tcp_position": [], "tcp_quaternion": [], "keyframe": []}
    for i, obs in enumerate(observations):
        cloud = obs.point_cloud
        if cloud is None:
            raise LexibenchError("this backbone needs the fused point cloud (simulator option point_cloud: true)")
        pts[i], counts[i] = subsample(np.asarray(cloud, dtype=np.float32), config.num_points,
                                      np.random.default_rng([seed, int(obs.keyframe_index)]))
        pr = obs.proprio
        fields["gripper_open"].append(float(pr.get("gripper_open", 1.0)))
        fields["fingers"].append(np.asarray(pr.get("finger_positions", np.zeros(2)), dtype=np.float32))
        fields["tcp_position"].append(np.asarray(pr.get("tcp_position", np.zeros(3)), dtype=np.float32))
        fields["tcp_quaternion"].append(np.asarray(pr.get("tcp_quaternion", [1, 0, 0, 0]), dtype=np.float32))
        fields["keyframe"].append(int(pr.get("keyframe_index", obs.keyframe_index)))
    mask = np.arange(config.num_points)[None, :] < counts[:, None]
    return {
        "points": torch.from_numpy(pts),
        "point_mask": torch.from_numpy(mask),
        "proprio": torch.from_numpy(proprio_vector(np.array(fields["gripper_open"]), np.stack(fields["fingers"]),
                                                   np.stack(fields["tcp_position"]),
                                                   np.stack(fields["tcp_quaternion"]),
                                                   np.array(fields["keyframe"]), config)),
        "lang": torch.from_numpy(np.asarray(lang, dtype=np.float32).reshape(b, -1)),
        "instructions": [str(o.instruction) for o in observations],
    }

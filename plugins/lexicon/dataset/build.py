"""``lexibench dataset build``: expert demos -> the AtomAction dataset (see :mod:`.store` for the layout).

Per demo: the expected phase count is ``len(demo.phases)`` (the phase sequence the task
declares for that variation: the paper's expert-provided phase-count prior); the rule-based
segmenter (:func:`.segment.segment_with_prior`) cuts ``demo.state`` without reading the
expert's ground-truth boundaries, which are used only to measure it. Once the count matches,
segment ``k`` gets the label ``demo.phases[k]``; demos that still mismatch after the retries
are listed in ``mismatches.yaml`` (the override-file format: fill in boundaries and pass it
back with ``--overrides``) and left out.

Boundary images (a deviation from the paper): a demo stores camera observations only at
reset and after each keyframe (K+1 of them), not at every frame, so the start / end views of
a segment are the stored observations nearest to the frame before its first frame (the
state the phase starts from) and to its last frame. Each sample records which observation
it used (``start_obs`` / ``end_obs``) and the frame offset (stored observation frame minus
wanted frame; 0 when the segment boundary falls on a keyframe end). Rendering the cameras at
the exact segment boundaries during collection would restore the original.

Resume: each finished task leaves ``work/<task>.json`` with a fingerprint of its inputs; a
re-run skips tasks whose fingerprint is unchanged and whose samples are in place, merges new
tasks into the shards, then rewrites the index, the statistics and the manifest.
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from lexibench import atomic
from lexibench.errors import LexibenchError

from . import store

DEFAULT_SUITE = "atomaction"
BUILD_VERSION = 1


@dataclass
class TaskJob:
    """Everything one worker needs to turn a task's demo file into samples."""

    task: str
    sim_task: str
    split: str
    demo_path: str
    out_dir: str
    per_task: int | None
    overrides: dict[int, list[int]]
    describer: str
    #: the suite's instruction (and variations) or, when it has none, the task library's
    suite_instruction: str = ""
    instruction: str = ""
    variations: tuple[str, ...] = ()
    cameras: tuple[str, ...] | None = None
    fingerprint: dict[str, Any] = field(default_factory=dict)


def _label_index() -> dict[str, int]:
    from lexibench_plugins.maniskill.atomic_actions import ATOMIC_ACTIONS

    return {a: i for i, a in enumerate(ATOMIC_ACTIONS)}


def observation_frames(keyframe_ends: Sequence[int]) -> np.ndarray:
    """Dense frame each stored observation shows: reset (-1: before frame 0), then each keyframe end."""
    return np.concatenate([[-1], np.asarray(keyframe_ends, dtype=np.int64)]).astype(np.int64)


def nearest_observation(obs_frames: np.ndarray, frame: int) -> tuple[int, int]:
    """(index of the stored observation nearest to ``frame``, its offset ``obs_frame - frame``).

    Ties go to the earlier observation.
    """
    d = np.abs(obs_frames - int(frame))
    j = int(np.argmin(d))
    return j, int(obs_frames[j] - int(frame))


def boundary_views(demo: Any, start: int, end: int, cameras: Sequence[str] | None = None
                   ) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, int]]:
    """The start / end views (leading axis 2) of the segment ``[start, end]`` and where they come from."""
    frames = observation_frames(demo.keyframe_ends)
    si, so = nearest_observation(frames, start - 1)
    ei, eo = nearest_observation(frames, end)
    views: dict[str, dict[str, np.ndarray]] = {}
    for cam, kinds in demo.observations.items():
        if cameras is not None and cam not in cameras:
            continue
        views[cam] = {k: np.stack([kinds[k][si], kinds[k][ei]]) for k in store.OBS_STORED if k in kinds}
    return views, {"start_obs": si, "end_obs": ei, "start_offset": so, "end_offset": eo}


def _score_counts(scores: Mapping[str, Any]) -> tuple[int, int, int] | None:
    """(true positives, predicted, truth) from a boundary_scores dict when it reports counts."""
    for tp_k, p_k, t_k in (("tp", "predicted", "truth"), ("matched", "predicted", "truth"),
                           ("tp", "n_pred", "n_true")):
        if tp_k in scores and p_k in scores and t_k in scores:
            return int(scores[tp_k]), int(scores[p_k]), int(scores[t_k])
    if all(k in scores for k in ("tp", "fp", "fn")):
        tp = int(scores["tp"])
        return tp, tp + int(scores["fp"]), tp + int(scores["fn"])
    return None


def process_task(job: TaskJob) -> dict[str, Any]:
    """Segment, label, describe and store one task's demos into ``work/<task>.h5`` + ``.json``."""
    import h5py

    from lexibench_plugins.maniskill.demos import load_demos

    from .describe import make_describer
    from .segment import boundary_scores, segment_with_prior

    t0 = time.perf_counter()
    labels_idx = _label_index()
    try:
        demos = load_demos(job.demo_path)
    except (OSError, KeyError, ValueError) as exc:
        raise LexibenchError(f"cannot read demos {job.demo_path}: {str(exc).splitlines()[0]}") from None
    if job.per_task is not None:
        demos = demos[: job.per_task]
    describer = make_describer(job.describer)
    work = Path(job.out_dir) / "work"
    work.mkdir(parents=True, exist_ok=True)
    h5_path = work / f"{job.task}.h5"
    tmp = work / f"{job.task}.h5.partial"
    rows: list[dict[str, Any]] = []
    per_demo: list[dict[str, Any]] = []
    mismatches: list[dict[str, Any]] = []
    description_sources: dict[str, int] = {}
    styles: list[str] = []
    with h5py.File(tmp, "w") as f:
        for e, demo in enumerate(demos):
            expected = len(demo.phases)
            override = job.overrides.get(int(demo.env_seed))
            try:
                res = segment_with_prior(demo.state, expected, override=override)
            except LexibenchError as exc:  # e.g. an override past the demo's end: say which demo
                raise LexibenchError(f"{job.task} env_seed {demo.env_seed}: {exc}") from None
            truth = list(zip(demo.phase_starts.tolist(), demo.phase_ends.tolist()))
            rec: dict[str, Any] = {"episode": e, "env_seed": int(demo.env_seed), "variation": int(demo.variation),
                                   "expected": expected, "detected": len(res.intervals), "matched": bool(res.matched),
                                   "attempts": int(res.attempts), "source": res.source}
            if res.source == "rules":
                sc = boundary_scores(res.intervals, truth, tol=3)
                rec["scores"] = {k: (float(v) if isinstance(v, (int, float, np.floating, np.integer)) else v)
                                 for k, v in sc.items() if isinstance(v, (int, float, np.floating, np.integer))}
            per_demo.append(rec)
            if not res.matched:
                mismatches.append({"task": job.task, "env_seed": int(demo.env_seed),
                                   "boundaries": [int(s) for s, _ in res.intervals[1:]],
                                   "expected": expected, "detected": len(res.intervals),
                                   "episode": e, "variation": int(demo.variation),
                                   "phases": list(demo.phases)})
                continue
            instruction = _instruction(job, demo)
            descs, dsource = describer.describe_task(job.task, instruction, list(demo.phases), list(demo.objects),
                                                     variation=int(demo.variation), seed=e)
            description_sources[dsource] = description_sources.get(dsource, 0) + 1
            for k, ((s, t), label) in enumerate(zip(res.intervals, demo.phases)):
                if label not in labels_idx:
                    raise LexibenchError(f"{job.task}: phase label {label!r} is not one of the 18 atomic actions")
                s, t = int(s), int(t)
                state = {name: arr[s:t + 1] for name, arr in demo.state.items()}
                views, where = boundary_views(demo, s, t, job.cameras)
                d = descs[k]
                styles = list(d.keys())
                sid = store.sample_id(job.task, demo.variation, e, k)
                row = {
                    "id": sid, "action": label, "label_index": labels_idx[label], "task": job.task,
                    "sim_task": job.sim_task, "variation": int(demo.variation), "split": job.split,
                    "env_seed": int(demo.env_seed), "episode": e, "phase": k, "num_phases": expected,
                    "prev_label": demo.phases[k - 1] if k > 0 else "",
                    "next_label": demo.phases[k + 1] if k + 1 < expected else "",
                    "object": demo.objects[k] if k < len(demo.objects) else "", "instruction": instruction,
                    "length": t - s + 1, "start_frame": s, "end_frame": t, **where,
                    "segment_source": res.source, "description_source": dsource,
                    "shard": store.shard_name(label), "group": store.group_path(job.task, demo.variation, e, k),
                    **{f"desc_{style}": text for style, text in d.items()},
                }
                store.write_sample(f, row["group"], state, views,
                                   {**{kk: vv for kk, vv in row.items() if kk not in ("shard", "group")},
                                    "cameras": json.dumps(sorted(views))})
                rows.append(row)
    os.replace(tmp, h5_path)
    record = {"task": job.task, "fingerprint": job.fingerprint, "demos": len(demos), "samples": len(rows),
              "rows": rows, "per_demo": per_demo, "mismatches": mismatches, "styles": styles,
              "description_sources": description_sources, "seconds": round(time.perf_counter() - t0, 2)}
    atomic.write_text(work / f"{job.task}.json", json.dumps(record))
    return record


def _instruction(job: TaskJob, demo: Any) -> str:
    """The demo's instruction; when the demo stored none (the suite leaves the wording to the
    task library), the one the simulator picked at reset: the library pool indexed by env seed
    (``ManiSkillSimulator.reset``). Scene fields such as ``{color}`` were filled in by the
    simulator but are not recorded in the demo, so unfilled placeholders are dropped."""
    import re

    if demo.instruction:
        return demo.instruction
    if job.suite_instruction:
        pool = (job.suite_instruction,) + tuple(job.variations)
        text = pool[int(demo.variation) % len(pool)]
    else:
        pool = (job.instruction,) + tuple(job.variations)
        text = pool[int(demo.env_seed) % len(pool)] if job.instruction else ""
    text = re.sub(r"\s*\{[^{}]*\}", "", text).strip()
    return text or job.task.replace("_", " ")


# -- agreement -----------------------------------------------------------------------
def agreement(records: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Phase-count agreement and boundary precision/recall/F1 (+-3 frames), per task and overall.

    ``count_rules``: the first segmentation (default thresholds) has the prior's count;
    ``count_prior``: it does after the prior's retries. Boundary scores pool the
    rule-segmented demos (override demos are manual and not scored).
    """
    per_task: dict[str, Any] = {}
    tot = {"demos": 0, "rules": 0, "prior": 0, "tp": 0, "pred": 0, "true": 0, "f1s": []}
    for r in records:
        demos = r["per_demo"]
        n = len(demos)
        rules = sum(1 for d in demos if d["matched"] and d["attempts"] <= 1 and d["source"] == "rules")
        prior = sum(1 for d in demos if d["matched"] and d["source"] == "rules")
        tp = pred = true = 0
        counted = False
        f1s = []
        for d in demos:
            sc = d.get("scores")
            if not sc:
                continue
            c = _score_counts(sc)
            if c is not None:
                counted = True
                tp, pred, true = tp + c[0], pred + c[1], true + c[2]
            if "f1" in sc:
                f1s.append(float(sc["f1"]))
        row = {"demos": n, "count_rules": rules / n if n else None, "count_prior": prior / n if n else None,
               "overrides": sum(1 for d in demos if d["source"] == "override"),
               "mismatched": sum(1 for d in demos if not d["matched"])}
        row.update(_prf(tp, pred, true) if counted else
                   {"precision": None, "recall": None, "f1": float(np.mean(f1s)) if f1s else None})
        per_task[r["task"]] = row
        tot["demos"] += n
        tot["rules"] += rules
        tot["prior"] += prior
        tot["tp"] += tp
        tot["pred"] += pred
        tot["true"] += true
        tot["f1s"] += f1s
    n = tot["demos"]
    overall = {"demos": n, "count_rules": tot["rules"] / n if n else None,
               "count_prior": tot["prior"] / n if n else None}
    overall.update(_prf(tot["tp"], tot["pred"], tot["true"]) if tot["true"] or tot["pred"] else
                   {"precision": None, "recall": None, "f1": float(np.mean(tot["f1s"])) if tot["f1s"] else None})
    return {"tolerance_frames": 3, "overall": overall, "per_task": per_task}


def _prf(tp: int, pred: int, true: int) -> dict[str, float | None]:
    p = tp / pred if pred else None
    r = tp / true if true else None
    f = (2 * p * r / (p + r) if p is not None and r is not None and p + r > 0 else (0.0 if pred or true else None))
    return {"precision": p, "recall": r, "f1": f}


# -- assembly ------------------------------------------------------------------------
def _task_in_shards(root: Path, record: Mapping[str, Any]) -> bool:
    """Whether every sample of a finished task is present in the shards."""
    import h5py

    by_shard: dict[str, list[str]] = {}
    for row in record["rows"]:
        by_shard.setdefault(row["shard"], []).append(row["group"])
    for shard, groups in by_shard.items():
        p = root / shard
        if not p.is_file():
            return False
        try:
            with h5py.File(p, "r") as f:
                if not all(g in f for g in groups):
                    return False
        except OSError:
            return False
    return True


def assemble(root: Path, records: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Merge staged tasks and the existing shards into fresh per-action shards (atomically per shard)."""
    import h5py

    staged = {r["task"] for r in records if (root / "work" / f"{r['task']}.h5").is_file()}
    by_action: dict[str, list[dict[str, Any]]] = {}
    rows: list[dict[str, Any]] = []
    for r in records:
        for row in r["rows"]:
            by_action.setdefault(row["action"], []).append(row)
            rows.append(row)
    shards_dir = root / "shards"
    shards_dir.mkdir(parents=True, exist_ok=True)
    keep = set()
    for action, arows in sorted(by_action.items()):
        shard = store.shard_name(action)
        keep.add(Path(shard).name)
        final = root / shard
        tmp = final.with_name(final.name + ".partial")
        sources: dict[str, Any] = {}
        try:
            with h5py.File(tmp, "w") as dst:
                dst.attrs["action"] = action
                dst.attrs["format_version"] = store.FORMAT_VERSION
                for row in arows:
                    src_path = (root / "work" / f"{row['task']}.h5") if row["task"] in staged else final
                    key = str(src_path)
                    if key not in sources:
                        sources[key] = h5py.File(src_path, "r")
                    src = sources[key]
                    parent = row["group"].rsplit("/", 1)[0]
                    dst.require_group(parent)
                    src.copy(src[row["group"]], dst[parent], name=row["group"].rsplit("/", 1)[1])
        finally:
            for f in sources.values():
                f.close()
        os.replace(tmp, final)
    for p in shards_dir.glob("*.h5"):
        if p.name not in keep:  # an action no finished task has any more
            p.unlink()
    for task in staged:  # only now: until every shard is replaced the staged file is the source
        (root / "work" / f"{task}.h5").unlink()
    return rows


def _train_states(root: Path, rows: Sequence[Mapping[str, Any]], val_fraction: float, seed: int):
    reader = store.ShardReader(root)
    try:
        for row in rows:
            if store.holdout_fraction(row["task"], row["env_seed"], seed) < val_fraction:
                continue
            yield store.read_state(reader.group(row["shard"], row["group"]))
    finally:
        reader.close()


# -- the build -----------------------------------------------------------------------
def _fingerprint(demo_path: Path, per_task: int | None, overrides: Mapping[int, list[int]], describer: str,
                 cameras: Sequence[str] | None) -> dict[str, Any]:
    st = demo_path.stat()
    return {"build_version": BUILD_VERSION, "format_version": store.FORMAT_VERSION, "demo_file": str(demo_path),
            "size": st.st_size, "mtime_ns": st.st_mtime_ns, "per_task": per_task, "describer": describer,
            "cameras": list(cameras) if cameras else None,
            "overrides": {str(k): list(v) for k, v in sorted(overrides.items())}}


def _demo_count(h5: Path) -> int:
    side = h5.with_suffix(".json")
    try:
        return len(json.loads(side.read_text()).get("episodes", []))
    except (OSError, json.JSONDecodeError):
        return 0


def build_dataset(out_dir: str | Path, suite: str = DEFAULT_SUITE, demos_dir: str | Path | None = None,
                  per_task: int | None = None, workers: int = 1, overrides_path: str | Path | None = None,
                  describer: str = "auto", tasks: Sequence[str] | None = None, cameras: Sequence[str] | None = None,
                  val_fraction: float = 0.1, split_seed: int = 0,
                  log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Build (or resume) the dataset under ``out_dir``; returns the manifest.

    ``demos_dir`` None: demos are collected into ``<out>/demos`` for every task that has
    fewer than ``per_task`` there (``per_task`` then required), with the suite's cameras.
    ``per_task``: use at most that many demos per task (all of them when None).
    ``tasks``: only these suite tasks. ``cameras``: keep only these views (default: all stored).
    """
    from lexibench.suite import resolve_suite

    log = log or (lambda s: print(s, file=sys.stderr))
    if describer not in ("auto", "templates", "endpoint"):
        raise LexibenchError(f"unknown describer {describer!r} (auto, templates or endpoint)")
    if not 0.0 <= val_fraction < 1.0:
        raise LexibenchError(f"val_fraction must be in [0, 1), got {val_fraction}")
    suite_obj = resolve_suite(suite)
    names = [t.name for t in suite_obj.tasks]
    if tasks:
        unknown = sorted(set(tasks) - set(names))
        if unknown:
            raise LexibenchError(f"unknown task(s) for suite {suite_obj.name}: {', '.join(unknown)}")
        names = [n for n in names if n in set(tasks)]
    root = Path(out_dir)
    root.mkdir(parents=True, exist_ok=True)
    overrides: dict[tuple[str, int], list[int]] = {}
    if overrides_path is not None:
        from .overrides import load_overrides

        if not Path(overrides_path).is_file():
            raise LexibenchError(f"override file {overrides_path} not found")
        overrides = load_overrides(overrides_path)

    if demos_dir is None:
        if per_task is None:
            raise LexibenchError("--per-task is needed to collect demos (or give --demos DIR)")
        ddir = root / "demos"
        missing = [n for n in names if _demo_count(ddir / f"{n}.h5") < per_task]
        if missing:
            from lexibench_plugins.maniskill.demos import collect, format_table

            log(f"collecting {per_task} demos for {len(missing)} task(s) into {ddir} ...")
            results = collect(suite, per_task, ddir, workers=workers, tasks=missing)
            log(format_table(results))
    else:
        ddir = Path(demos_dir)
        if not ddir.is_dir():
            raise LexibenchError(f"demo directory {ddir} does not exist")

    # "auto" is resolved for the fingerprint, so `--describer auto` without an endpoint resumes
    # a templates build (and vice versa) instead of redoing it
    resolved = describer
    if describer == "auto":
        from .llm import endpoint_configured

        resolved = "endpoint" if endpoint_configured() else "templates"
    jobs: list[TaskJob] = []
    records: list[dict[str, Any]] = []
    absent: list[str] = []
    for name in names:
        path = ddir / f"{name}.h5"
        if not path.is_file():
            absent.append(name)
            continue
        t = suite_obj.task(name)
        task_over = {seed: b for (tk, seed), b in overrides.items() if tk == name}
        fp = _fingerprint(path, per_task, task_over, resolved, cameras)
        rec_path = root / "work" / f"{name}.json"
        if rec_path.is_file():
            try:
                rec = json.loads(rec_path.read_text())
            except (OSError, json.JSONDecodeError):
                rec = None
            if rec is not None and rec.get("fingerprint") == fp and (
                    (root / "work" / f"{name}.h5").is_file() or _task_in_shards(root, rec)):
                records.append(rec)
                log(f"{name}: done before ({rec['samples']} samples), skipped")
                continue
        lib_instr, lib_vars = ((t.instruction, tuple(t.variations)) if t.instruction
                               else _library_instruction(t.sim_task))
        jobs.append(TaskJob(task=name, sim_task=t.sim_task, split=t.split, demo_path=str(path), out_dir=str(root),
                            per_task=per_task, overrides=task_over, describer=describer,
                            suite_instruction=t.instruction, instruction=lib_instr, variations=lib_vars,
                            cameras=tuple(cameras) if cameras else None,
                            fingerprint=fp))
    if absent:
        log(f"no demos for {len(absent)} task(s): {', '.join(absent)}")
    if not jobs and not records:
        raise LexibenchError(f"no demo files for suite {suite_obj.name} under {ddir}")

    def done(rec: dict[str, Any]) -> None:
        records.append(rec)
        log(f"{rec['task']}: {rec['demos']} demos -> {rec['samples']} samples, "
            f"{len(rec['mismatches'])} mismatched ({rec['seconds']} s)")

    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            done(process_task(job))
    else:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed

        with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=mp.get_context("spawn")) as pool:
            futures = [pool.submit(process_task, job) for job in jobs]
            for fut in as_completed(futures):
                done(fut.result())
    order = {n: i for i, n in enumerate(names)}
    records.sort(key=lambda r: order.get(r["task"], len(order)))
    rows = assemble(root, records)
    if not rows:
        raise LexibenchError("no samples: every demo mismatched its phase-count prior (see mismatches.yaml)")

    from .normalize import compute_stats, save_stats

    stats = compute_stats(_train_states(root, rows, val_fraction, split_seed))
    stats["computed_over"] = {"split": "train", "val_fraction": val_fraction, "seed": split_seed}
    save_stats(root / "normalization.json", stats)
    from .describe import STYLES

    styles = next((r["styles"] for r in records if r.get("styles")), list(STYLES))
    store.write_index(root, rows, styles)

    all_mismatches = [m for r in records for m in r["mismatches"]]
    from .overrides import write_mismatch_list

    write_mismatch_list(root / "mismatches.yaml", all_mismatches)
    manifest = _manifest(suite_obj, root, ddir, records, rows, per_task, describer, absent, styles, val_fraction,
                         split_seed)
    atomic.write_text(root / "manifest.json", json.dumps(manifest, indent=1))
    return manifest


def _library_instruction(sim_task: str) -> tuple[str, tuple[str, ...]]:
    try:
        from lexibench_plugins.maniskill.tasks import get_task

        ms = get_task(sim_task)
        return ms.instruction, tuple(ms.variations)
    except Exception:  # a task the library lacks keeps the humanized name
        return "", ()


def _versions() -> dict[str, str]:
    import h5py

    import lexibench

    out = {"lexibench": lexibench.__version__, "numpy": np.__version__, "h5py": h5py.__version__,
           "dataset_format": str(store.FORMAT_VERSION), "build": str(BUILD_VERSION)}
    try:
        import pyarrow

        out["pyarrow"] = pyarrow.__version__
    except ImportError:
        pass
    return out


def _manifest(suite_obj, root: Path, ddir: Path, records, rows, per_task, describer, absent, styles, val_fraction,
              split_seed) -> dict[str, Any]:
    from lexibench_plugins.maniskill.atomic_actions import ATOMIC_ACTIONS

    per_action: dict[str, int] = {a: 0 for a in ATOMIC_ACTIONS}
    task_counts: dict[str, int] = {}
    for row in rows:
        per_action[row["action"]] += 1
        task_counts[row["task"]] = task_counts.get(row["task"], 0) + 1
    cams: set[str] = set()
    desc_sources: dict[str, int] = {}
    for r in records:
        for k, v in r.get("description_sources", {}).items():
            desc_sources[k] = desc_sources.get(k, 0) + v
    if rows:
        import h5py

        with h5py.File(root / rows[0]["shard"], "r") as f:
            cams = set(json.loads(f[rows[0]["group"]].attrs["cameras"]))
    return {
        "format": "atomaction", "format_version": store.FORMAT_VERSION, "suite": suite_obj.name,
        "demos_dir": str(ddir), "per_task": per_task, "describer": describer,
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "counts": {"samples": len(rows), "tasks": len(records), "demos": sum(r["demos"] for r in records),
                   "mismatched_demos": sum(len(r["mismatches"]) for r in records),
                   "per_action": per_action, "per_task": task_counts},
        "actions_missing": [a for a in ATOMIC_ACTIONS if per_action[a] == 0],
        "tasks_without_demos": absent,
        "label_names": list(ATOMIC_ACTIONS), "styles": list(styles), "cameras": sorted(cams),
        "description_sources": desc_sources,
        "segmentation": agreement(records),
        "normalization": {"file": "normalization.json", "computed_over": "train", "val_fraction": val_fraction,
                          "seed": split_seed},
        "split": {"val_fraction": val_fraction, "seed": split_seed, "by": "episode (task, env_seed) hash"},
        "versions": _versions(),
    }

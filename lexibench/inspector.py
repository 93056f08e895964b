"""``lexibench inspect``: one real observation of a task, as a policy receives it.

Resets the suite's simulator on one episode of a task (the env seed and instruction the
runner derives for that seed and episode) and writes what a policy would get:

- ``<camera>_rgb.png``, ``<camera>_depth.png`` (normalised for viewing; the metric depth
  is in the NPZ) and ``<camera>_segmentation.png`` (ids as colours) per camera;
- ``observation.npz``: every array of the observation (images, calibration, point cloud,
  proprio), under the names the spec uses;
- ``point_cloud.ply`` (ASCII, xyz + rgb) and ``point_cloud.png`` (top and front views);
- ``observation.json``: the instruction, keyframe index, proprio values, shapes and dtypes
  of every array, and the context a learned policy is handed (``public_context``).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from .errors import LexibenchError
from .interfaces import EpisodeContext, Observation, public_context
from .protocol import derive_env_seed, variation_index
from .suite import Suite


def _png(path: Path, image: np.ndarray) -> None:
    from PIL import Image

    Image.fromarray(image).save(path)


def _depth_image(depth: np.ndarray) -> np.ndarray:
    valid = depth > 0
    out = np.zeros(depth.shape, np.uint8)
    if valid.any():
        lo, hi = float(depth[valid].min()), float(depth[valid].max())
        out[valid] = (255 * (1.0 - (depth[valid] - lo) / max(hi - lo, 1e-6))).astype(np.uint8)  # near = bright
    return out


def _segmentation_image(seg: np.ndarray) -> np.ndarray:
    ids = seg.astype(np.int64)
    rng = np.random.default_rng(0)
    palette = rng.integers(40, 256, size=(int(ids.max(initial=0)) + 1, 3), dtype=np.uint8)
    palette[0] = 0
    return palette[np.clip(ids, 0, None)]


def _ply(path: Path, cloud: np.ndarray) -> None:
    rgb = np.clip(cloud[:, 3:6] * 255.0, 0, 255).astype(np.uint8)
    header = ("ply\nformat ascii 1.0\n"
              f"element vertex {len(cloud)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n")
    rows = "".join(f"{x:.5f} {y:.5f} {z:.5f} {r} {g} {b}\n"
                   for (x, y, z), (r, g, b) in zip(cloud[:, :3].tolist(), rgb.tolist()))
    path.write_text(header + rows)


def _cloud_picture(path: Path, cloud: np.ndarray, bounds: Any = None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    colours = np.clip(cloud[:, 3:6], 0, 1) if len(cloud) else None
    for ax, (i, j, title) in zip(axes, ((0, 1, "top (x right, y up)"), (0, 2, "front (x right, z up)"))):
        ax.scatter(cloud[:, i], cloud[:, j], c=colours, s=1, linewidths=0)
        if bounds is not None:
            lo, hi = bounds
            ax.add_patch(plt.Rectangle((lo[i], lo[j]), hi[i] - lo[i], hi[j] - lo[j], fill=False, ls="--", lw=1))
        ax.set_title(title)
        ax.set_aspect("equal")
        ax.set_xlabel("xyz"[i] + " (m)")
        ax.set_ylabel("xyz"[j] + " (m)")
    fig.suptitle(f"point cloud: {len(cloud)} points (world frame; dashed: the workspace crop)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _describe(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return {"shape": list(value.shape), "dtype": str(value.dtype)}
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    return value


def inspect_task(sim: Any, suite: Suite, task_name: str, seed: int = 0, episode: int = 0,
                 out: str | Path | None = None) -> dict[str, Any]:
    """Reset ``sim`` on episode (``seed``, ``episode``) of ``task_name``; write the files
    (when ``out`` is given) and return the summary that ``observation.json`` holds."""
    task = suite.task(task_name)
    env_seed = derive_env_seed(suite.name, task.name, seed, episode)
    instruction = task.instruction_for(variation_index(env_seed, 1 + len(task.variations)))
    obs: Observation = sim.reset(task, env_seed, instruction)
    key = f"{task.name}/{seed}/{episode}"
    context = EpisodeContext(task=task, instruction=obs.instruction or instruction, env_seed=env_seed,
                             episode_key=key, max_keyframes=task.max_keyframes, simulator=None)
    public = public_context(context)
    cloud = obs.point_cloud if obs.point_cloud is not None else np.zeros((0, 6), np.float32)
    summary: dict[str, Any] = {
        "suite": suite.name, "task": task.name, "seed": seed, "episode": episode, "env_seed": env_seed,
        "instruction": obs.instruction, "keyframe_index": obs.keyframe_index,
        "cameras": {name: {k: _describe(v) for k, v in images.items()} for name, images in obs.cameras.items()},
        "point_cloud": _describe(cloud),
        "proprio": {k: (np.asarray(v, dtype=np.float64).round(5).tolist() if isinstance(v, np.ndarray) else _describe(v))
                    for k, v in obs.proprio.items()},
        "last_status": None if obs.last_status is None else str(getattr(obs.last_status, "value", obs.last_status)),
        "extras": sorted(obs.extras),
        "context_of_a_learned_policy": {k: (dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v)
                                         for k, v in dataclasses.asdict(public).items()},
    }
    if out is None:
        return summary
    d = Path(out)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise LexibenchError(f"--out {d}: cannot create it ({exc.strerror or exc})") from None
    arrays: dict[str, np.ndarray] = {"point_cloud": cloud}
    for name, images in obs.cameras.items():
        for k, v in images.items():
            arrays[f"{name}_{k}"] = np.asarray(v)
        if "rgb" in images:
            _png(d / f"{name}_rgb.png", np.asarray(images["rgb"])[..., :3].astype(np.uint8))
        if "depth" in images:
            _png(d / f"{name}_depth.png", _depth_image(np.asarray(images["depth"])))
        if "segmentation" in images:
            _png(d / f"{name}_segmentation.png", _segmentation_image(np.asarray(images["segmentation"])))
    for k, v in obs.proprio.items():
        arrays[f"proprio_{k}"] = np.asarray(v)
    np.savez_compressed(d / "observation.npz", **arrays)
    _ply(d / "point_cloud.ply", cloud)
    spec = sim.spec() or {}
    bounds = spec.get("execution", {}).get("workspace_bounds")
    _cloud_picture(d / "point_cloud.png", cloud, (bounds["low"], bounds["high"]) if bounds else None)
    (d / "observation.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return summary

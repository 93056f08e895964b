"""BridgeVLA's heatmap pretraining stage, on object-centre targets from the demos.

BridgeVLA pretrains its VLM to output 2D heatmaps on an object-detection set (Gaussians at
the centres of the objects a caption names) before action fine-tuning, so that the image
tokens already "point". Here the targets are "rendered in simulation" from the stored
demos: at every keyframe observation, the segmentation masks of the five stored cameras
give each object's pixels; their depth back-projects them to world points, whose mean is
the object's centre. Robot links (ids from the simulator, as in ``samples.scene_facts``)
and large background actors (table, floor, walls: extent > ``MAX_OBJECT_EXTENT`` or no
points inside the workspace) are excluded. The target of a view is the normalised sum of
Gaussians (sigma 1.5 px) at every object centre's projection; stage 2 zooms on one object
(chosen at random per sample) with the same network, as in action training. The text is
the task instruction (BridgeVLA uses the detection caption; no per-object names are
stored with the segmentation ids here).

``lexibench train heatmaps --backbone bridgevla --suite seen --steps N --out DIR`` writes a
step-0 checkpoint in DIR; ``lexibench train policy --backbone bridgevla ... --out DIR
--resume`` then fine-tunes it on actions (same config options in both commands).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable, Sequence

import click

from lexibench.options import FiniteFloatRange
import numpy as np

from lexibench.errors import LexibenchError

#: Segments wider than this (metres, any axis) are background (table, floor, walls).
MAX_OBJECT_EXTENT = 0.3
#: At most this many objects per observation (the largest ones are kept).
MAX_OBJECTS = 8
#: Cameras whose segmentation gives the object centres (all the stored ones).
CENTRE_CAMERAS = ("front", "left_shoulder", "right_shoulder", "overhead", "wrist")


def object_centres(images: dict[str, dict[str, np.ndarray]], robot_ids: np.ndarray,
                   bounds: Sequence[Sequence[float]], min_points: int = 15) -> np.ndarray:
    """(M, 3) world centres of the non-robot, non-background segments seen by ``images``."""
    from lexibench_plugins.maniskill.observations import depth_to_world

    lo, hi = np.asarray(bounds[0], np.float32), np.asarray(bounds[1], np.float32)
    pts: dict[int, list[np.ndarray]] = {}
    for cam in images.values():
        depth = cam["depth"]
        xyz = depth_to_world(depth, cam["intrinsic"], cam["extrinsic"]).reshape(-1, 3)
        seg = cam["segmentation"].reshape(-1)
        keep = (depth.reshape(-1) > 0) & ~np.isin(seg, robot_ids) & (seg > 0)
        for sid in np.unique(seg[keep]):
            pts.setdefault(int(sid), []).append(xyz[keep & (seg == sid)])
    found = []
    for sid, parts in pts.items():
        p = np.concatenate(parts)
        inside = p[np.all((p >= lo) & (p <= hi), axis=1)]
        if len(inside) < min_points or np.any(np.ptp(p, axis=0) > MAX_OBJECT_EXTENT):
            continue
        found.append((len(inside), inside.mean(0)))
    found.sort(key=lambda t: -t[0])
    return np.asarray([c for _, c in found[:MAX_OBJECTS]], np.float32).reshape(-1, 3)


def build_pretrain_set(files: Sequence[Path], cameras: Sequence[str], num_points: int, per_task: int | None,
                       cache_dir: Path, log: Callable[[str], None] = lambda s: None) -> dict[str, Any]:
    """Clouds (of the policy's ``cameras``), proprio fields, instructions and object centres
    of every keyframe observation of the first ``per_task`` demos of each file."""
    from lexibench_plugins.maniskill.observations import DEFAULT_WORKSPACE_BOUNDS, fused_point_cloud

    from ..samples import read_demos, scene_facts, subsample

    t0 = time.perf_counter()
    rows: dict[str, list] = {k: [] for k in ("points", "counts", "centres", "gripper_open", "fingers",
                                             "tcp_position", "tcp_quaternion", "keyframe", "instruction")}
    for f in files:
        demos = read_demos(f, per_task)
        if not demos:
            continue
        instr, robot = scene_facts(demos, cache_dir / "scene-facts.json", log)
        for di, d in enumerate(demos):
            ids = np.asarray(robot[d.sim_task], np.int32)
            for k in range(len(d.keyframe_ends) + 1):
                allcams = {c: {kind: d.observations[c][kind][k] for kind in d.observations[c]}
                           for c in CENTRE_CAMERAS if c in d.observations}
                centres = object_centres(allcams, ids, DEFAULT_WORKSPACE_BOUNDS)
                if not len(centres):
                    continue
                cloud = fused_point_cloud({c: allcams[c] for c in cameras}, DEFAULT_WORKSPACE_BOUNDS, ids)
                pts, n = subsample(cloud, num_points, np.random.default_rng([di, k, 7]))
                rows["points"].append(pts.astype(np.float16))
                rows["counts"].append(n)
                pad = np.zeros((MAX_OBJECTS, 4), np.float32)
                pad[:len(centres), :3] = centres
                pad[:len(centres), 3] = 1.0
                rows["centres"].append(pad)
                rows["gripper_open"].append(float(d.proprio["gripper_open"][k]))
                rows["fingers"].append(d.proprio["finger_positions"][k])
                rows["tcp_position"].append(d.proprio["tcp_position"][k])
                rows["tcp_quaternion"].append(d.proprio["tcp_quaternion"][k])
                rows["keyframe"].append(k)
                rows["instruction"].append(instr[(d.task, int(d.env_seed))])
        log(f"  {demos[0].task}: {len(demos)} demos")
    if not rows["counts"]:
        raise LexibenchError("no heatmap-pretraining samples: no demo observation shows an object")
    out = {k: (np.stack(v) if k not in ("instruction",) else v) for k, v in rows.items()}
    log(f"{len(out['counts'])} pretraining observations in {time.perf_counter() - t0:.0f} s")
    return out


def pretrain_batch(data: dict[str, Any], idx: np.ndarray, config: Any, rng: np.random.Generator) -> dict[str, Any]:
    """A pretraining batch (SE(3)-augmented like action training: the centres move with the cloud)."""
    import torch

    from ..geometry import apply_se3_augmentation
    from ..language import encode
    from ..samples import AUG_TRANSLATION, AUG_YAW_DEG, proprio_vector

    pts = data["points"][idx].astype(np.float32)
    mask = np.arange(pts.shape[1])[None] < data["counts"][idx][:, None]
    cen = data["centres"][idx].copy()
    tcp_p = data["tcp_position"][idx].astype(np.float32).copy()
    tcp_q = data["tcp_quaternion"][idx].astype(np.float32).copy()
    centre = np.asarray(config.scene_centre, np.float64)
    for i in range(len(idx)):
        shift = rng.uniform(-1.0, 1.0, 3) * np.asarray(AUG_TRANSLATION)
        yaw = np.radians(rng.uniform(-AUG_YAW_DEG, AUG_YAW_DEG))
        m = cen[i, :, 3] > 0
        poses = np.concatenate([cen[i, m, :3], tcp_p[i:i + 1]])
        quats = np.repeat(tcp_q[i:i + 1], len(poses), 0)
        p, moved, q = apply_se3_augmentation(pts[i, :, :3], poses, quats, centre, shift, yaw)
        pts[i, :, :3] = np.where(mask[i, :, None], p, 0.0)
        cen[i, m, :3] = moved[:-1]
        tcp_p[i], tcp_q[i] = moved[-1], q[-1]
    inside = np.all(np.abs(cen[..., :3] - centre) < config.scene_half * 0.95, axis=-1) & (cen[..., 3] > 0)
    zoom = np.array([rng.choice(np.flatnonzero(r)) if r.any() else 0 for r in inside])
    texts = [data["instruction"][j] for j in idx]
    return {
        "points": torch.from_numpy(pts), "point_mask": torch.from_numpy(mask),
        "proprio": torch.from_numpy(proprio_vector(data["gripper_open"][idx], data["fingers"][idx], tcp_p, tcp_q,
                                                   data["keyframe"][idx], config)),
        "lang": torch.from_numpy(encode(texts)), "instructions": texts,
        "object_centres": torch.from_numpy(cen[..., :3]), "object_mask": torch.from_numpy(inside),
        "zoom_object": torch.from_numpy(zoom),
    }


def pretrain(model: Any, data: dict[str, Any], steps: int, batch_size: int = 16, lr: float = 5e-4, seed: int = 0,
             log: Callable[[str], None] = print) -> dict[str, float]:
    """Train ``model.pretrain_loss`` for ``steps`` AdamW steps; returns timing and the last loss."""
    import torch

    torch.manual_seed(seed)
    opt = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=lr, weight_decay=1e-4)
    n = len(data["counts"])
    model.train()
    t0 = time.perf_counter()
    loss_v = float("nan")
    for step in range(steps):
        rng = np.random.default_rng([seed, 2, step])
        idx = np.random.default_rng([seed, 3, step // max(1, n // batch_size)]).permutation(n)
        j = step % max(1, n // batch_size)
        idx = np.resize(idx[j * batch_size:(j + 1) * batch_size], batch_size)
        loss = model.pretrain_loss(pretrain_batch(data, idx, model.config, rng))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 5.0)
        opt.step()
        loss_v = float(loss.detach())
        if step % 25 == 0 or step == steps - 1:
            log(f"pretrain step {step + 1}/{steps} heatmap loss {loss_v:.3f} ({time.perf_counter() - t0:.0f} s)")
    model.eval()
    return {"steps": steps, "seconds": round(time.perf_counter() - t0, 1), "last_loss": round(loss_v, 4)}


@click.command("heatmaps")
@click.option("--backbone", default="bridgevla", show_default=True, type=click.Choice(["bridgevla", "bridgevla_pp"]))
@click.option("--suite", "suite_name", default="seen", show_default=True)
@click.option("--demos", "demos_dir", default=None,
              help="Directory of <task>.h5 demo files [default: $LEXIBENCH_DEMOS, else <artifacts>/demos/SUITE].")
@click.option("--per-task", type=click.IntRange(min=1), default=None)
@click.option("--steps", type=click.IntRange(min=1), required=True)
@click.option("--batch-size", type=click.IntRange(min=1), default=16, show_default=True)
@click.option("--lr", type=FiniteFloatRange(min=0, min_open=True), default=5e-4, show_default=True)
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--out", "out_dir", type=click.Path(file_okay=False), required=True)
@click.option("--option", "options", multiple=True, metavar="KEY=VALUE", help="Backbone config override.")
def train_heatmaps(backbone, suite_name, demos_dir, per_task, steps, batch_size, lr, seed, out_dir, options):
    """BridgeVLA heatmap pretraining on object-centre targets; continue with `train policy --out DIR --resume`."""
    from dataclasses import fields, replace

    import torch

    from lexibench.cli import parse_options
    from lexibench.suite import resolve_suite

    from .. import registry
    from ..samples import artifacts_root, demo_files
    from ..training import read_meta, save_checkpoint

    torch.set_num_threads(1)
    out = Path(out_dir)
    if (out / "checkpoint.json").exists():
        read_meta(out)
        raise LexibenchError(f"{out} already holds a checkpoint; choose another --out")
    cls = registry.model_class(backbone)
    cfg = cls.config_cls()
    overrides = parse_options(options)
    bad = sorted(set(overrides) - {f.name for f in fields(cfg)})
    if bad:
        raise LexibenchError(f"unknown {backbone} option(s) {bad}")
    cfg = replace(cfg, **{k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()})
    from ..commands import _default_demos

    demos_dir = demos_dir or _default_demos(suite_name)
    files, missing = demo_files(demos_dir, [t.name for t in resolve_suite(suite_name).tasks])
    if not files:
        raise LexibenchError(f"no demo files for suite {suite_name!r} in {demos_dir}")
    data = build_pretrain_set(files, cfg.cameras, cfg.num_points, per_task,
                              artifacts_root() / "cache" / "backbone-samples", click.echo)
    torch.manual_seed(seed)
    model = cls(cfg, None)
    info = pretrain(model, data, steps, batch_size, lr, seed, click.echo)
    save_checkpoint(out, model, None, {"backbone": backbone, "config": cfg.to_dict(), "injector": None,
                                       "pretrain": {**info, "observations": int(len(data["counts"])),
                                                    "suite": suite_name, "missing_tasks": missing},
                                       "train": {"step": 0, "elapsed_s": 0.0, "finished": False}})
    click.echo(f"pretrained {backbone} heatmaps: {steps} steps in {info['seconds']:.0f} s -> {out}; "
               f"fine-tune with `lexibench train policy --backbone {backbone} --suite {suite_name} --out {out} --resume`")


def attach(cli) -> None:
    """Add ``train heatmaps`` to the shared ``train`` group."""
    from lexibench.cli import ensure_group

    ensure_group(cli, "train", "Train codebooks, adapters and policies.").add_command(train_heatmaps)

#!/usr/bin/env python
"""Can a backbone fit the real samples of a few tasks, and does it generalise to held-out demos?

Trains a backbone (default config unless ``--option``) with the shared pieces of
``lexibench train policy`` (samples, batches, SE(3) augmentation, learning-rate schedule)
on the first demos of each task and reports, every ``--eval-every`` steps, on the training
demos and on the last ``--held-out`` demos of each task: the median position error (cm),
the share under 2 cm, the median rotation error of the predicted bins (degrees), gripper
accuracy, and the median position error per keyframe index. A model that cannot fit its
own training samples points at a pipeline defect; one that fits them but not held-out
demos needs more demos, augmentation or steps.

    nice -n 10 .venv/bin/python benchmarks/diagnose_fit.py --backbone rvt --demos DEMOS \\
        --tasks pick_cube --steps 1000 [--no-augment] [--option resolution=48] [--json out.json]

With ``--checkpoint DIR`` it trains nothing: it loads a ``lexibench train policy`` checkpoint
and reports the same measures, per task too, on the samples of ``--tasks`` (default: every
task with a demo file in ``--demos``): ``train`` over the demos it trained on (the first
``--per-task`` of each file, all when it was trained without one; ``--trained-on N`` when
``--demos`` is a longer collection of the same seeds than it trained on) and ``held_out`` over the
rest of the file (``--held-out H``: its last H demos), e.g. to see which head of an
under-performing policy is short, or how fit on held-out demos grows with demos per task:

    .venv/bin/python benchmarks/diagnose_fit.py --checkpoint CKPT --demos DEMOS
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


def _measures(err, ang, grip):
    import numpy as np

    return {"position_median_cm": round(float(np.median(err)) * 100, 2),
            "position_under_2cm": round(float((err < 0.02).mean()), 3),
            "rotation_median_deg": round(float(np.median(ang)), 1), "gripper_accuracy": round(float(grip.mean()), 3)}


def evaluate(model, samples, idx, lang, per_task=False):
    import numpy as np
    import torch

    from lexibench_plugins.backbones.geometry import bins_to_quat, quat_angle_deg
    from lexibench_plugins.backbones.samples import make_batch

    model.eval()
    errs, angs, grips = [], [], []
    for start in range(0, len(idx), 32):
        chunk = idx[start:start + 32]
        b = make_batch(samples, chunk, model.config, lang, None)
        with torch.no_grad():
            p = model.predict(b)
        errs.append((p["position"] - b["target_pos"]).norm(dim=-1).numpy())
        angs.append(quat_angle_deg(bins_to_quat(p["rot_bins"].numpy()), b["target_quat"].numpy()))
        grips.append((p["gripper_open"].long() == b["target_grip"]).numpy())
    model.train()
    err, ang, grip = np.concatenate(errs), np.concatenate(angs), np.concatenate(grips)
    kf = samples.keyframe[idx]
    out = {**_measures(err, ang, grip),
           "position_median_cm_by_keyframe": {int(k): round(float(np.median(err[kf == k])) * 100, 1)
                                              for k in np.unique(kf)}}
    if per_task:
        tid = samples.task_id[idx]
        out["by_task"] = {samples.tasks[t]: _measures(err[tid == t], ang[tid == t], grip[tid == t])
                          for t in np.unique(tid)}
    return out


def write_json(path, args, cfg, log):
    Path(path).write_text(json.dumps({"args": vars(args), "config": cfg.to_dict(), "log": log}, indent=1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--backbone", default="rvt")
    ap.add_argument("--demos", required=True, help="directory of <task>.h5 demo files")
    ap.add_argument("--tasks", nargs="+", help="tasks to use [default with --checkpoint: every demo file]")
    ap.add_argument("--checkpoint", help="evaluate this trained checkpoint instead of training")
    ap.add_argument("--held-out", type=int, default=None,
                    help="last demos of each task kept out of training [default 4; with --checkpoint: every "
                         "demo it did not train on]")
    ap.add_argument("--trained-on", type=int, default=None, metavar="N",
                    help="with --checkpoint: it trained on the first N demos of each file in --demos (a longer "
                         "collection of the same seeds) [default: its --per-task, else every demo]")
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--batch-size", type=int, default=16)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--no-augment", action="store_true")
    ap.add_argument("--eval-every", type=int, default=200)
    ap.add_argument("--option", action="append", default=[], metavar="KEY=VALUE", help="config override")
    ap.add_argument("--cache", help="sample cache [default: the training command's, under $LEXIBENCH_ARTIFACTS]")
    ap.add_argument("--json", help="write the evaluations here")
    args = ap.parse_args()

    import numpy as np
    import torch
    import yaml

    from lexibench_plugins.backbones.language import encode
    from lexibench_plugins.backbones.registry import model_class
    from lexibench.errors import LexibenchError
    from lexibench_plugins.backbones.samples import artifacts_root, build_samples, demo_files, make_batch
    from lexibench_plugins.backbones.training import (TrainOptions, batch_indices, build_model,
                                                      load_checkpoint, lr_at)

    torch.set_num_threads(1)
    if args.checkpoint:
        try:
            model, meta = load_checkpoint(args.checkpoint)
        except LexibenchError as exc:
            raise SystemExit(f"error: {exc}") from None
        cfg = model.config
    else:
        cls = model_class(args.backbone)
        overrides = {k: yaml.safe_load(v) for k, v in (o.split("=", 1) for o in args.option)}
        cfg = cls.config_cls.from_dict({**cls.config_cls().to_dict(), **overrides})
    tasks = args.tasks or (sorted(p.stem for p in Path(args.demos).glob("*.h5")) if args.checkpoint else None)
    if not tasks:
        raise SystemExit(f"no <task>.h5 demo files in {args.demos}" if args.checkpoint
                         else "--tasks is required without --checkpoint")
    files, missing = demo_files(args.demos, tasks)
    if missing:
        raise SystemExit(f"no demos for {missing} in {args.demos}")
    cache = Path(args.cache) if args.cache else artifacts_root() / "cache" / "backbone-samples"
    samples = build_samples(files, cfg.cameras, cfg.num_points, None, cache, print)
    lang = encode(samples.instructions)
    if args.checkpoint:
        # the checkpoint trained on the first ``per_task`` demos of each file: the rest are held out
        per_task = args.trained_on or meta["train"].get("per_task")
        trained, held = np.ones(len(samples), dtype=bool), np.zeros(len(samples), dtype=bool)
        for t in np.unique(samples.task_id):
            demos = np.unique(samples.demo_id[samples.task_id == t])
            if per_task:
                trained &= ~np.isin(samples.demo_id, demos[per_task:])
            if args.held_out:
                held |= np.isin(samples.demo_id, demos[-args.held_out:])
        held = held if args.held_out else ~trained
        if (held & trained).any():
            raise SystemExit(f"the last {args.held_out} demos of a task overlap the {per_task} it trained on")
        row = {"checkpoint": args.checkpoint, "backbone": meta["backbone"], "step": meta["train"]["step"],
               "per_task": per_task,
               "train": evaluate(model, samples, np.where(trained)[0], lang, per_task=True),
               "held_out": evaluate(model, samples, np.where(held)[0], lang, per_task=True) if held.any() else None}
        print(json.dumps(row, indent=1))
        if args.json:
            write_json(args.json, args, cfg, [row])
        return
    held_out = 4 if args.held_out is None else args.held_out
    held = np.zeros(len(samples), dtype=bool)
    for t in np.unique(samples.task_id) if held_out else []:
        demos = np.unique(samples.demo_id[samples.task_id == t])
        held |= np.isin(samples.demo_id, demos[-held_out:])
    train_idx, test_idx = np.where(~held)[0], np.where(held)[0]
    print(f"{len(samples)} samples: {len(train_idx)} train, {len(test_idx)} held out")
    torch.manual_seed(0)
    model = build_model(args.backbone, cfg, None)
    opts = TrainOptions(steps=args.steps, batch_size=args.batch_size, lr=args.lr)
    optim = torch.optim.AdamW(model.parameters(), lr=opts.lr, weight_decay=opts.weight_decay)
    log, t0 = [], time.perf_counter()
    for step in range(args.steps):
        idx = train_idx[batch_indices(len(train_idx), args.batch_size, 0, step)]
        rng = None if args.no_augment else np.random.default_rng([0, 1, step])
        batch = make_batch(samples, idx, model.config, lang, rng)
        for g in optim.param_groups:
            g["lr"] = lr_at(step, opts)
        loss, parts = model.compute_loss(batch, model(batch))
        optim.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 5.0)
        optim.step()
        if (step + 1) % args.eval_every == 0 or step + 1 == args.steps:
            row = {"step": step + 1, "seconds": round(time.perf_counter() - t0, 1),
                   "loss": {k: round(float(v), 3) for k, v in parts.items()},
                   "train": evaluate(model, samples, train_idx, lang),
                   "held_out": evaluate(model, samples, test_idx, lang) if len(test_idx) else None}
            log.append(row)
            print(json.dumps(row), flush=True)
    if args.json:
        write_json(args.json, args, cfg, log)


if __name__ == "__main__":
    main()

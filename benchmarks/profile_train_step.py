#!/usr/bin/env python
"""Where one training step of a keyframe backbone spends its time, stage by stage.

Times, per step and as a share of the step, on synthetic samples of the config's point
count (batch 16, SE(3) augmentation on): sample assembly and augmentation
(``make_batch``), view rendering (``render_views``), the frozen image tower, the fusion
transformer, the rest of the forward (projections, heads, targets, loss), the backward
pass and the optimizer step. Stage timers wrap the functions in place, so the numbers
include nothing a normal step does not do; forward stages are timed exclusive of the
stages they call.

    nice -n 10 .venv/bin/python benchmarks/profile_train_step.py [--backbone bridgevla] [--steps 8] [--threads 2]
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import json
import time


def profile(name: str, steps: int, batch_size: int, threads: int) -> dict:
    import numpy as np
    import torch

    from lexibench_plugins.backbones import render
    from lexibench_plugins.backbones.registry import model_class
    from lexibench_plugins.backbones.samples import make_batch, synthetic_samples

    torch.set_num_threads(threads)
    torch.manual_seed(0)
    cls = model_class(name)
    cfg = cls.config_cls()
    model = cls(cfg)
    samples = synthetic_samples(max(batch_size, 32), cfg.num_points, seed=0)
    lang = np.random.default_rng(0).normal(size=(len(samples.instructions), 384)).astype(np.float32)
    opt = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=1e-4)

    totals: dict[str, float] = collections.defaultdict(float)
    stack: list[list[float]] = []  # per open stage: [start, time spent in nested stages]

    @contextlib.contextmanager
    def stage(label: str):
        stack.append([time.perf_counter(), 0.0])
        try:
            yield
        finally:
            start, nested = stack.pop()
            spent = time.perf_counter() - start
            totals[label] += spent - nested
            if stack:
                stack[-1][1] += spent

    def timed(label: str, fn):
        def wrapper(*args, **kwargs):
            with stage(label):
                return fn(*args, **kwargs)
        return wrapper

    # wrap in place: the module attribute each caller looks up, and the submodules' forwards
    modules = [m for m in __import__("sys").modules.values()
               if getattr(m, "__name__", "").startswith("lexibench_plugins.backbones")]
    original, wrapped = render.render_views, timed("render views", render.render_views)
    for mod in modules:
        if getattr(mod, "render_views", None) is original:
            mod.render_views = wrapped
    net = getattr(model, "net", model)
    if hasattr(net, "encoder"):
        net.encoder.forward = timed("frozen image tower", net.encoder.forward)
    if hasattr(net, "transformer"):
        net.transformer.forward = timed("fusion transformer", net.transformer.forward)

    model.train()
    per_step: list[dict[str, float]] = []
    for step in range(steps + 1):  # the first step warms up and is not counted
        totals.clear()
        idx = (np.arange(batch_size) + step * batch_size) % len(samples)
        t0 = time.perf_counter()
        with stage("sample assembly + augmentation"):
            batch = make_batch(samples, idx, cfg, lang, np.random.default_rng(step))
        with stage("forward: rest (projections, heads, targets, loss)"):
            out = model(batch)
            loss, _ = model.compute_loss(batch, out)
        with stage("backward"):
            opt.zero_grad(set_to_none=True)
            loss.backward()
        with stage("optimizer step"):
            torch.nn.utils.clip_grad_norm_(model.parameters(), 5.0)
            opt.step()
        totals["step"] = time.perf_counter() - t0
        if step:
            per_step.append(dict(totals))
    labels = [k for k in per_step[0] if k != "step"]
    median = {k: float(np.median([s.get(k, 0.0) for s in per_step])) for k in labels + ["step"]}
    return {"backbone": name, "threads": threads, "batch_size": batch_size, "steps": steps,
            "step_s": round(median["step"], 4),
            "samples_per_s": round(batch_size / median["step"], 2),
            "stages": {k: {"s": round(median[k], 4), "share": round(median[k] / median["step"], 3)}
                       for k in sorted(labels, key=lambda k: -median[k])}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backbone", default="bridgevla")
    ap.add_argument("--steps", type=int, default=8)
    ap.add_argument("--batch-size", type=int, default=16)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    result = profile(args.backbone, args.steps, args.batch_size, args.threads)
    print(f"{result['backbone']}: {result['step_s']} s/step ({result['samples_per_s']} samples/s), "
          f"batch {result['batch_size']}, {result['threads']} thread(s)")
    for label, row in result["stages"].items():
        print(f"  {row['share'] * 100:5.1f}%  {row['s'] * 1000:8.1f} ms  {label}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

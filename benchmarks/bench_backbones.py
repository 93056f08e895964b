#!/usr/bin/env python
"""Training throughput and inference latency of each trainable backbone on this CPU.

For every backbone (default: all in ``plugins/backbones/registry.py``) with its default
config: training samples per second (forward + backward + AdamW step on synthetic
samples of the config's point count, SE(3) augmentation included, batch 16) and inference
milliseconds per keyframe (one observation, ``predict``). Both are reported in wall-clock
and in process CPU time: on a shared machine the wall-clock numbers depend on the load,
the CPU-time ones much less.

    nice -n 10 .venv/bin/python benchmarks/bench_backbones.py [--backbones rvt rvt2] [--steps 6] [--json out.json]

A backbone may carry config overrides, ``NAME:KEY=VALUE[,KEY=VALUE]`` (values read as YAML),
so that variants are compared in one run, e.g. ``--backbones peract peract:stem_channels=16``;
``--threads 1 2`` repeats every row at each thread count.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time


def parse_spec(spec: str) -> tuple[str, dict]:
    """``NAME[:KEY=VALUE,...]`` -> (NAME, {KEY: YAML value})."""
    import yaml

    name, _, rest = spec.partition(":")
    options = {}
    for item in filter(None, rest.split(",")):
        key, eq, value = item.partition("=")
        if not eq:
            raise SystemExit(f"bench_backbones: bad override {item!r} in {spec!r} (expected KEY=VALUE)")
        options[key.strip()] = yaml.safe_load(value)
    return name, options


def bench(spec: str, steps: int, batch_size: int, threads: int) -> dict:
    import numpy as np
    import torch

    from lexibench_plugins.backbones.registry import model_class
    from lexibench_plugins.backbones.samples import make_batch, synthetic_samples

    name, options = parse_spec(spec)
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    cls = model_class(name)
    cfg = cls.config_cls(**options)
    model = cls(cfg)
    samples = synthetic_samples(max(batch_size, 32), cfg.num_points, seed=0)
    lang = np.random.default_rng(0).normal(size=(len(samples.instructions), 384)).astype(np.float32)
    opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
    model.train()
    walls, cpus = [], []
    for step in range(steps + 1):  # the first step warms up and is not counted
        idx = np.arange(batch_size) + (step * batch_size) % len(samples)
        idx = idx % len(samples)
        w0, c0 = time.perf_counter(), time.process_time()
        batch = make_batch(samples, idx, cfg, lang, np.random.default_rng(step))
        out = model(batch)
        loss, _ = model.compute_loss(batch, out)
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step:
            walls.append(time.perf_counter() - w0)
            cpus.append(time.process_time() - c0)
    model.eval()
    iw, ic = [], []
    for i in range(steps + 1):
        batch = make_batch(samples, np.array([i % len(samples)]), cfg, lang)
        for k in [k for k in batch if k.startswith("target_")]:
            del batch[k]
        w0, c0 = time.perf_counter(), time.process_time()
        model.predict(batch)
        if i:
            iw.append(time.perf_counter() - w0)
            ic.append(time.process_time() - c0)
    return {
        "backbone": spec, "parameters": model.num_parameters(), "batch_size": batch_size, "threads": threads,
        "train_samples_per_s_wall": round(batch_size / float(np.median(walls)), 2),
        "train_samples_per_cpu_s": round(batch_size / float(np.median(cpus)), 2),
        "infer_ms_wall": round(1000 * float(np.median(iw)), 1),
        "infer_ms_cpu": round(1000 * float(np.median(ic)), 1),
    }


def main(argv=None) -> int:
    from lexibench_plugins.backbones.registry import names

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backbones", nargs="*", default=None, help=f"default: {' '.join(names())}")
    ap.add_argument("--steps", type=int, default=6)
    ap.add_argument("--batch-size", type=int, default=16)
    ap.add_argument("--threads", type=int, nargs="+", default=[1],
                    help="torch threads; several values give one row per backbone and thread count")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    rows = []
    for name in args.backbones or names():
        for threads in args.threads:
            try:
                rows.append(bench(name, args.steps, args.batch_size, threads))
            except Exception as exc:  # one backbone failing must not hide the others
                rows.append({"backbone": name, "threads": threads,
                             "error": f"{type(exc).__name__}: {exc}".splitlines()[0]})
            print(json.dumps(rows[-1]), flush=True)
    from tabulate import tabulate

    cols = ["backbone", "threads", "parameters", "train_samples_per_s_wall", "train_samples_per_cpu_s", "infer_ms_wall",
            "infer_ms_cpu", "error"]
    print(tabulate([[r.get(c, "") for c in cols] for r in rows], headers=cols))
    print(f"load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "loadavg": os.getloadavg()}, f, indent=2)
    return 0 if all("error" not in r for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())

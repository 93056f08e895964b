"""VQAA training throughput (segments/s) and peak memory on this machine.

Each configuration runs in its own subprocess so that its peak resident memory
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``) is its own; ``tracemalloc`` adds the peak of
Python-level allocations (torch tensors are allocated outside it, hence the RSS figure).
Measured: full optimizer steps (forward, backward, AdamW) on synthetic segments with the
default config (T = 24..48, 128 x 128 images), after warm-up steps.

    python benchmarks/bench_vqaa.py                   # default config: no V3A, V3A (LoRA training), V3A (frozen,
                                                      # features recomputed / kept as training does after an epoch)
    python benchmarks/bench_vqaa.py --steps 5 --threads 1 --batch-size 32
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CASES = {
    "no-v3a": {"variant": "no-v3a", "phase": "lora"},
    "v3a (visual LoRA training: L_AG + L_future)": {"variant": "default", "phase": "lora"},
    "v3a (visual encoder frozen: L_future only)": {"variant": "default", "phase": "frozen"},
    "v3a (visual encoder frozen, features kept)": {"variant": "default", "phase": "frozen-kept"},
}


def _worker(variant: str, phase: str, steps: int, warmup: int, batch_size: int, threads: int) -> dict:
    import resource
    import time
    import tracemalloc

    import torch

    torch.set_num_threads(threads)
    tracemalloc.start()
    from lexibench_plugins.lexicon.vqaa.config import make_variant
    from lexibench_plugins.lexicon.vqaa.model import VQAA
    from lexibench_plugins.lexicon.vqaa.synthetic import SyntheticSegments
    from lexibench_plugins.lexicon.vqaa.train import FrozenVisualFeatures, batch_indices, batches, build_optimizer

    cfg = make_variant(variant, batch_size=batch_size)
    torch.manual_seed(0)
    model = VQAA(cfg).train()
    opt, _ = build_optimizer(model, cfg)
    frozen = phase.startswith("frozen")
    if model.visual is not None and frozen:
        model.visual.set_trainable(False)
    ds = SyntheticSegments(n=max(4 * batch_size, 128), images=cfg.use_v3a, image_size=cfg.image_size)
    it = batches(ds, batch_size, seed=0)
    if phase == "frozen-kept":  # every segment's features already kept: the steady state after one epoch
        kept = FrozenVisualFeatures(model, ds)
        for idx, _ in zip(batch_indices(len(ds), batch_size, seed=1), range(len(ds) // batch_size)):
            kept.batch(idx)
        it = (kept.batch(idx) for idx in batch_indices(len(ds), batch_size, seed=0))
    lam_ag = 0.0 if frozen else cfg.lambda_ag

    def step():
        b = next(it)
        loss = model(b, lambda_ag=lam_ag, lambda_future=cfg.lambda_future, train_visual=not frozen)["L_VQAA"]
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    for _ in range(warmup):
        step()
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        step()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    _, py_peak = tracemalloc.get_traced_memory()
    return {"variant": variant, "phase": phase, "threads": threads, "batch_size": batch_size, "steps": steps,
            "s_per_step": round(wall / steps, 3), "segments_per_s": round(steps * batch_size / wall, 2),
            # CPU seconds of this process: what the step costs when the cores are not shared
            "cpu_s_per_step": round(cpu / steps, 3), "segments_per_cpu_s": round(steps * batch_size / cpu, 2),
            "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            "tracemalloc_peak_mib": round(py_peak / 2**20, 1),
            "trainable_params": sum(p.numel() for p in model.parameters() if p.requires_grad),
            "params": sum(p.numel() for p in model.parameters())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--batch-size", type=int, default=32)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--worker", nargs=2, metavar=("VARIANT", "PHASE"), help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        print(json.dumps(_worker(*a.worker, a.steps, a.warmup, a.batch_size, a.threads)))
        return
    rows = []
    for name, case in CASES.items():
        cmd = [sys.executable, __file__, "--worker", case["variant"], case["phase"], "--steps", str(a.steps),
               "--warmup", str(a.warmup), "--batch-size", str(a.batch_size), "--threads", str(a.threads)]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
        rows.append({"case": name, **json.loads(proc.stdout.strip().splitlines()[-1])})
    if a.json:
        print(json.dumps(rows, indent=2))
        return
    from tabulate import tabulate

    print(tabulate([[r["case"], r["s_per_step"], r["segments_per_s"], r["cpu_s_per_step"], r["segments_per_cpu_s"],
                     r["peak_rss_mib"], r["tracemalloc_peak_mib"],
                     f"{r['trainable_params'] / 1e6:.2f}M / {r['params'] / 1e6:.2f}M"] for r in rows],
                   headers=["config (default sizes)", "s/step", "segments/s", "CPU s/step", "segments/CPU-s",
                            "peak RSS MiB", "py peak MiB",
                            "trainable / all params"]))
    print(f"batch {a.batch_size}, {a.steps} timed steps after {a.warmup} warm-up, torch threads {a.threads}")


if __name__ == "__main__":
    main()

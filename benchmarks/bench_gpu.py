#!/usr/bin/env python
"""Episodes per second of the ManiSkill backend on one GPU: 1 env vs N sub-scenes in lockstep.

Runs the same episodes (one task, the ``random`` backbone, seeds 0..E-1) twice through
lexibench's own runner, each in a fresh child process (one GPU-simulated env per process):

- ``serial``: ``sim_backend=gpu, num_envs=1``, :func:`lexibench.runner.run_episode` one episode
  after the other;
- ``batched``: ``sim_backend=gpu, num_envs=N``, :func:`lexibench.runner.run_episode_batch` on
  groups of N episodes (plugins/maniskill/batched.py).

Building the env and one warm-up reset are timed apart (``build_s``) and left out of the
episodes-per-second figure. Prints both rates and their ratio, and writes everything to a
JSON file (atomically). Refuses in one line, exit status 2, where CUDA is not available.

Usage (about 1-3 minutes on one H100 with the defaults)::

    .venv/bin/python benchmarks/bench_gpu.py --task PickCube-v1 --num-envs 8 --episodes 16 \\
        --out bench_gpu.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--task", default="PickCube-v1", help="sim_task of the task library (default PickCube-v1)")
    p.add_argument("--num-envs", type=int, default=8, help="sub-scenes of the batched run (default 8)")
    p.add_argument("--episodes", type=int, default=16, help="episodes per configuration (default 16)")
    p.add_argument("--max-keyframes", type=int, default=4, help="keyframe budget per episode (default 4)")
    p.add_argument("--image-size", type=int, default=128, help="camera resolution (default 128)")
    p.add_argument("--cameras", default="front,wrist", help="comma-separated cameras (default front,wrist)")
    p.add_argument("--rrt-planning-time", type=float, default=0.5, help="RRTConnect time limit, s (default 0.5)")
    p.add_argument("--timeout-s", type=float, default=240.0, help="limit per configuration, s (default 240)")
    p.add_argument("--out", default="bench_gpu.json", help="JSON results file (default bench_gpu.json)")
    p.add_argument("--mode", choices=("serial", "batched"), help=argparse.SUPPRESS)  # the child processes
    return p


def _fail(message: str) -> None:
    print(f"bench_gpu: {message}", file=sys.stderr)
    sys.exit(2)


def _child(args: argparse.Namespace) -> dict:
    """One configuration, in this process: build, warm up, then time the episodes."""
    import torch

    torch.set_num_threads(1)
    from lexibench.interfaces import TaskSpec
    from lexibench.protocol import EpisodeKey
    from lexibench.runner import run_episode, run_episode_batch
    from lexibench_plugins.maniskill.batched import PerEpisodeBatch
    from lexibench_plugins.maniskill.random_policy import RandomPolicy
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    n = args.num_envs if args.mode == "batched" else 1
    sim = ManiSkillSimulator(sim_backend="gpu", num_envs=n, image_size=args.image_size,
                             cameras=tuple(c for c in args.cameras.split(",") if c),
                             rrt_planning_time=args.rrt_planning_time)
    task = TaskSpec(name=args.task, sim_task=args.task, split="seen", max_keyframes=args.max_keyframes)
    keys = [EpisodeKey(args.task, 0, e) for e in range(args.episodes)]
    seeds = list(range(args.episodes))
    try:
        t0 = time.perf_counter()
        if n > 1:
            if sim.batch_capacity(task) < n:
                raise SystemExit(f"bench_gpu: task {args.task} is not batchable (batch_capacity 1)")
            sim.reset_batch(task, seeds[:n], [""] * n)
        else:
            sim.reset(task, seeds[0], "")
        build_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        if n > 1:
            policy = PerEpisodeBatch(RandomPolicy)
            records = []
            for i in range(0, len(keys), n):
                records += run_episode_batch(sim, policy, task, keys[i:i + n], seeds[i:i + n], "random")
        else:
            policy = RandomPolicy()
            records = [run_episode(sim, policy, task, k, s, "random") for k, s in zip(keys, seeds)]
        wall = time.perf_counter() - t0
    finally:
        sim.close()
    errors = [r.get("error") for r in records if r.get("error")]
    reasons: dict[str, int] = {}
    for r in records:
        reasons[str(r["reason"])] = reasons.get(str(r["reason"]), 0) + 1
    return {
        "mode": args.mode, "num_envs": n, "episodes": len(records), "build_s": round(build_s, 3),
        "wall_s": round(wall, 3), "episodes_per_s": round(len(records) / wall, 4),
        "keyframes": sum(r["keyframes"] for r in records), "sim_steps": sum(r["sim_steps"] for r in records),
        "successes": sum(bool(r["success"]) for r in records), "reasons": reasons,
        "n_errors": len(errors), "errors": errors[:3],
        "sim_time_s": round(sum(r["sim_time_s"] for r in records), 3),
        "policy_time_s": round(sum(r["policy_time_s"] for r in records), 3),
    }


def _run_child(args: argparse.Namespace, mode: str) -> dict:
    cmd = [sys.executable, __file__, "--mode", mode, "--task", args.task, "--num-envs", str(args.num_envs),
           "--episodes", str(args.episodes), "--max-keyframes", str(args.max_keyframes),
           "--image-size", str(args.image_size), "--cameras", args.cameras,
           "--rrt-planning-time", str(args.rrt_planning_time)]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout_s)
    except subprocess.TimeoutExpired:
        _fail(f"the {mode} configuration ran past --timeout-s {args.timeout_s:g}")
    if proc.returncode != 0:
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["(no output)"]
        _fail(f"the {mode} configuration failed (exit {proc.returncode}): {tail[0]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    args = _parser().parse_args(argv)
    if args.num_envs < 2 or args.episodes < 1 or args.max_keyframes < 1:
        _fail("--num-envs must be >= 2, --episodes and --max-keyframes >= 1")
    try:
        import torch
    except ImportError:
        _fail("torch is not installed")
    if not torch.cuda.is_available():
        _fail("the batched GPU path needs CUDA, which is not available here; run this on a GPU machine")
    if args.mode:
        print(json.dumps(_child(args)))
        return
    import mani_skill

    serial = _run_child(args, "serial")
    batched = _run_child(args, "batched")
    result = {
        "task": args.task, "num_envs": args.num_envs, "episodes": args.episodes,
        "max_keyframes": args.max_keyframes, "image_size": args.image_size, "cameras": args.cameras.split(","),
        "device": torch.cuda.get_device_name(0), "mani_skill": getattr(mani_skill, "__version__", "?"),
        "torch": torch.__version__, "serial": serial, "batched": batched,
        "ratio_episodes_per_s": round(batched["episodes_per_s"] / serial["episodes_per_s"], 3),
        "command": " ".join([Path(sys.argv[0]).name, *(argv if argv is not None else sys.argv[1:])]),
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.")
    with os.fdopen(fd, "w") as f:
        json.dump(result, f, indent=2)
    os.replace(tmp, out)
    print(f"{'config':<10}{'envs':>6}{'episodes':>10}{'wall s':>10}{'ep/s':>10}{'ratio':>8}")
    for r in (serial, batched):
        ratio = r["episodes_per_s"] / serial["episodes_per_s"]
        print(f"{r['mode']:<10}{r['num_envs']:>6}{r['episodes']:>10}{r['wall_s']:>10.2f}"
              f"{r['episodes_per_s']:>10.3f}{ratio:>8.2f}")
    for r in (serial, batched):
        if r["n_errors"]:
            print(f"{r['mode']}: {r['n_errors']} episodes failed with errors, first: {r['errors'][0]}")
    print(f"results: {out}")


if __name__ == "__main__":
    main()

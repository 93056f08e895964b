"""What the simulator's ``fresh_scene`` reset costs, per task.

``fresh_scene`` (the default) rebuilds a task's scene at every reset (ManiSkill's
``reconfigure``) so that an episode does not depend on the episodes run before it in the
same env. For each task this times ``ManiSkillSimulator.reset`` (which includes rendering
the reset observation and the point cloud) with and without it, on the same env seeds,
and reports the medians, the extra seconds per episode, and the resident memory the
process gained over the fresh resets (a leak would show here).

Usage::

    python benchmarks/bench_fresh_scene.py --suite seen --resets 5
    python benchmarks/bench_fresh_scene.py --tasks open_drawer,stack_blocks
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import time

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")


def rss_mb() -> float:
    """The process's current resident memory in MB (Linux /proc)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * resource.getpagesize() / 1e6


def time_resets(sim, spec, seeds) -> list[float]:
    out = []
    for seed in seeds:
        t = time.perf_counter()
        sim.reset(spec, seed, "")
        out.append(time.perf_counter() - t)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--suite", default="seen", help="suite whose tasks to time (default: seen)")
    parser.add_argument("--tasks", default="", help="comma-separated subset of the suite's tasks")
    parser.add_argument("--resets", type=int, default=5, help="timed resets per task and mode")
    args = parser.parse_args(argv)
    if args.resets < 1:
        parser.error("--resets must be at least 1")

    from lexibench.suite import resolve_suite
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    suite = resolve_suite(args.suite)
    tasks = [t for t in suite.tasks if not args.tasks or t.name in args.tasks.split(",")]
    if not tasks:
        print(f"no task of suite {args.suite!r} matches {args.tasks!r}", file=sys.stderr)
        return 2
    seeds = [1000 + i for i in range(args.resets)]
    print(f"{'task':34s} {'plain s':>8s} {'fresh s':>8s} {'extra s':>8s} {'RSS +MB':>8s}")
    extras = []
    for spec in tasks:
        row = {}
        for fresh in (False, True):
            sim = ManiSkillSimulator(sim_backend="cpu", fresh_scene=fresh, **suite.simulator_options)
            try:
                sim.reset(spec, seeds[0], "")  # builds the env: not timed
                before = rss_mb()
                row[fresh] = statistics.median(time_resets(sim, spec, seeds))
                row["rss", fresh] = rss_mb() - before
            finally:
                sim.close()
        extras.append(row[True] - row[False])
        print(f"{spec.name:34s} {row[False]:8.3f} {row[True]:8.3f} {extras[-1]:8.3f} {row['rss', True]:8.1f}")
    print(f"median extra seconds per episode over {len(tasks)} tasks: {statistics.median(extras):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Episodes per second for the serial executor, the process pool and Ray, as ratios against serial.

All three run the same plan (same suite, seeds, episodes) into fresh run directories in
one invocation. Reported: wall time including start-up (building simulators and policies,
starting Ray), and the steady-state rate measured from the first to the last finished
episode, which is what a long evaluation sees.

    python benchmarks/bench_executors.py --suite smoke --backbone expert --episodes 4
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suite", default="smoke")
    ap.add_argument("--backbone", default="expert")
    ap.add_argument("--episodes", type=int, default=4, help="episodes per task and seed")
    ap.add_argument("--seeds", default="0")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--only", default="serial,pool,ray", help="comma-separated subset of serial,pool,ray")
    args = ap.parse_args()

    from lexibench.evaluate import evaluate
    from lexibench.executors import make_executor
    from lexibench.protocol import ArmConfig, RunConfig
    from lexibench.suite import resolve_suite

    suite = resolve_suite(args.suite)
    config = RunConfig(suite=suite, seeds=tuple(int(s) for s in args.seeds.split(",")), episodes=args.episodes,
                       arms=[ArmConfig(args.backbone, args.backbone)], simulator=suite.simulator,
                       simulator_options=suite.simulator_options)
    n = len(config.plan())
    setups = {"serial": (1, "local"), "pool": (args.workers, "local"), "ray": (args.workers, "ray")}
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.only.split(","):
            workers, kind = setups[name]
            stamps: list[float] = []
            t0 = time.perf_counter()
            evaluate(config, Path(tmp) / name, workers=workers, show_progress=False,
                     executor=make_executor(workers, kind), on_record=lambda r: stamps.append(time.perf_counter()))
            wall = time.perf_counter() - t0
            steady = (len(stamps) - 1) / (stamps[-1] - stamps[0]) if len(stamps) > 1 else float("nan")
            rows.append((name, workers, wall, n / wall, steady))
    base_wall, base_steady = rows[0][3], rows[0][4]
    print(f"suite={args.suite} backbone={args.backbone} episodes={n}")
    print(f"{'executor':<8} {'workers':>7} {'wall s':>8} {'ep/s (wall)':>12} {'x serial':>9} "
          f"{'ep/s (steady)':>14} {'x serial':>9}")
    for name, workers, wall, rate, steady in rows:
        print(f"{name:<8} {workers:>7} {wall:>8.1f} {rate:>12.3f} {rate / base_wall:>9.2f} "
              f"{steady:>14.3f} {steady / base_steady:>9.2f}")


if __name__ == "__main__":
    main()

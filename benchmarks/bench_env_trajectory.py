"""What recording the episode in ManiSkill's trajectory format costs demo collection.

``lexibench demos collect`` runs the simulator with ``record_env_trajectory`` so that the
demo files hold every control step's action and the env state around it (what ManiSkill's
replay reads). For each task this runs the same expert episodes (same env seeds) with and
without it, in one process, and reports the seconds per control step of each and the ratio.

Usage::

    python benchmarks/bench_env_trajectory.py --tasks turn_tap,put_item_in_drawer --episodes 2
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")


def run(sim, spec, seeds) -> tuple[float, int]:
    """Wall seconds and control steps of the expert on ``seeds``."""
    from lexibench_plugins.maniskill.experts.runner import run_expert_episode

    t, steps = 0.0, 0
    for seed in seeds:
        t0 = time.perf_counter()
        ep = run_expert_episode(sim, spec, seed, max_keyframes=spec.max_keyframes)
        t += time.perf_counter() - t0
        steps += ep.sim_steps
    return t, steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default="seen")
    ap.add_argument("--tasks", default="turn_tap,put_item_in_drawer")
    ap.add_argument("--episodes", type=int, default=2)
    args = ap.parse_args()

    from lexibench.suite import resolve_suite
    from lexibench_plugins.maniskill.demos import demo_env_seed
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator

    suite = resolve_suite(args.suite)
    options = {**suite.simulator_options, "point_cloud": False}
    sims = {False: ManiSkillSimulator(**options), True: ManiSkillSimulator(**options, record_env_trajectory=True)}
    print(f"{'task':<22} {'steps':>6} {'off ms/step':>12} {'on ms/step':>11} {'on/off':>7}")
    ratios = []
    for name in args.tasks.split(","):
        spec = suite.task(name)
        seeds = [demo_env_seed(suite.name, name, i) for i in range(args.episodes)]
        run(sims[False], spec, seeds[:1])  # warm both envs up (build, first reset)
        run(sims[True], spec, seeds[:1])
        (off, steps), (on, _) = run(sims[False], spec, seeds), run(sims[True], spec, seeds)
        ratios.append(on / off)
        print(f"{name:<22} {steps:>6} {1e3 * off / steps:>12.2f} {1e3 * on / steps:>11.2f} {on / off:>7.2f}")
    print(f"median on/off: {statistics.median(ratios):.2f}")


if __name__ == "__main__":
    main()

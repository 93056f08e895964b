"""Harness overhead per episode: `lexibench`'s serial executor against a bare loop.

Both make the same simulator and policy calls on the same episodes (same env seeds);
the harness adds planning, record building, JSON appends to episodes.jsonl, the
manifest and resume bookkeeping. Reported: seconds per episode for each, the
difference (the harness's own cost) and the ratio, measured in one process, in
alternating rounds so that drift affects both alike.

    python benchmarks/bench_harness.py                      # test double (cheapest sim: worst case)
    python benchmarks/bench_harness.py --suite smoke --backbone expert --episodes 2   # real ManiSkill
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _testdouble_registry():
    sys.path.insert(0, str(ROOT / "tests" / "fixtures" / "testdouble"))
    import lexibench_testdouble as td
    from lexibench.plugins import Registry, load_plugin_manager
    import os

    os.environ["LEXIBENCH_PLUGINS"] = ""
    return Registry(*load_plugin_manager(extra_plugins=[("testdouble", td)])[:2])


def _suite(name: str | None, episodes: int):
    from lexibench.suite import parse_suite, resolve_suite

    if name:
        return resolve_suite(name)
    return parse_suite({"name": "bench", "simulator": "testdouble", "episodes": episodes, "seeds": [0], "tasks": [
        {"name": "reach", "sim_task": "Reach-v0", "split": "seen", "instruction": "reach the point",
         "max_keyframes": 5},
        {"name": "grasp", "sim_task": "Grasp-v0", "split": "unseen", "instruction": "grasp the point",
         "max_keyframes": 5}]}, "<bench>")


def bare_loop(worker, config) -> float:
    """The same calls as the runner, with nothing around them."""
    from lexibench.interfaces import EpisodeContext, ExecutionStatus

    t0 = time.perf_counter()
    for arm in config.arms:
        policy = worker.policies[arm.name]
        for key in config.plan():
            task = worker.tasks[key.task]
            env_seed = config.env_seed(key)
            obs = worker.sim.reset(task, env_seed, task.instruction)
            policy.reset(EpisodeContext(task, task.instruction, env_seed, str(key), task.max_keyframes,
                                        worker.sim if policy.privileged else None))
            for _ in range(task.max_keyframes):
                res = worker.sim.step(policy.act(obs))
                if res.success or res.status == ExecutionStatus.UNREACHABLE:
                    break
                obs = res.observation
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--suite", help="a suite name (default: the built-in test double)")
    ap.add_argument("--backbone", default="oracle")
    ap.add_argument("--episodes", type=int, default=200, help="episodes per task")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()

    from lexibench.evaluate import evaluate
    from lexibench.executors import EpisodeWorker, SerialExecutor
    from lexibench.plugins import get_registry
    from lexibench.protocol import ArmConfig, RunConfig

    registry = _testdouble_registry() if not args.suite else get_registry()
    suite = _suite(args.suite, args.episodes)
    config = RunConfig(suite=suite, seeds=suite.seeds[:1], episodes=args.episodes,
                       arms=[ArmConfig(args.backbone, args.backbone)], simulator=suite.simulator,
                       simulator_options=suite.simulator_options)
    n = len(config.plan())
    worker = EpisodeWorker(config, registry)

    class ReuseWorker(SerialExecutor):
        # the harness run reuses the already-built worker so both sides pay the same build cost (none)
        def start(self, cfg, n_items):
            self.worker = worker

        def shutdown(self):
            pass

    bare_loop(worker, config)  # warm-up, untimed: simulators build their scenes lazily on first reset
    bare, harness = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            bare.append(bare_loop(worker, config) / n)
            t0 = time.perf_counter()
            evaluate(config, Path(tmp) / f"run{r}", show_progress=False, executor=ReuseWorker(), registry=registry)
            harness.append((time.perf_counter() - t0) / n)
    worker.close()
    b, h = statistics.median(bare), statistics.median(harness)
    print(f"simulator={suite.simulator} backbone={args.backbone} episodes/round={n} rounds={args.rounds}")
    print(f"bare loop     : {b * 1e3:9.3f} ms/episode")
    print(f"lexibench run : {h * 1e3:9.3f} ms/episode")
    print(f"overhead      : {(h - b) * 1e3:9.3f} ms/episode   ratio harness/bare = {h / b:.3f}")


if __name__ == "__main__":
    main()

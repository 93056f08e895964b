"""Benchmark the ManiSkill simulator plugin against a bare ManiSkill loop.

For one task it runs the task's scripted expert (or, without one, the random policy)
through ``ManiSkillSimulator`` for a few seeds and reports:

- seconds per keyframe (planning + execution), split into planning and execution;
- seconds per observation (rendering every camera, images to numpy, point cloud);
- env (control) steps per second while executing keyframes;
- the harness's episode time against a bare ManiSkill loop doing the same number of
  physics steps (``gym.make`` with ``obs_mode="none"`` and ``reward_mode="none"``, as the
  harness steps, holding the arm's pose), as a ratio.

Usage::

    python benchmarks/bench_maniskill.py PickCube-v1 --episodes 5
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

os.environ.setdefault("MS_SKIP_ASSET_DOWNLOAD_PROMPT", "1")

import numpy as np  # noqa: E402


def run_harness(sim_task: str, episodes: int, seed0: int, sim_options: dict) -> dict:
    """Episodes through the simulator plugin; per-episode timings and step counts."""
    from lexibench.interfaces import EpisodeContext, TaskSpec
    from lexibench_plugins.maniskill.random_policy import RandomPolicy
    from lexibench_plugins.maniskill.simulator import ManiSkillSimulator
    from lexibench_plugins.maniskill.tasks import get_task

    ms_task = get_task(sim_task)
    spec = TaskSpec(name=sim_task, sim_task=sim_task, split="seen", instruction=ms_task.instruction)
    sim = ManiSkillSimulator(**sim_options)
    t = time.perf_counter()
    sim.check()
    sim.reset(spec, seed0, ms_task.instruction)  # builds the env: not part of any episode
    build_s = time.perf_counter() - t
    rows = []
    for ep in range(episodes):
        seed = seed0 + ep
        t_ep = time.perf_counter()
        t = time.perf_counter()
        obs = sim.reset(spec, seed, ms_task.instruction)
        reset_s = time.perf_counter() - t
        plan, execute, observe, steps, keyframes, success = [], [], [], 0, 0, False
        if ms_task.expert is not None:
            actions = (kf.action for kf in ms_task.expert(sim))
        else:
            policy = RandomPolicy()
            policy.reset(EpisodeContext(spec, "", seed, str(seed), 25))
            actions = (policy.act(obs) for _ in range(5))
        for action in actions:
            result = sim.step(action)
            plan.append(result.info["plan_time_s"])
            execute.append(result.info["exec_time_s"])
            observe.append(result.info["observe_time_s"])
            steps += result.sim_steps
            keyframes += 1
            success = result.success
        rows.append(dict(seed=seed, episode_s=time.perf_counter() - t_ep, reset_s=reset_s, plan=plan,
                         execute=execute, observe=observe, steps=steps, keyframes=keyframes, success=success))
    sim.close()
    return {"build_s": build_s, "episodes": rows, "env_id": ms_task.env_id,
            "expert": ms_task.expert is not None}


def run_bare(env_id: str, rows: list[dict], seed0: int) -> list[float]:
    """Bare ManiSkill: reset and the same number of physics steps per episode, no rendering."""
    import gymnasium as gym
    import mani_skill.envs  # noqa: F401

    env = gym.make(env_id, obs_mode="none", reward_mode="none", control_mode="pd_joint_pos", sim_backend="cpu",
                   render_backend="cpu", robot_uids="panda")
    env.reset(seed=seed0)
    times = []
    for row in rows:
        t = time.perf_counter()
        env.reset(seed=row["seed"])
        hold = np.hstack([env.unwrapped.agent.robot.get_qpos()[0, :7].numpy(), 1.0])
        for _ in range(row["steps"]):
            env.step(hold)
        times.append(time.perf_counter() - t)
    env.close()
    return times


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print a table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task", nargs="?", default="PickCube-v1", help="sim_task of a registered MSTask")
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--image-size", type=int, default=128)
    parser.add_argument("--cameras", default="front,wrist")
    parser.add_argument("--sim-backend", default="cpu", choices=["cpu", "gpu", "auto"])
    args = parser.parse_args(argv)

    opts = dict(image_size=args.image_size, cameras=tuple(args.cameras.split(",")), sim_backend=args.sim_backend)
    res = run_harness(args.task, args.episodes, args.seed, opts)
    rows = res["episodes"]
    bare = run_bare(res["env_id"], rows, args.seed)

    def flat(key):
        return [v for r in rows for v in r[key]]

    kf_s = [p + e for p, e in zip(flat("plan"), flat("execute"))]
    steps = sum(r["steps"] for r in rows)
    exec_s = sum(flat("execute"))
    harness_ep = [r["episode_s"] for r in rows]
    ratio = sum(harness_ep) / max(sum(bare), 1e-9)
    mean = statistics.fmean
    table = [
        ("task", f"{args.task} ({res['env_id']})"),
        ("policy", "scripted expert" if res["expert"] else "random"),
        ("episodes / keyframes / env steps", f"{len(rows)} / {len(kf_s)} / {steps}"),
        ("success", f"{sum(r['success'] for r in rows)}/{len(rows)}"),
        ("cameras", f"{','.join(opts['cameras'])} @ {args.image_size}px"),
        ("env build (first reset), s", f"{res['build_s']:.2f}"),
        ("s / keyframe (plan + execute)", f"{mean(kf_s):.4f}"),
        ("  planning, s / keyframe", f"{mean(flat('plan')):.4f}"),
        ("  execution, s / keyframe", f"{mean(flat('execute')):.4f}"),
        ("s / observation (render + cloud)", f"{mean(flat('observe')):.4f}"),
        ("env steps / s (executing)", f"{steps / max(exec_s, 1e-9):.0f}"),
        ("harness episode, s", f"{mean(harness_ep):.3f}"),
        ("bare ManiSkill loop, same steps, s", f"{mean(bare):.3f}"),
        ("ratio harness / bare", f"{ratio:.2f}"),
    ]
    width = max(len(k) for k, _ in table)
    for k, v in table:
        print(f"{k:<{width}}  {v}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""One episode: reset, then up to ``max_keyframes`` policy calls, each executed by the simulator.

Success comes only from the simulator's task predicate. Every way an episode can go
wrong ends as a failure record with a reason, never as an exception out of here:

- ``timeout``: the keyframe budget was used up without success;
- ``execution_failed``: the motion planner could not reach a predicted pose (PerAct's
  protocol ends the episode there, as RLBench's invalid-action error does);
- ``policy_error`` / ``simulator_error``: the policy or the simulator raised; the record
  keeps the traceback.
"""

from __future__ import annotations

import time
import traceback
from typing import Any

from .interfaces import EpisodeContext, ExecutionStatus, Policy, Simulator, TaskSpec
from .protocol import EpisodeKey, variation_index

REASONS = ("success", "timeout", "execution_failed", "policy_error", "simulator_error", "worker_crashed")


def _jsonable(value: Any) -> Any:
    """Best-effort conversion of policy/simulator info to JSON-serialisable data."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if hasattr(value, "tolist"):
        return value.tolist()
    if hasattr(value, "value"):  # enums
        return value.value
    return str(value)


def run_episode(sim: Simulator, policy: Policy, task: TaskSpec, key: EpisodeKey, env_seed: int,
                arm: str) -> dict[str, Any]:
    """Run one episode and return its record (see :mod:`lexibench.store` for the fields)."""
    start = time.perf_counter()
    variation = variation_index(env_seed, 1 + len(task.variations))
    instruction = task.instruction_for(variation)
    record: dict[str, Any] = {
        "arm": arm, "key": str(key), "task": key.task, "seed": key.seed, "episode": key.episode,
        "split": task.split, "env_seed": env_seed, "variation": variation,
        "success": False, "reason": None, "keyframes": 0, "sim_steps": 0,
    }
    steps: list[dict[str, Any]] = []
    t_policy = t_sim = 0.0
    stage = "simulator"
    try:
        t0 = time.perf_counter()
        obs = sim.reset(task, env_seed, instruction)
        # a simulator may fill the instruction's placeholders from the scene's variation
        instruction = obs.instruction or instruction
        record["instruction"] = instruction
        stage = "policy"
        policy.reset(EpisodeContext(
            task=task, instruction=instruction, env_seed=env_seed, episode_key=str(key),
            max_keyframes=task.max_keyframes, simulator=sim if policy.privileged else None,
        ))
        t_sim += time.perf_counter() - t0
        for _ in range(task.max_keyframes):
            stage = "policy"
            t0 = time.perf_counter()
            action = policy.act(obs)
            t1 = time.perf_counter()
            stage = "simulator"
            result = sim.step(action)
            t2 = time.perf_counter()
            t_policy += t1 - t0
            t_sim += t2 - t1
            record["keyframes"] += 1
            record["sim_steps"] += int(result.sim_steps)
            step = {"status": ExecutionStatus(result.status).value}
            if action.info:
                step["info"] = _jsonable(action.info)
            if result.info:
                step["sim"] = _jsonable(result.info)
            steps.append(step)
            if result.success:
                record["success"], record["reason"] = True, "success"
                break
            if result.status == ExecutionStatus.UNREACHABLE:
                record["reason"] = "execution_failed"
                break
            obs = result.observation
        else:
            record["reason"] = "timeout"
    except Exception as exc:  # one bad episode must never stop the run
        record["reason"] = f"{stage}_error"
        record["error"] = f"{type(exc).__name__}: {exc}"
        record["traceback"] = traceback.format_exc()
    record["steps"] = steps
    record["wall_time_s"] = round(time.perf_counter() - start, 6)
    record["policy_time_s"] = round(t_policy, 6)
    record["sim_time_s"] = round(t_sim, 6)
    return record

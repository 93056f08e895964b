"""One episode: reset, then up to ``max_keyframes`` policy calls, each executed by the simulator.

Success comes only from the simulator's task predicate. Every way an episode can go
wrong ends as a failure record with a reason, never as an exception out of here:

- ``timeout``: the keyframe budget was used up without success;
- ``execution_failed``: the motion planner could not reach a predicted pose (PerAct's
  protocol ends the episode there, as RLBench's invalid-action error does);
- ``policy_error`` / ``simulator_error``: the policy or the simulator raised (a policy's
  ``act`` that returns something other than a :class:`KeyframeAction`, or one with a
  non-finite pose, is a ``policy_error`` too); the record keeps the traceback;
- ``wall_timeout``: the episode ran past its wall-clock limit (``--episode-timeout``); the
  record names the stage (policy or simulator) it was stuck in.

The wall-clock limit is a ``SIGALRM`` timer, so it interrupts Python code (a policy stuck
in a loop or a wait) on the thread that runs the episode, which must be a process's main
thread. Code that never returns to the interpreter (a deadlock in native code) is not
interrupted here; the process-pool executor kills such a worker from the driver
(:mod:`lexibench.executors`).

:func:`run_episode_batch` runs several episodes of one task side by side on a simulator
with batched scenes; each episode's record is the one :func:`run_episode` would write.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
import traceback
from typing import Any, Iterator, Sequence

from . import thirdparty
from .interfaces import (EpisodeContext, ExecutionStatus, context_for, KeyframeAction, Observation, Policy, Simulator,
                         StepResult, TaskSpec)
from .protocol import EpisodeKey, variation_index

REASONS = ("success", "timeout", "execution_failed", "policy_error", "simulator_error", "wall_timeout",
           "worker_crashed")


class EpisodeTimeLimit(BaseException):
    """Raised into an episode that ran past its wall-clock limit.

    A ``BaseException``, so a policy's own ``except Exception`` cannot swallow it.
    """


@contextlib.contextmanager
def wall_clock_limit(seconds: float | None) -> Iterator[None]:
    """Raise :class:`EpisodeTimeLimit` in the block after ``seconds`` of wall clock.

    Not armed without a limit, off a main thread (Ray actors, threads), or where the
    platform has no interval timer.
    """
    armed = bool(seconds) and threading.current_thread() is threading.main_thread() and hasattr(signal, "setitimer")
    if not armed:
        yield
        return

    def _expired(signum, frame):
        raise EpisodeTimeLimit(f"ran past the episode time limit of {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, _expired)
    signal.setitimer(signal.ITIMER_REAL, float(seconds))
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


def _logged(call: Any) -> tuple[Any, dict | None]:
    """``call()`` and the third-party log lines it produced (:func:`lexibench.thirdparty.take`);
    lines logged before it (the policy's) are dropped."""
    thirdparty.take()
    out = call()
    return out, thirdparty.take()


def checked_action(action: Any) -> KeyframeAction:
    """``action`` if it is a :class:`KeyframeAction`; a ``TypeError`` (the policy's) otherwise."""
    if not isinstance(action, KeyframeAction):
        raise TypeError(f"the policy's act() returned {type(action).__name__}, not a KeyframeAction")
    return action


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


class _Episode:
    """The bookkeeping of one episode: its record, its steps and its timings."""

    def __init__(self, task: TaskSpec, key: EpisodeKey, env_seed: int, arm: str):
        self.start = time.perf_counter()
        self.task, self.key, self.env_seed = task, key, env_seed
        self.variation = variation_index(env_seed, 1 + len(task.variations))
        self.instruction = task.instruction_for(self.variation)
        self.record: dict[str, Any] = {
            "arm": arm, "key": str(key), "task": key.task, "seed": key.seed, "episode": key.episode,
            "split": task.split, "env_seed": env_seed, "variation": self.variation,
            "success": False, "reason": None, "keyframes": 0, "sim_steps": 0,
        }
        self.steps: list[dict[str, Any]] = []
        self.t_policy = self.t_sim = 0.0
        self.done = False
        self.obs: Observation | None = None

    def begin(self, obs: Observation, policy: Policy, sim: Simulator) -> EpisodeContext:
        """After reset: a simulator may fill the instruction's placeholders from the scene."""
        self.obs = obs
        self.instruction = obs.instruction or self.instruction
        self.record["instruction"] = self.instruction
        return context_for(policy, EpisodeContext(
            task=self.task, instruction=self.instruction, env_seed=self.env_seed, episode_key=str(self.key),
            max_keyframes=self.task.max_keyframes, simulator=sim))

    def step(self, action: KeyframeAction, result: StepResult) -> None:
        """Record one executed keyframe; ends the episode on success or an unreachable pose."""
        self.record["keyframes"] += 1
        self.record["sim_steps"] += int(result.sim_steps)
        step = {"status": ExecutionStatus(result.status).value}
        if action.info:
            step["info"] = _jsonable(action.info)
        if result.info:
            step["sim"] = _jsonable(result.info)
        self.steps.append(step)
        if result.success:
            self.record["success"], self.record["reason"] = True, "success"
            self.done = True
        elif result.status == ExecutionStatus.UNREACHABLE:
            self.record["reason"], self.done = "execution_failed", True
        elif self.record["keyframes"] >= self.task.max_keyframes:
            self.record["reason"], self.done = "timeout", True
        self.obs = result.observation

    def fail(self, stage: str, exc: BaseException) -> None:
        """The policy or the simulator raised (or ran out of time): a failure with its traceback."""
        self.record["success"] = False
        if isinstance(exc, EpisodeTimeLimit):
            self.record["reason"] = "wall_timeout"
            self.record["stage"] = stage
        else:
            self.record["reason"] = f"{stage}_error"
        self.record["error"] = f"{type(exc).__name__}: {exc}"
        self.record["traceback"] = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        self.done = True

    def finish(self) -> dict[str, Any]:
        """The finished record, with timings."""
        self.record["steps"] = self.steps
        self.record["wall_time_s"] = round(time.perf_counter() - self.start, 6)
        self.record["policy_time_s"] = round(self.t_policy, 6)
        self.record["sim_time_s"] = round(self.t_sim, 6)
        return self.record


def run_episode(sim: Simulator, policy: Policy, task: TaskSpec, key: EpisodeKey, env_seed: int,
                arm: str, recorder: Any = None, time_limit_s: float | None = None) -> dict[str, Any]:
    """Run one episode and return its record (see :mod:`lexibench.store` for the fields).

    ``recorder`` (a :class:`lexibench.video.EpisodeRecorder`, only for recorded episodes)
    is told about the reset and every keyframe; its rendering time counts as sim time.
    ``time_limit_s`` bounds the episode's wall clock (:func:`wall_clock_limit`).
    """
    ep = _Episode(task, key, env_seed, arm)
    stage = "simulator"
    try:
        with wall_clock_limit(time_limit_s):
            t0 = time.perf_counter()
            obs = sim.reset(task, env_seed, ep.instruction)
            stage = "policy"
            policy.reset(ep.begin(obs, policy, sim))
            if recorder is not None:
                recorder.start(sim, ep.instruction)
            ep.t_sim += time.perf_counter() - t0
            while not ep.done:
                stage = "policy"
                t0 = time.perf_counter()
                action = checked_action(policy.act(ep.obs))
                t1 = time.perf_counter()
                stage = "simulator"
                if recorder is not None:
                    recorder.keyframe(ep.record["keyframes"] + 1, action.info)
                result, logged = _logged(lambda: sim.step(action))
                if logged is not None:
                    result.info = {**(result.info or {}), "third_party_log": logged}
                if recorder is not None:
                    recorder.after_step(ExecutionStatus(result.status).value)
                ep.t_policy += t1 - t0
                ep.t_sim += time.perf_counter() - t1
                ep.step(action, result)
    except (Exception, EpisodeTimeLimit) as exc:  # one bad episode must never stop the run
        ep.fail(stage, exc)
    finally:
        if recorder is not None:
            recorder.stop()
    return ep.finish()


def run_episode_batch(sim: Simulator, policy: Policy, task: TaskSpec, keys: Sequence[EpisodeKey],
                      env_seeds: Sequence[int], arm: str, time_limit_s: float | None = None) -> list[dict[str, Any]]:
    """Run ``len(keys)`` episodes of ``task`` side by side on batched scenes.

    The policy predicts for every running episode in one call. Finished episodes hold
    (``None`` actions) until the last one ends. An exception in a batched call fails every
    episode still running in the batch, with the traceback; ``time_limit_s`` bounds the
    batch's wall clock (its episodes run side by side, so each one's).
    """
    eps = [_Episode(task, k, s, arm) for k, s in zip(keys, env_seeds)]
    stage = "simulator"
    try:
        with wall_clock_limit(time_limit_s):
            t0 = time.perf_counter()
            obs = sim.reset_batch(task, list(env_seeds), [e.instruction for e in eps])
            stage = "policy"
            policy.reset_batch([e.begin(o, policy, sim) for e, o in zip(eps, obs)])
            dt = (time.perf_counter() - t0) / len(eps)
            for e in eps:
                e.t_sim += dt
            while not all(e.done for e in eps):
                running = [e for e in eps if not e.done]
                stage = "policy"
                t0 = time.perf_counter()
                actions = [None if e.done else checked_action(a)
                           for e, a in zip(eps, policy.act_batch([None if e.done else e.obs for e in eps]))]
                t1 = time.perf_counter()
                stage = "simulator"
                results, logged = _logged(lambda: sim.step_batch([None if e.done else a
                                                                   for e, a in zip(eps, actions)]))
                t2 = time.perf_counter()
                if logged is not None:  # one batched call: its lines are every running scene's
                    for r in results:
                        if r is not None:
                            r.info = {**(r.info or {}), "third_party_log": {**logged, "batch": len(running)}}
                for e, a, r in zip(eps, actions, results):
                    if e.done:
                        continue
                    e.t_policy += (t1 - t0) / len(running)
                    e.t_sim += (t2 - t1) / len(running)
                    e.step(a, r)
    except (Exception, EpisodeTimeLimit) as exc:
        for e in eps:
            if not e.done:
                e.fail(stage, exc)
    return [e.finish() for e in eps]

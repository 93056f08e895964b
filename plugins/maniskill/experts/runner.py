"""Running a scripted expert through a simulator's keyframe executor.

Used by ``lexibench demos collect`` and by the expert-success measurement: the same
executor a learned policy's keyframes go through, so a demonstration is exactly what the
harness would execute.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lexibench.interfaces import ExecutionStatus, Observation, StepResult, TaskSpec

from ..tasks.base import ExpertKeyframe


@dataclass
class ExpertEpisode:
    """One expert episode: the keyframes it yielded and what executing each one did."""

    task: str
    env_seed: int
    instruction: str
    keyframes: list[ExpertKeyframe] = field(default_factory=list)
    results: list[StepResult] = field(default_factory=list)
    #: observation at reset, then one after each keyframe (when ``keep_observations``)
    observations: list[Observation] = field(default_factory=list)
    success: bool = False
    error: str | None = None
    #: the episode in ManiSkill's trajectory terms, when the simulator records it
    #: (``record_env_trajectory``; see :mod:`..env_trajectory`)
    env_trajectory: dict[str, Any] | None = None

    @property
    def sim_steps(self) -> int:
        """Physics (control) steps over the whole episode."""
        return int(sum(r.sim_steps for r in self.results))

    @property
    def statuses(self) -> list[str]:
        """Execution status of each keyframe."""
        return [r.status.value for r in self.results]


def task_spec_for(sim_task: str, max_keyframes: int = 25) -> TaskSpec:
    """A minimal :class:`TaskSpec` for a library task (when no suite declares it)."""
    from ..tasks import get_task

    ms = get_task(sim_task)
    return TaskSpec(name=sim_task, sim_task=sim_task, split="seen", instruction=ms.instruction,
                    variations=ms.variations, max_keyframes=max_keyframes)


def run_expert_episode(sim: Any, task: TaskSpec, env_seed: int, instruction: str = "",
                       max_keyframes: int = 25, keep_observations: bool = False) -> ExpertEpisode:
    """Reset ``sim`` to ``task`` with ``env_seed`` and execute the task's expert.

    The episode ends as :func:`lexibench.runner.run_episode` ends one: at the first
    keyframe after which the task's success predicate holds, at the first keyframe the
    planner cannot reach, or when the expert is done; so the success measured here is
    the success ``lexibench run --backbone expert`` reports.
    """
    from ..tasks import get_task

    ms_task = get_task(task.sim_task)
    ep = ExpertEpisode(task=task.sim_task, env_seed=int(env_seed), instruction=instruction)
    obs = sim.reset(task, int(env_seed), instruction)
    # the simulator fills an empty suite instruction from the task library and the scene
    ep.instruction = getattr(obs, "instruction", None) or instruction
    if keep_observations:
        ep.observations.append(obs)
    try:
        for kf in ms_task.expert(sim):
            if len(ep.keyframes) >= max_keyframes:
                ep.error = f"expert exceeded {max_keyframes} keyframes"
                break
            res = sim.step(kf.action)
            ep.keyframes.append(kf)
            ep.results.append(res)
            if keep_observations:
                ep.observations.append(res.observation)
            if res.success or res.status is ExecutionStatus.UNREACHABLE:
                break
    except Exception as exc:  # an expert bug on one seed must not end a collection run
        ep.error = f"{type(exc).__name__}: {exc}"
    ep.success = bool(ep.results and ep.results[-1].success)
    if hasattr(sim, "env_trajectory"):
        ep.env_trajectory = sim.env_trajectory()
    return ep


def unreached(ep: ExpertEpisode) -> list[int]:
    """Indices of keyframes whose execution did not reach the target pose."""
    return [i for i, r in enumerate(ep.results) if r.status is not ExecutionStatus.REACHED]


def concat_trajectories(results: list[StepResult]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Dense state of a whole episode and the index of each keyframe's last frame.

    Returns (name -> (T, dim) arrays concatenated over keyframes, (K,) int end indices);
    a keyframe that executed no step (unreachable) ends where the previous one did.
    """
    parts: dict[str, list[np.ndarray]] = {}
    ends = []
    total = 0
    for r in results:
        traj = r.trajectory or {}
        n = 0
        for name, arr in traj.items():
            arr = np.asarray(arr)
            parts.setdefault(name, []).append(arr)
            n = len(arr)
        total += n
        ends.append(total - 1)
    dense = {name: np.concatenate(chunks, axis=0) for name, chunks in parts.items()}
    return dense, np.asarray(ends, dtype=np.int64)

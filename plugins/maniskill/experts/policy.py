"""The ``expert`` backbone: a task's scripted expert run as a lexibench :class:`Policy`.

It is the harness's upper bound and end-to-end check: privileged (it reads the scene
from ``context.simulator``), closed loop (each ``act`` resumes the expert generator after
the previous keyframe was executed, so the expert re-reads the scene), and it stops
moving once the expert has nothing more to do (it repeats its last action).
"""

from __future__ import annotations

from typing import Any, ClassVar, Iterator

from lexibench.errors import LexibenchError
from lexibench.interfaces import EpisodeContext, KeyframeAction, Observation, Policy

from ..tasks.base import ExpertKeyframe


class ExpertPolicy(Policy):
    """Runs the scripted expert of the episode's task; needs the simulator (privileged)."""

    privileged: ClassVar[bool] = True

    def __init__(self) -> None:
        self._gen: Iterator[ExpertKeyframe] | None = None
        self._last: KeyframeAction | None = None
        self._task = ""

    def reset(self, context: EpisodeContext) -> None:
        """Start the expert generator of ``context.task`` on ``context.simulator``."""
        from ..tasks import get_task

        sim = context.simulator
        if sim is None:
            raise LexibenchError("the expert backbone is privileged: the runner gave it no simulator")
        try:
            ms_task = get_task(context.task.sim_task)
        except KeyError:
            raise LexibenchError(f"the expert backbone knows no task {context.task.sim_task!r}") from None
        if ms_task.expert is None:
            raise LexibenchError(f"task {ms_task.sim_task!r} has no scripted expert")
        self._task = ms_task.sim_task
        self._gen = ms_task.expert(sim)
        self._last = None

    def act(self, observation: Observation) -> KeyframeAction:
        """The expert's next keyframe (info: phase, object); its last one once it is done."""
        if self._gen is None:
            raise LexibenchError("ExpertPolicy.act() before reset()")
        try:
            kf = next(self._gen)
        except StopIteration:
            if self._last is None:
                raise LexibenchError(f"the expert of {self._task!r} yielded no keyframe") from None
            return _copy(self._last, done=True)
        action = kf.action
        action.info = {**action.info, "phase": kf.phase, "object": kf.object}
        self._last = action
        return action

    def describe(self) -> dict[str, Any]:
        """Provenance for the run manifest."""
        return {"backbone": "expert", "privileged": True}

    def close(self) -> None:
        """Drop the generator (it holds a reference to the simulator)."""
        self._gen = None


def _copy(action: KeyframeAction, done: bool) -> KeyframeAction:
    return KeyframeAction(position=action.position.copy(), quaternion=action.quaternion.copy(),
                          gripper_open=action.gripper_open, ignore_collisions=action.ignore_collisions,
                          info={**action.info, "expert_done": done})

"""The contract between the ManiSkill simulator and the task library.

A lexibench task for ManiSkill is an :class:`MSTask`: which ManiSkill environment id to
build (a built-in one, or one of ours registered with ``@register_env``), how to phrase
its instruction, and its scripted expert. Suites name tasks by ``MSTask.sim_task``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Iterator

from lexibench.interfaces import KeyframeAction


@dataclass
class ExpertKeyframe:
    """One keyframe of a scripted expert, tagged with its atomic-action phase.

    ``phase`` is one of the paper's 18 atomic-action types (Appendix "Atomic-Action
    Standard"); ``object`` names what the phase acts on.
    """

    action: KeyframeAction
    phase: str
    object: str = ""


#: Phase completion predicates: given the env right after reset (so the episode's
#: variation is known), one predicate per expert phase, in order. Each takes the env and
#: says whether that phase's effect holds now (grasp: the object is held; lift: it is
#: above its support by a margin; pull: the joint opened past a fraction of its range).
#: The privileged monitor and the diagnostic probe judge subtasks with them, so they
#: must agree with the expert's phases.
PhaseChecks = Callable[[Any], list[Callable[[Any], bool]]]

#: An expert: given the simulator (privileged access to the unwrapped env), yields keyframes.
#: Each yielded keyframe has been executed when the generator resumes, so the expert may
#: re-read the scene state (closed loop).
Expert = Callable[[Any], Iterator[ExpertKeyframe]]


@dataclass
class MSTask:
    """A ManiSkill-backed lexibench task."""

    sim_task: str  # the id suites use (sim_task:), e.g. "PickCube-v1"
    env_id: str  # the gymnasium / ManiSkill env id that is built
    instruction: str
    variations: tuple[str, ...] = ()
    expert: Expert | None = None
    make_kwargs: dict[str, Any] = field(default_factory=dict)
    #: Why the task is refused here (e.g. it needs downloaded assets); None when it runs.
    unavailable: str | None = None
    #: The phase labels the expert emits, in order (for the dataset's phase-count prior);
    #: a callable ``env -> tuple`` where the count depends on the variation (how many buttons).
    phases: tuple[str, ...] | Callable[[Any], tuple[str, ...]] = ()
    #: One completion predicate per phase (see :data:`PhaseChecks`); None until written.
    phase_checks: PhaseChecks | None = None
    #: The objects each phase acts on, in order (parallel to ``phases``; callable like it).
    phase_objects: tuple[str, ...] | Callable[[Any], tuple[str, ...]] = ()


    def phases_for(self, env: Any) -> tuple[str, ...]:
        """The phase labels of the episode ``env`` was reset to."""
        return tuple(self.phases(env)) if callable(self.phases) else tuple(self.phases)

    def phase_objects_for(self, env: Any) -> tuple[str, ...]:
        """The objects of the phases of the episode ``env`` was reset to."""
        return tuple(self.phase_objects(env)) if callable(self.phase_objects) else tuple(self.phase_objects)


TASKS: dict[str, MSTask] = {}


def register_task(task: MSTask) -> MSTask:
    """Add ``task`` to the library (called at import time by each task module)."""
    if task.sim_task in TASKS:
        raise ValueError(f"task {task.sim_task!r} registered twice")
    TASKS[task.sim_task] = task
    return task


def get_task(sim_task: str) -> MSTask:
    """The task called ``sim_task``; importing the package loads every task module."""
    from . import load_all

    load_all()
    return TASKS[sim_task]

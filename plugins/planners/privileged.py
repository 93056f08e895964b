"""The ``privileged`` planner: the reference PLAN and a MONITOR that judges the active step from
the simulator's phase-completion predicates (what a perfect visual judge would see).

PLAN is the episode's own reference sequence (``MSTask.phases_for(env)``: with the
simulator the variation-dependent sequences are exact), so plan step ``k`` is expert phase
``k`` and its predicate is ``MSTask.phase_checks(env)[k]``, built right after reset (some
predicates remember the initial scene, e.g. a block's starting height).

MONITOR, for the active step ``i``:

- its predicate holds, or that of a later non-approach step (the policy ran ahead of the
  plan) -> NEXT;
- a held-object step (lift, transfer, rotate, pose-adjust, insert, hang) whose last grasp no
  longer holds (the object was dropped) -> RETRY from that grasp's approach;
- the gripper just changed (or execution is prolonged) without the step done -> RETRY the
  step (a missed grasp, a slipped press);
- otherwise CONTINUE.

``error_rate`` flips that fraction of decisions (NEXT <-> CONTINUE, RETRY -> CONTINUE) with a
generator seeded per episode from ``seed`` and the env seed, so runs are reproducible and
planner quality can be varied (``--monitor-errors``). The simulator reaches this planner
only: the LexiconVLA wrapper resets its backbone without it.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from lexibench.errors import LexibenchError
from lexibench.interfaces import Decision, EpisodeContext, MonitorDecision, Observation, Subtask

from .reference import ReferencePlanner, grasp_retry_target

__all__ = ["PrivilegedPlanner", "HOLD_ACTIONS"]

#: Later steps whose predicate says nothing about progress: an approach (or retreat) pose can
#: hold before anything happened (an open hand high above the stack). The initial scene cannot
#: tell instead: contact-based predicates read stale contacts until the first physics step.
LOOKAHEAD_SKIP = frozenset({"approach"})
#: Steps that need the object still in hand.
HOLD_ACTIONS = frozenset({"lift", "transfer", "rotate", "pose-adjust", "insert", "hang"})


class PrivilegedPlanner(ReferencePlanner):
    """Reference PLAN from the live env + MONITOR from phase-completion predicates (privileged)."""

    needs_simulator = True
    needs_task = True  # reads the task library by the task's name or simulator id (see the module docstring)

    def __init__(self, error_rate: float = 0.0, seed: int = 0, phrasings: str | None = None, style: str = "short"):
        super().__init__(phrasings=phrasings, style=style)
        error_rate = float(error_rate)
        if not 0.0 <= error_rate <= 1.0:
            raise LexibenchError(f"privileged planner: error_rate must be in [0, 1], got {error_rate}")
        self.error_rate = error_rate
        self.seed = int(seed)
        self.checks: list[Any] = []
        self.labels: list[str] = []
        self.rng = np.random.default_rng(self.seed)
        self.flips = 0
        self._env_obj: Any = None

    def reset(self, context: EpisodeContext) -> None:
        """Read the episode's phases and build its predicates (the env was just reset)."""
        if context.simulator is None:
            raise LexibenchError("the privileged planner needs the simulator: wrap it so the policy is privileged")
        self._sim = context.simulator
        super().reset(context)
        self._env_obj = self._env(context)
        ms = self._ms_task(context.task.sim_task)
        if ms is None or ms.phase_checks is None:
            raise LexibenchError(f"privileged planner: task {context.task.sim_task!r} has no phase-completion "
                                 "predicates (MSTask.phase_checks)")
        self.checks = list(ms.phase_checks(self._env_obj))
        self.labels = list(ms.phases_for(self._env_obj))

        self.rng = np.random.default_rng([self.seed, int(context.env_seed) & 0xFFFFFFFF])
        self.flips = 0

    def _ms_task(self, sim_task: str):
        ms = getattr(getattr(self, "_sim", None), "ms_task", None)  # the ManiSkill simulator's current task
        return ms if ms is not None else super()._ms_task(sim_task)

    def switch_prior(self) -> bool:
        """The plan must stay aligned with the predicates: no other prior."""
        return False

    def _holds(self, k: int) -> bool:
        if not 0 <= k < len(self.checks):
            return False
        try:
            return bool(self.checks[k](self._env_obj))
        except Exception:  # a predicate that cannot be evaluated says nothing
            return False

    def judge(self, plan: Sequence[Subtask], active: int, trigger: str) -> MonitorDecision:
        """The error-free decision for the active step."""
        if active >= len(self.checks):
            return MonitorDecision(Decision.CONTINUE, None, "no predicate for this step")
        if self._holds(active):
            return MonitorDecision(Decision.NEXT, None, f"{self.labels[active]} predicate holds")
        later = [j for j in range(active + 1, len(self.checks)) if self.labels[j] not in LOOKAHEAD_SKIP
                 and self._holds(j)]
        if later:  # the policy is ahead of the plan: a later step's effect shows this one is done
            return MonitorDecision(Decision.NEXT, None, f"later step {later[-1]} ({self.labels[later[-1]]}) holds")
        label = plan[active].action if active < len(plan) else ""
        if label in HOLD_ACTIONS:
            grasps = [k for k in range(active) if k < len(self.labels) and self.labels[k] == "grasp"]
            if grasps and not self._holds(grasps[-1]):
                return MonitorDecision(Decision.RETRY, grasp_retry_target(self.labels, grasps[-1]),
                                       "object no longer held")
        if trigger in ("gripper_change", "prolonged_execution"):
            return MonitorDecision(Decision.RETRY, None, f"{label or 'step'} not achieved after {trigger}")
        return MonitorDecision(Decision.CONTINUE, None, f"{label or 'step'} in progress")

    def monitor(self, observation: Observation, plan: Sequence[Subtask], active: int, trigger: str,
                state: Mapping[str, Any]) -> MonitorDecision:
        """The predicate-based decision, flipped with probability ``error_rate``."""
        d = self.judge(plan, active, trigger)
        if self.error_rate > 0 and self.rng.random() < self.error_rate:
            self.flips += 1
            flipped = Decision.CONTINUE if d.decision != Decision.CONTINUE else Decision.NEXT
            return MonitorDecision(flipped, None, f"[flipped from {d.decision.value}] {d.reason}")
        return d

    def describe(self) -> dict[str, Any]:
        """Configuration for the manifest."""
        return {"planner": "privileged", "error_rate": self.error_rate, "seed": self.seed,
                "phrasings": self.phrasings, "style": self.style}

"""LexiconVLA's local state machine (the paper's Algorithm 1 and Appendix "LexiconVLA Scheduling").

The scheduler holds the plan, the active index, the completion records, the execution
counters and the monitor budget; the wrapper (:mod:`.wrapper`) holds the cached codes and
asks :meth:`Scheduler.subtask_key` whether they must be refreshed. One episode goes:

1. :meth:`Scheduler.start` -- PLAN from the task instruction and the first observation;
2. per executed keyframe :meth:`Scheduler.after_keyframe` -- update the counters from the new
   observation, select the first eligible trigger (gripper change, prolonged execution,
   persistent inactivity, heartbeat; only the middle two on the final planned subtask), call
   MONITOR within budget and apply its skill (NEXT, CONTINUE, RETRY, REPLAN, EXTEND) with the
   recovery budgets and the plan-extension rules.

Every applied decision is kept in :attr:`Scheduler.log` (step, trigger, requested and
applied decision, target, reason), so an episode record can be read like a transcript.

Limits (paper defaults, :class:`SchedulerConfig`): 25 planner calls (PLAN and MONITOR
together) per episode, 4 replans (more become CONTINUE), more than 4 retries of one step
switch the decomposition prior and advance past it, at most 2 extensions; an empty or blocked
extension disables further monitoring.

Deviation (planned segments): the paper caps a plan at 10 segments; here each PLAN reply
holds at most 25 steps (``max_segments``), so every reference plan of the task library (the
longest: stack_blocks with 4 blocks, 23 steps) is planned in one reply. With 10 per reply a
plan is cut, and on each cut's final step only prolonged execution or inactivity trigger the
extension, which costs 2 to 4 keyframes the suites' 25-keyframe budget does not have;
``max_segments: 10`` restores the paper's cap.

Deviation (keyframe granularity): the observation carries no joint velocities between
keyframes (the motion planner stops the arm at every keyframe), so "joint speed" is the
largest arm-joint displacement over the last keyframe, compared with 0.01 (rad per keyframe
step instead of rad/s); where a simulator puts ``joint_velocities`` into ``proprio`` those are
used as the paper does. Pure Python: nothing here needs a simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any, Mapping, Sequence

import numpy as np

from lexibench.errors import LexibenchError
from lexibench.interfaces import Decision, MonitorDecision, Observation, Planner, Subtask

__all__ = ["SchedulerConfig", "Scheduler", "TRIGGERS", "GRIPPER_PREPARATION_ACTIONS", "motion_between"]

#: Monitor triggers in priority order (Table "Trigger conditions for invoking the MONITOR function").
TRIGGERS = ("gripper_change", "prolonged_execution", "inactivity", "heartbeat")
#: Triggers that stay active on the final planned subtask.
FINAL_STEP_TRIGGERS = ("prolonged_execution", "inactivity")

#: Non-prehensile actions: closing the gripper for them (or while approaching them) is
#: preparation (a closed hand presses or pushes better), not a grasp, so the gripper-change
#: trigger ignores such closures. An opening, or a closure before a grasp, always triggers.
GRIPPER_PREPARATION_ACTIONS = frozenset({"press", "push", "revolve-in", "revolve-out", "flip-close", "flip-open"})


@dataclass(frozen=True)
class SchedulerConfig:
    """The scheduling constants (paper defaults)."""

    prolonged_keyframes: int = 4  # prolonged execution: more than this many keyframes on one step
    inactivity_steps: int = 2  # persistent inactivity: this many inactive keyframes in a row
    joint_speed_threshold: float = 0.01  # rad/s (rad per keyframe here, see the module docstring)
    ee_displacement_threshold: float = 0.005  # m
    heartbeat_keyframes: int = 3  # keyframes since the last monitoring call
    max_calls: int = 25  # PLAN + MONITOR calls per episode
    max_replans: int = 4
    max_retries: int = 4  # more than this many retries of one step: switch prior and advance
    max_extensions: int = 2
    max_segments: int = 25  # planned steps per PLAN reply (the paper: 10; see the module docstring)
    monitoring: bool = True  # False: a single pass over the plan, no MONITOR (the w/o-planner arm)

    @classmethod
    def from_options(cls, options: Mapping[str, Any]) -> "SchedulerConfig":
        """The config with any of its fields overridden by ``options`` (unknown keys ignored)."""
        kw: dict[str, Any] = {}
        for f in cls.__dataclass_fields__.values():
            if f.name in options:
                value = options[f.name]
                if isinstance(f.default, bool):
                    if not isinstance(value, bool):
                        raise LexibenchError(f"scheduler option {f.name} must be true or false, got {value!r}")
                    kw[f.name] = value
                    continue
                try:
                    value = type(f.default)(value)
                except (TypeError, ValueError):
                    raise LexibenchError(f"scheduler option {f.name}={value!r} is not a {type(f.default).__name__}") from None
                if not isinstance(value, bool) and value < 0:
                    raise LexibenchError(f"scheduler option {f.name} must be non-negative, got {value}")
                kw[f.name] = value
        return cls(**kw)


def motion_between(previous: Observation, current: Observation) -> tuple[float | None, float | None]:
    """(joint speed, end-effector displacement) over one keyframe; None where unobservable.

    Joint speed: the largest ``joint_velocities`` magnitude when the simulator reports them,
    else the largest arm-joint displacement between the two observations.
    """
    p, c = previous.proprio or {}, current.proprio or {}
    joint: float | None = None
    if c.get("joint_velocities") is not None:
        joint = float(np.max(np.abs(np.asarray(c["joint_velocities"], dtype=np.float64))))
    elif p.get("joint_positions") is not None and c.get("joint_positions") is not None:
        joint = float(np.max(np.abs(np.asarray(c["joint_positions"], dtype=np.float64)
                                    - np.asarray(p["joint_positions"], dtype=np.float64))))
    ee: float | None = None
    if p.get("tcp_position") is not None and c.get("tcp_position") is not None:
        ee = float(np.linalg.norm(np.asarray(c["tcp_position"], dtype=np.float64)
                                  - np.asarray(p["tcp_position"], dtype=np.float64)))
    return joint, ee


def _gripper(obs: Observation) -> bool | None:
    g = (obs.proprio or {}).get("gripper_open")
    return None if g is None else bool(g)


@dataclass
class LogEntry:
    """One monitoring event: what triggered it, what MONITOR asked and what was applied."""

    step: int
    trigger: str
    requested: str
    decision: str
    reason: str
    index: int  # the active index before the decision
    target: int | None = None
    new_index: int | None = None
    plan_changed: bool = False

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (the keys the episode record and the video captions read)."""
        return {"step": self.step, "trigger": self.trigger, "decision": self.decision, "requested": self.requested,
                "reason": self.reason, "index": self.index, "target": self.target, "new_index": self.new_index}


@dataclass
class _State:
    plan: list[Subtask] = field(default_factory=list)
    active: int = 0
    completed: list[bool] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    keyframe: int = 0  # keyframes executed in the episode
    elapsed: int = 0  # keyframes spent on the active subtask
    retries: int = 0  # retries of the active step since the last NEXT
    inactive_run: int = 0
    since_monitor: int = 0
    calls: int = 0
    replans: int = 0
    extensions: int = 0
    monitoring: bool = True
    plan_version: int = 0
    prior_switches: int = 0


class Scheduler:
    """Algorithm 1's state machine around a :class:`~lexibench.interfaces.Planner`.

    ``planner`` may be None only with ``config.monitoring`` False and an explicit plan given to
    :meth:`start` (the w/o-planner arm: one subtask, the full task instruction).
    """

    def __init__(self, planner: Planner | None, config: SchedulerConfig | None = None):
        self.planner = planner
        self.config = config or SchedulerConfig()
        self.state = _State()
        self.log: list[LogEntry] = []
        self.instruction = ""
        self.context: dict[str, Any] = {}
        self._prev_obs: Observation | None = None

    # ------------------------------------------------------------------ views
    @property
    def plan(self) -> list[Subtask]:
        """The current plan (a copy)."""
        return list(self.state.plan)

    @property
    def active_index(self) -> int:
        """Index of the active subtask in :attr:`plan`."""
        return self.state.active

    @property
    def active(self) -> Subtask:
        """The active subtask."""
        return self.state.plan[self.state.active]

    def subtask_key(self) -> tuple[int, str]:
        """The retrieval key (i, l_i): codes are refreshed when it changes, reused otherwise."""
        return self.state.active, self.active.instruction

    @property
    def calls(self) -> int:
        """PLAN and MONITOR calls made in this episode."""
        return self.state.calls

    @property
    def monitoring(self) -> bool:
        """Whether MONITOR may still be called (off after an empty extension or without a planner)."""
        return self.state.monitoring

    def completed(self) -> list[int]:
        """Indices of the subtasks recorded complete."""
        return [i for i, done in enumerate(self.state.completed) if done]

    def counters(self) -> dict[str, Any]:
        """The execution state MONITOR receives (and the wrapper logs)."""
        s = self.state
        return {"keyframe": s.keyframe, "elapsed_keyframes": s.elapsed, "retries": s.retries,
                "replans": s.replans, "extensions": s.extensions, "calls": s.calls,
                "calls_left": max(0, self.config.max_calls - s.calls), "completed": self.completed(),
                "final_step": self._final(), "inactive_keyframes": s.inactive_run,
                "prior_switches": s.prior_switches}

    # --------------------------------------------------------------- episode
    def start(self, instruction: str, observation: Observation, context: Mapping[str, Any] | None = None,
              plan: Sequence[Subtask] | None = None) -> list[Subtask]:
        """Reset every record and PLAN (or take ``plan`` as given, costing no call)."""
        self.state = _State(monitoring=self.config.monitoring)
        self.log = []
        self.instruction = instruction
        self.context = dict(context or {})
        self._prev_obs = observation
        if plan is None:
            if self.planner is None:
                raise LexibenchError("the scheduler needs a planner (or an explicit plan)")
            plan = self._call_plan(observation, {})
        self._set_plan(list(plan) or [Subtask(instruction=instruction)])
        return self.plan

    def after_keyframe(self, observation: Observation) -> LogEntry | None:
        """Update the counters after one executed keyframe; monitor and apply a skill if triggered."""
        s = self.state
        prev = self._prev_obs
        self._prev_obs = observation
        s.keyframe += 1
        s.elapsed += 1
        s.since_monitor += 1
        gripper_changed = False
        if prev is not None:
            g0, g1 = _gripper(prev), _gripper(observation)
            if g0 is not None and g1 is not None and g0 != g1:
                gripper_changed = not (g0 and not g1 and self._closure_is_preparation())
            joint, ee = motion_between(prev, observation)
            s.inactive_run = s.inactive_run + 1 if self._inactive(joint, ee) else 0
        trigger = self._select_trigger(gripper_changed)
        if trigger is None or not s.monitoring or self.planner is None:
            return None
        if s.calls >= self.config.max_calls:
            return None
        return self._monitor(observation, trigger)

    # ------------------------------------------------------------- triggers
    def _inactive(self, joint: float | None, ee: float | None) -> bool:
        # detected joint motion overrides the displacement test (a wrist turning in place moves)
        if joint is not None and joint >= self.config.joint_speed_threshold:
            return False
        if ee is not None:
            return ee < self.config.ee_displacement_threshold
        return joint is not None

    def _closure_is_preparation(self) -> bool:
        s = self.state
        action = self.active.action
        nxt = s.plan[s.active + 1].action if s.active + 1 < len(s.plan) else ""
        return action in GRIPPER_PREPARATION_ACTIONS or (action == "approach" and nxt in GRIPPER_PREPARATION_ACTIONS)

    def _final(self) -> bool:
        return self.state.active >= len(self.state.plan) - 1

    def _select_trigger(self, gripper_changed: bool) -> str | None:
        s, c = self.state, self.config
        eligible = {
            "gripper_change": gripper_changed,
            "prolonged_execution": s.elapsed > c.prolonged_keyframes,
            "inactivity": s.inactive_run >= c.inactivity_steps,
            "heartbeat": s.since_monitor >= c.heartbeat_keyframes,
        }
        allowed = FINAL_STEP_TRIGGERS if self._final() else TRIGGERS
        for name in TRIGGERS:  # priority order: only the first eligible one invokes MONITOR
            if name in allowed and eligible[name]:
                return name
        return None

    # --------------------------------------------------------------- skills
    def _monitor(self, observation: Observation, trigger: str) -> LogEntry:
        s = self.state
        s.calls += 1
        s.since_monitor = 0
        if trigger == "inactivity":
            s.inactive_run = 0  # one assessment per inactive spell, not one per keyframe
        state = {**self.counters(), "trigger": trigger, "task_instruction": self.instruction,
                 "gripper_open": _gripper(observation), "history": [e.as_dict() for e in self.log[-8:]]}
        reply = self.planner.monitor(observation, self.plan, s.active, trigger, state)
        if not isinstance(reply, MonitorDecision):
            reply = MonitorDecision(Decision.CONTINUE, None, f"planner returned {type(reply).__name__}; continue")
        entry = LogEntry(step=s.keyframe, trigger=trigger, requested=Decision(reply.decision).value,
                         decision="", reason=reply.reason or "", index=s.active, target=reply.target)
        self._apply(Decision(reply.decision), reply.target, observation, entry)
        entry.new_index = s.active
        self.log.append(entry)
        return entry

    def _apply(self, decision: Decision, target: int | None, observation: Observation, entry: LogEntry) -> None:
        if decision == Decision.EXTEND and not self._final():
            decision = Decision.NEXT
            entry.reason += " [EXTEND before the final step: NEXT]"
        if decision == Decision.NEXT and self._final():
            decision = Decision.EXTEND  # a final-step NEXT requests the remaining subtasks
        if decision == Decision.NEXT:
            self._next()
        elif decision == Decision.CONTINUE:
            pass
        elif decision == Decision.RETRY:
            decision = self._retry(target, observation, entry)
        elif decision == Decision.REPLAN:
            decision = self._replan(observation, entry)
        elif decision == Decision.EXTEND:
            decision = self._extend(observation, entry)
        entry.decision = decision.value

    def _reset_step_counters(self) -> None:
        self.state.elapsed = 0
        self.state.inactive_run = 0

    def _next(self) -> None:
        s = self.state
        s.completed[s.active] = True
        s.active = min(s.active + 1, len(s.plan) - 1)
        s.retries = 0
        self._reset_step_counters()

    def _retry(self, target: int | None, observation: Observation, entry: LogEntry) -> Decision:
        s = self.state
        j = s.active if target is None else int(target)
        if not 0 <= j <= s.active:
            entry.reason += f" [target {j} out of range 0..{s.active}: retry the active step]"
            j = s.active
        s.retries += 1
        if s.retries > self.config.max_retries:
            # the step keeps failing: a different decomposition may phrase it better; move on
            switched = self._switch_prior()
            entry.reason += (f" [retry {s.retries} > {self.config.max_retries}: "
                             f"{'prior switched, ' if switched else ''}advance past step {s.active}]")
            s.skipped.append(s.active)
            s.active = min(s.active + 1, len(s.plan) - 1)
            s.retries = 0
            self._reset_step_counters()
            return Decision.NEXT
        for k in range(j, len(s.completed)):  # rolled-back completions are revoked
            s.completed[k] = False
        s.active = j
        self._reset_step_counters()
        return Decision.RETRY

    def _switch_prior(self) -> bool:
        switch = getattr(self.planner, "switch_prior", None)
        if switch is None:
            return False
        if switch():
            self.state.prior_switches += 1
            return True
        return False

    def _replan(self, observation: Observation, entry: LogEntry) -> Decision:
        s, c = self.state, self.config
        if s.replans >= c.max_replans:
            entry.reason += f" [replan budget ({c.max_replans}) spent: CONTINUE]"
            return Decision.CONTINUE
        if s.calls >= c.max_calls:
            entry.reason += " [call budget spent: CONTINUE]"
            return Decision.CONTINUE
        s.replans += 1
        plan = self._call_plan(observation, {"replan": True})
        if not plan:
            entry.reason += " [empty plan: keep the current one]"
            return Decision.CONTINUE
        self._set_plan(plan)
        entry.plan_changed = True
        return Decision.REPLAN

    def _extend(self, observation: Observation, entry: LogEntry) -> Decision:
        s, c = self.state, self.config
        room = c.max_segments  # each PLAN reply, an extension too, holds at most max_segments steps
        s.completed[s.active] = True  # EXTEND preserves progress: the final step is done
        if s.extensions >= c.max_extensions or s.calls >= c.max_calls:
            s.monitoring = False
            entry.reason += " [extension blocked by its limits: monitoring off]"
            return Decision.EXTEND
        s.extensions += 1
        done = [st for st, ok in zip(s.plan, s.completed) if ok]
        new = self._call_plan(observation, {"extend": True, "completed": done})[:room]
        if not new:
            s.monitoring = False
            entry.reason += " [empty extension: monitoring off]"
            return Decision.EXTEND
        s.plan.extend(new)
        s.completed.extend([False] * len(new))
        s.plan_version += 1
        s.active += 1
        s.retries = 0
        self._reset_step_counters()
        entry.plan_changed = True
        return Decision.EXTEND

    # ------------------------------------------------------------- planning
    def _call_plan(self, observation: Observation, extra: Mapping[str, Any]) -> list[Subtask]:
        self.state.calls += 1
        ctx = {**self.context, **extra, "calls": self.state.calls}
        plan = self.planner.plan(self.instruction, observation, ctx)
        out = []
        for st in plan or []:
            if not isinstance(st, Subtask) or not st.instruction.strip():
                raise LexibenchError(f"planner {type(self.planner).__name__} returned an invalid subtask {st!r}")
            out.append(replace(st, instruction=st.instruction.strip()))
        return out

    def _set_plan(self, plan: list[Subtask]) -> None:
        s = self.state
        s.plan = plan[: self.config.max_segments]
        s.completed = [False] * len(s.plan)
        s.active = 0
        s.retries = 0
        s.plan_version += 1
        self._reset_step_counters()

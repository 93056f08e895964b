"""The PLAN and MONITOR prompts (paper, Appendix "Prompt Templates") and their reply validation.

The paper prints both prompts abbreviated ("remaining atomic action labels omitted",
"remaining action-to-verb mappings omitted"). The omitted parts are filled in here from the
paper's own Appendix "Atomic-Action Standard": the 18 labels, a one-line definition of each
(condensed from the standard) and one or two prescribed initial verbs per label (our choice
where the paper does not print it: each verb is the label's own verb where English has one).

Replies must be a single JSON object:

- PLAN: ``{"plan": [step, ...]}``, each step ``{"action": A, "phrasing_id": K}``,
  ``{"action": A, "phrasing_id": K, "substitute": {"old": "new"}}`` or
  ``{"action": A, "instruction": "..."}``; ``A`` is one of the 18 labels and ``K`` indexes the
  listed phrasings.
- MONITOR: ``{"decision": SKILL, "index": optional int, "reason": "<= 12 words"}``.

:func:`parse_plan_reply` / :func:`parse_monitor_reply` raise :class:`ReplyError` (one line,
a :class:`~lexibench.errors.LexibenchError`) on anything else.
"""

from __future__ import annotations

import json
import re
from typing import Any, Mapping, Sequence

from lexibench.errors import LexibenchError
from lexibench.interfaces import Decision, MonitorDecision, Subtask

ATOMIC_ACTIONS: tuple[str, ...] = (
    "approach", "grasp", "lift", "transfer", "rotate", "revolve-out", "revolve-in", "push",
    "flip-close", "place", "press", "hang", "insert", "flip-open", "pull", "slide",
    "pose-adjust", "wipe",
)

#: Condensed from the paper's Appendix "Atomic-Action Standard".
ACTION_DEFINITIONS: dict[str, str] = {
    "approach": "Move toward the target without contact, stopping at a preparatory pose.",
    "grasp": "Establish contact and close the gripper to secure the object.",
    "lift": "Keep the grasp and move the object up until it leaves its support.",
    "transfer": "Keep the grasp and carry the object to a pre-placement pose near the target.",
    "rotate": "Keep the grasp and turn the object about an axis while it stays in place.",
    "revolve-out": "Rotate a hinged part outward, away from its closed configuration.",
    "revolve-in": "Rotate a hinged part inward, toward its closed configuration.",
    "push": "After contact, apply force away from the robot along a constrained direction.",
    "flip-close": "Move a part hinged about a horizontal axis down until it is closed.",
    "place": "Align and lower the held object onto its target support or region.",
    "press": "Push a control or surface a short way along its normal until it stops.",
    "hang": "Seat an object's hook, loop or hole on a fixed support so it hangs there.",
    "insert": "Align the held object with a hole or slot and advance it along the insertion axis.",
    "flip-open": "Rotate a lid or flap about a horizontal hinge from closed to open.",
    "pull": "Keep the grasp and move toward the robot along a constrained axis.",
    "slide": "Keep a grasp or firm contact and move an object along its linear constraint.",
    "pose-adjust": "Make a small local correction of the gripper or held-object pose.",
    "wipe": "Keep surface contact and sweep across a region to cover or clean it.",
}

#: Prescribed initial verbs (first one preferred); approach/grasp are the paper's own.
ACTION_VERBS: dict[str, tuple[str, ...]] = {
    "approach": ("move toward", "approach"), "grasp": ("grasp",), "lift": ("lift",),
    "transfer": ("carry", "move"), "rotate": ("rotate", "turn"), "revolve-out": ("swing open", "open"),
    "revolve-in": ("swing shut", "close"), "push": ("push",), "flip-close": ("flip closed", "close"),
    "place": ("place", "put"), "press": ("press",), "hang": ("hang",), "insert": ("insert",),
    "flip-open": ("flip open", "open"), "pull": ("pull",), "slide": ("slide",),
    "pose-adjust": ("adjust", "align"), "wipe": ("wipe",),
}

SKILLS: tuple[str, ...] = tuple(d.value for d in Decision)


class ReplyError(LexibenchError):
    """A planner endpoint reply that is not the JSON object the prompt asks for."""


def plan_system_prompt() -> str:
    """PLAN's role, constraints, action definitions, instruction selection and output format."""
    verbs = "; ".join(f"{a} -> {', '.join(v)}" for a, v in ACTION_VERBS.items())
    defs = " ".join(f"{a}: {d}" for a, d in ACTION_DEFINITIONS.items())
    return (
        "Role:\nYou are a task planner for a robot arm working on a tabletop. Given the current front and wrist "
        "views, decompose the remaining task into an ordered sequence of atomic actions. Return a single JSON "
        "object only.\n\n"
        "Constraints:\n"
        f"1. Choose action labels from the predefined vocabulary: {', '.join(ATOMIC_ACTIONS)}. Use pose-adjust only "
        "when no other action applies.\n"
        "2. Each instruction describes one step: lowercase, no trailing punctuation, 3-8 words, imperative mood. "
        "Preserve distinguishing colours, ordinals, and spatial references.\n"
        f"3. Use the prescribed initial verbs and do not substitute synonyms: {verbs}.\n"
        "4. Plan only unfinished work, typically 3-8 steps. Treat the reference sequence as a soft prior, and obey "
        "any supplied repetition count exactly.\n\n"
        f"Action definitions:\n{defs}\n\n"
        "Instruction selection: prefer A over B over C.\n"
        "A. Reuse a listed instruction via its phrasing identifier.\n"
        "B. Reuse its structure and substitute only the differing object or variation words.\n"
        "C. If no entry applies, imitate the listed grammar, length, and vocabulary.\n\n"
        'Output format:\n{"plan": [<step>, ...]}, where each step takes one of the following forms:\n'
        '{"action": "grasp", "phrasing_id": <id>}\n'
        '{"action": "grasp", "phrasing_id": <id>, "substitute": {"<old>": "<new>"}}\n'
        '{"action": "<action>", "instruction": "<subtask instruction>"}'
    )


def plan_user_prompt(task_name: str, instruction: str, reference: Sequence[str],
                     phrasings: Sequence[tuple[str, str]], repetition: str = "",
                     completed: Sequence[Subtask] = (), history: Sequence[str] = ()) -> str:
    """PLAN's user message (the images are attached by the caller after this text)."""
    lines = [f"task: {task_name}", f"task instruction: {instruction}",
             f"reference action sequence (soft prior): {', '.join(reference) if reference else 'none'}",
             "phrasings from the training cache:"]
    lines += [f"[{k}] {a}: {text}" for k, (a, text) in enumerate(phrasings)] or ["(none)"]
    if repetition:
        lines.append(repetition)
    if completed:
        lines.append("completed steps (plan only the remaining ones): "
                     + "; ".join(f"{s.action}: {s.instruction}" for s in completed))
    if history:
        lines.append("attempt history: " + "; ".join(history))
    return "\n".join(lines)


def monitor_system_prompt() -> str:
    """MONITOR's role, skills, guidance and output format."""
    return (
        "Role:\nYou are a progress monitor for a robot arm executing a plan. Assess the current images, the active "
        "step, the elapsed keyframes, and the gripper state. Return a single JSON object only.\n\n"
        "Scheduling skills:\n"
        "CONTINUE: The active step is still in progress and remains achievable.\n"
        "NEXT: Its goal is visibly achieved; advance to the next step.\n"
        "RETRY: A step failed. Provide an index to repeat an earlier step, or omit it to retry the current step.\n"
        "REPLAN: The environment changed and invalidated the plan; regenerate it from the current scene, "
        "discarding progress.\n"
        "EXTEND: Available on the final step when the task remains unfinished. Append the remaining steps while "
        "preserving completed work, and use EXTEND instead of NEXT at the end of the plan.\n\n"
        "Guidance:\nJudge completion from the images rather than from step counts. Do not replan merely because the "
        "arm has not reached its target. Avoid indefinite CONTINUE decisions and advance once completion is "
        "visible. Prefer NEXT or CONTINUE when either applies.\n\n"
        'Output format:\n{"decision": "<skill>", "index": <optional step index>, "reason": "<at most 12 words>"}'
    )


def monitor_user_prompt(task_name: str, instruction: str, gripper_open: bool | None, elapsed: int,
                        plan: Sequence[Subtask], active: int, trigger: str, final: bool = False,
                        history: Sequence[str] = ()) -> str:
    """MONITOR's user message (the images are attached by the caller after this text)."""
    gripper = "unknown" if gripper_open is None else ("open" if gripper_open else "closed")
    lines = [f"task: {task_name}", f"task instruction: {instruction}", f"gripper: {gripper}",
             f"keyframes spent on the current step: {elapsed}", f"trigger: {trigger}", "plan:"]
    for k, st in enumerate(plan):
        lines.append(f"[{k}] {st.action or 'step'}: {st.instruction}" + ("  <-- CURRENT" if k == active else ""))
    if trigger == "gripper_change":
        lines.append("note: the gripper state just changed; a closed gripper holding nothing means a missed grasp.")
    if final:
        lines.append("note: this is the final planned step; use EXTEND instead of NEXT if the task is unfinished.")
    if elapsed > 4:
        lines.append(f"warning: the current step has taken {elapsed} keyframes; decide whether it is done or failed.")
    if history:
        lines.append("attempt history: " + "; ".join(history))
    return "\n".join(lines)


def _json_object(text: str) -> dict[str, Any]:
    """The single JSON object of a reply (a ```json fence around it is tolerated)."""
    if not isinstance(text, str):
        raise ReplyError("planner reply: no text content")
    s = text.strip()
    fence = re.fullmatch(r"```(?:json)?\s*(.*?)\s*```", s, flags=re.S)
    if fence:
        s = fence.group(1)
    try:
        obj = json.loads(s)
    except json.JSONDecodeError as exc:
        raise ReplyError(f"planner reply is not JSON ({exc.msg} at char {exc.pos})") from None
    if not isinstance(obj, dict):
        raise ReplyError(f"planner reply is a JSON {type(obj).__name__}, not an object")
    return obj


def _clean_instruction(text: str) -> str:
    return re.sub(r"\s+", " ", text.strip().rstrip(".!;")).lower()


def parse_plan_reply(text: str, phrasings: Sequence[tuple[str, str]], objects: Mapping[str, str] | None = None
                     ) -> list[Subtask]:
    """PLAN's reply as subtasks; ``phrasings`` are the (action, instruction) pairs the prompt listed.

    ``objects`` optionally maps an action label to the object the reference plan names for it
    (kept on the subtask for the logs).
    """
    obj = _json_object(text)
    steps = obj.get("plan")
    if not isinstance(steps, list):
        raise ReplyError('planner reply: "plan" must be a list')
    out: list[Subtask] = []
    for n, step in enumerate(steps):
        if not isinstance(step, dict):
            raise ReplyError(f"planner reply: plan step {n} is not an object")
        action = step.get("action")
        if action not in ATOMIC_ACTIONS:
            raise ReplyError(f"planner reply: plan step {n} has an unknown action {action!r}")
        if "phrasing_id" in step:
            pid = step["phrasing_id"]
            if isinstance(pid, bool) or not isinstance(pid, int) or not 0 <= pid < len(phrasings):
                raise ReplyError(f"planner reply: plan step {n} has an invalid phrasing_id {pid!r}")
            instruction = phrasings[pid][1]
            sub = step.get("substitute", {})
            if not isinstance(sub, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in sub.items()):
                raise ReplyError(f"planner reply: plan step {n} has a malformed substitute")
            for old, new in sub.items():
                if old and old in instruction:
                    instruction = instruction.replace(old, new)
        elif isinstance(step.get("instruction"), str) and step["instruction"].strip():
            instruction = step["instruction"]
        else:
            raise ReplyError(f"planner reply: plan step {n} has neither a phrasing_id nor an instruction")
        out.append(Subtask(instruction=_clean_instruction(instruction), action=action,
                           object=(objects or {}).get(action, "")))
    return out


def parse_monitor_reply(text: str, plan_length: int) -> MonitorDecision:
    """MONITOR's reply as a decision (the index must name a step of the plan)."""
    obj = _json_object(text)
    raw = obj.get("decision")
    if not isinstance(raw, str) or raw.strip().upper() not in SKILLS:
        raise ReplyError(f"monitor reply: decision {raw!r} is not one of {', '.join(SKILLS)}")
    index = obj.get("index")
    if index is not None and (isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < plan_length):
        raise ReplyError(f"monitor reply: index {index!r} is not a step of the plan (0..{plan_length - 1})")
    reason = obj.get("reason", "")
    if not isinstance(reason, str):
        raise ReplyError("monitor reply: reason must be a string")
    words = reason.split()
    return MonitorDecision(Decision(raw.strip().upper()), index, " ".join(words[:12]))

"""The ``reference`` planner: an offline PLAN from the task's reference action sequence, and a
MONITOR that advances by keyframe counts (no images, no privileged state).

PLAN follows the paper's PLAN prompt without a VLM:

- the soft prior is the task's reference action sequence: ``MSTask.phases`` and
  ``phase_objects`` of the suite task (``context["task"].sim_task``), read from the ManiSkill
  task library once the simulator has loaded it (it has, in any run on that simulator). Where the sequence
  depends on the episode's variation (how many cups, which buttons), it is read from the
  simulator when one is given (the privileged planner), and otherwise decomposed from the
  instruction (below) with the instruction's repetition count;
- without a reference sequence (another simulator, an unknown task) or after the scheduler
  switched the decomposition prior (more than four retries of one step), the instruction is
  decomposed by keyword rules into the canonical atomic-action chains (pick-and-place, open,
  press, insert, ...), repeated as often as the instruction's count says;
- each step is phrased like the training data: (A) a phrasing of the AtomAction phrasing cache
  reused by id, (B) one whose object words are substituted, (C) otherwise the grammar of the
  dataset descriptions (``describe_phase``), falling back to the prescribed-verb templates of
  :mod:`.prompts` where the description module is not installed.

MONITOR: NEXT once the active subtask has had its expected number of keyframes (one per
phase: every expert keyframe is one atomic-action phase), CONTINUE before that. It works
with any simulator and sees no images, so by default it cannot see failures and never asks
for RETRY or REPLAN. With ``grasp_check`` it also reads the finger opening that the
proprioception holds (a real robot's gripper reports it too): a gripper commanded closed
whose fingers have closed on nothing (:func:`closed_finger_opening` below
:data:`EMPTY_GRIP_WIDTH`) while the plan has a grasp at
or before the active step means the grasp missed or the object slipped -> RETRY from that
grasp's approach (the privileged monitor's rule, judged from what the policy sees).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from lexibench.errors import LexibenchError
from lexibench.interfaces import (Decision, EpisodeContext, MonitorDecision, Observation, Planner, Subtask)

from .prompts import ACTION_VERBS

__all__ = ["EMPTY_GRIP_WIDTH", "ReferencePlanner", "closed_finger_opening", "decompose_instruction",
           "grasp_retry_target", "phrase_plan", "repetition_count"]

#: Summed finger opening (m) below which a closed gripper holds nothing. Measured on the
#: 51 tasks' expert demos (20 each): closed on air the Panda's fingers read 0.0000-0.0001;
#: holding, never below 0.0084 (open_drawer's handle; most objects 0.015-0.056).
EMPTY_GRIP_WIDTH = 0.004

_NUMBERS = {"one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "single": 1, "both": 2}
_STOP = {"the", "a", "an", "it", "them", "of", "and", "to", "on", "onto", "in", "into", "up", "from", "with", "at",
         "its", "their", "then", "off", "out", "over", "under", "by", "for"}

PICK_PLACE = ("approach", "grasp", "lift", "transfer", "place")
#: Keyword rules, first match wins: (pattern on the instruction, atomic-action chain).
_RULES: tuple[tuple[str, tuple[str, ...]], ...] = (
    (r"\b(insert|plug|put .* (in|into) .* (hole|slot|socket|sorter|peg))\b", ("approach", "grasp", "lift", "transfer",
                                                                              "pose-adjust", "insert")),
    (r"\bhang\b", ("approach", "grasp", "lift", "transfer", "hang")),
    (r"\b(wipe|sweep|clean)\b", ("approach", "grasp", "wipe")),
    (r"\bopen\b.*\b(drawer)\b", ("approach", "grasp", "pull")),
    (r"\bopen\b.*\b(jar|bottle)\b", ("approach", "grasp", "rotate", "lift")),
    (r"\bopen\b.*\b(lid|box|laptop|grill)\b", ("approach", "flip-open")),
    (r"\bopen\b.*\b(door|microwave|fridge|cabinet)\b", ("approach", "grasp", "revolve-out")),
    (r"\bclose\b.*\b(drawer)\b", ("approach", "push")),
    (r"\bclose\b.*\b(lid|box|laptop|grill)\b", ("approach", "flip-close")),
    (r"\bclose\b.*\b(door|microwave|fridge|cabinet)\b", ("approach", "revolve-in")),
    (r"\bclose\b.*\b(jar|bottle)\b", PICK_PLACE + ("rotate",)),
    (r"\b(press|button|switch|turn on|turn off|lamp)\b", ("approach", "press")),
    (r"\b(turn|twist|rotate|screw)\b", ("approach", "grasp", "rotate")),
    (r"\b(pull|drag)\b", ("approach", "grasp", "pull")),
    (r"\bslide\b", ("approach", "slide")),
    (r"\b(push|poke)\b", ("approach", "push")),
    (r"\b(put|place|stack|move|transfer|carry|set|take .* (to|on|off))\b", PICK_PLACE),
    (r"\b(pick|lift|raise|grasp|grab)\b", ("approach", "grasp", "lift")),
    (r"\b(reach|touch|go to|move to)\b", ("approach",)),
)


def repetition_count(instruction: str) -> int:
    """How many times the instruction asks for its action (``"stack 3 blocks"`` -> 3; default 1)."""
    for tok in re.findall(r"[a-z0-9]+", instruction.lower()):
        if tok.isdigit() and 1 <= int(tok) <= 6:
            return int(tok)
        if tok in _NUMBERS and tok != "one":
            return _NUMBERS[tok]
    return 1


def _noun_phrases(instruction: str) -> list[str]:
    """Object phrases named after 'the' (``"put the red cube on the plate"`` -> ['red cube', 'plate'])."""
    out = []
    dets = "the|a|an|both|all|" + "|".join(_NUMBERS) + r"|\d+"
    for m in re.finditer(r"\b(?:%s)\s+([a-z0-9 \-]+?)(?=\s+(?:%s)\b|[,.;]|$)" % (dets, "|".join(sorted(_STOP))),
                         instruction.lower()):
        words = [w for w in m.group(1).split() if w not in _STOP and w not in _NUMBERS and not w.isdigit()]
        if words:
            out.append(" ".join(words[-3:]))
    return out


def _chain(clause: str) -> tuple[str, ...] | None:
    for pattern, labels in _RULES:
        if re.search(pattern, clause):
            return labels
    return None


def decompose_instruction(instruction: str) -> tuple[list[str], list[str]]:
    """(labels, objects) of the instruction by the keyword rules.

    Sequential clauses (``"push the red button, then the green button"``) are decomposed one
    by one; a clause without a verb of its own repeats the previous clause's chain on its
    object. A clause's count (``"stack 3 blocks"``) repeats its chain.
    """
    labels: list[str] = []
    objects: list[str] = []
    previous: tuple[str, ...] | None = None
    for clause in re.split(r",?\s*\b(?:and then|then)\b\s*|;\s*", instruction.lower()):
        if not clause.strip():
            continue
        chain = _chain(clause) or previous or ("approach", "grasp", "lift")
        previous = chain
        nouns = _noun_phrases(clause) or ["object"]
        held = nouns[0]
        objs = [nouns[1] if (lab in ("place", "insert", "hang") and len(nouns) > 1) else held for lab in chain]
        n = repetition_count(clause)
        labels += list(chain) * n
        objects += objs * n
    return labels, objects


def _words(obj: str) -> str:
    return re.sub(r"[_\s]+", " ", obj).strip().lower()


def _qualify(obj: str, instruction: str) -> str:
    """The object as the instruction words it ("block" in "lift the red block" -> "red block")."""
    obj = _words(obj) or "object"
    m = re.search(r"\bthe\s+((?:[a-z0-9\-]+\s+){0,2})" + re.escape(obj) + r"\b", instruction.lower())
    if m:
        quals = [w for w in m.group(1).split() if w not in _STOP]
        return " ".join(quals + [obj])
    return obj


def _template(label: str, obj: str, held: str, nxt: str) -> str:
    verb = ACTION_VERBS.get(label, (label,))[0]
    if label in ("place", "insert", "hang") and held and held != obj:
        prep = {"place": "on", "insert": "into", "hang": "on"}[label]
        return f"{verb} the {held} {prep} the {obj}"
    if label == "transfer" and nxt and nxt != obj:
        return f"{verb} the {obj} to the {nxt}"
    return f"{verb} the {obj}"


def _clean(text: str) -> str:
    return re.sub(r"\s+", " ", str(text).strip().rstrip(".!;")).lower()


def phrase_plan(labels: Sequence[str], objects: Sequence[str], task: str, instruction: str, cache: Any = None,
                style: str = "short", seed: int = 0) -> list[str]:
    """One instruction per step: (A/B) the phrasing cache, else (C) the dataset's description grammar.

    The grammar is :func:`describe.phase_contexts` + :func:`describe.describe_phase`, called as
    the AtomAction dataset calls them (task name, episode instruction, raw phase objects), so
    new phrasings follow the training distribution the adapter saw; without that module the
    prescribed-verb templates of :mod:`.prompts` stand in.
    """
    try:
        from lexibench_plugins.lexicon.dataset.describe import describe_phase, phase_contexts
    except ImportError:
        describe_phase = phase_contexts = None
    contexts = phase_contexts(task, instruction, labels, objects) if phase_contexts is not None else None
    out = []
    for k, (label, obj) in enumerate(zip(labels, objects)):
        if cache is not None:
            text = _lookup_text(cache.lookup(label, _words(obj), task=task), style)
            if text:
                out.append(_clean(text))
                continue
        if contexts is not None:
            styles = describe_phase(contexts[k], seed=seed)
            text = styles.get(style) or next(iter(styles.values()), "")
            if text:
                out.append(_clean(text))
                continue
        held = _qualify(objects[k - 1], instruction) if k > 0 and objects[k - 1] else ""
        nxt = _qualify(objects[k + 1], instruction) if k + 1 < len(objects) and objects[k + 1] else ""
        out.append(_template(label, _qualify(obj, instruction), held, nxt))
    return out


def _lookup_text(hit: Any, style: str = "short") -> str | None:
    """The phrasing text of a cache hit (a ``Phrasing`` with style -> text descriptions)."""
    if hit is None:
        return None
    descs = getattr(hit, "descriptions", None)
    if isinstance(descs, Mapping) and descs:
        return descs.get(style) or next(iter(descs.values()))
    if isinstance(hit, str):
        return hit
    if isinstance(hit, Mapping):
        for key in ("text", "instruction", "phrasing"):
            if isinstance(hit.get(key), str):
                return hit[key]
        return None
    text = getattr(hit, "text", None)
    if isinstance(text, str):
        return text
    if isinstance(hit, (tuple, list)):
        strs = [x for x in hit if isinstance(x, str)]
        return strs[-1] if strs else None
    return None


def _load_cache(path: str | None) -> Any:
    if not path:
        return None
    p = Path(path)
    if not p.exists():
        raise LexibenchError(f"reference planner: phrasing file {p} does not exist")
    try:
        text = p.read_text()
        rows = ([json.loads(line) for line in text.splitlines() if line.strip()] if p.suffix == ".jsonl"
                else json.loads(text))
    except (OSError, json.JSONDecodeError) as exc:
        raise LexibenchError(f"reference planner: cannot read phrasings {p}: {exc}") from None
    try:
        from lexibench_plugins.lexicon.dataset.describe import PhrasingCache
    except ImportError:
        raise LexibenchError("reference planner: phrasings need plugins/lexicon/dataset/describe/ "
                             "(PhrasingCache), which is not installed") from None
    return PhrasingCache.from_descriptions(rows)


#: ``style`` value that phrases every step as "<label> the <object>": the wording the
#: code-conditioned policies' demo keyframes carry (``backbones.samples.subtask_instruction``),
#: for measuring how much the planner's description-style wording costs such a policy.
LABEL_STYLE = "label"


def label_phrasing(label: str, obj: str) -> str:
    """A step as the policies' training samples name it (e.g. "approach the drawer handle")."""
    from lexibench_plugins.backbones.samples import subtask_instruction

    return subtask_instruction(label, _words(obj))


def closed_finger_opening(observation: Observation) -> float | None:
    """Summed finger opening (m) of a gripper commanded closed; None when it is open or the
    proprioception lacks the finger positions."""
    proprio = observation.proprio or {}
    fingers = proprio.get("finger_positions")
    if proprio.get("gripper_open", True) or fingers is None:
        return None
    return float(np.sum(np.asarray(fingers, dtype=np.float64)))


def grasp_retry_target(actions: Sequence[str], grasp: int) -> int:
    """The step a lost grasp at ``grasp`` is retried from: its approach when one precedes it."""
    return grasp - 1 if grasp > 0 and actions[grasp - 1] == "approach" else grasp


class ReferencePlanner(Planner):
    """Offline PLAN from the reference action sequence; MONITOR by keyframe counts.

    Options: ``phrasings`` (a JSON/JSONL file of AtomAction description rows for the
    phrasing cache), ``style`` (the description style phrasing new steps, default short;
    ``label``: "<label> the <object>", the policies' training wording, see :data:`LABEL_STYLE`),
    ``keyframes_per_subtask`` (expected keyframes of a subtask, default 1), ``prior``
    (``reference`` or ``instruction``: the decomposition prior to start from),
    ``grasp_check`` (RETRY a grasp whose fingers closed on nothing, default off) and
    ``empty_grip_width`` (its threshold in metres, :data:`EMPTY_GRIP_WIDTH`).
    """

    needs_simulator = False
    needs_task = True  # reads the task library by the task's name or simulator id (see the module docstring)

    def __init__(self, phrasings: str | None = None, style: str = "short", keyframes_per_subtask: int = 1,
                 prior: str = "reference", grasp_check: bool = False, empty_grip_width: float = EMPTY_GRIP_WIDTH):
        if not isinstance(grasp_check, bool):
            raise LexibenchError(f"reference planner: grasp_check must be true or false, not {grasp_check!r}")
        if not 0.0 < float(empty_grip_width) < 0.08:
            raise LexibenchError("reference planner: empty_grip_width must be in (0, 0.08) metres "
                                 f"(the Panda opens to 0.08), not {empty_grip_width}")
        if prior not in ("reference", "instruction"):
            raise LexibenchError(f"reference planner: prior must be reference or instruction, not {prior!r}")
        if int(keyframes_per_subtask) < 1:
            raise LexibenchError("reference planner: keyframes_per_subtask must be at least 1")
        self.phrasings = phrasings
        self.cache = _load_cache(phrasings)
        self.style = style
        self.keyframes_per_subtask = int(keyframes_per_subtask)
        self.initial_prior = prior
        self.prior = prior
        self.grasp_check = grasp_check
        self.empty_grip_width = float(empty_grip_width)
        self.context: EpisodeContext | None = None
        self._reference: tuple[list[str], list[str]] | None = None

    # ------------------------------------------------------------------ PLAN

    def word_plan(self, labels: Sequence[str], objects: Sequence[str], task: str, instruction: str,
                  style: str | None = None) -> list[str]:
        """The instruction of every step of a plan, worded as this planner words them at
        evaluation (:func:`phrase_plan` with its phrasing cache; ``style`` defaults to its own)."""
        return phrase_plan(labels, objects, task, instruction, cache=self.cache, style=style or self.style)

    def reset(self, context: EpisodeContext) -> None:
        """Start an episode: read the task's reference sequence once (the env was just reset)."""
        self.context = context
        self.prior = self.initial_prior
        self._reference = self._reference_sequence(context)

    def switch_prior(self) -> bool:
        """Swap the decomposition prior (reference sequence <-> instruction rules); True if it changed."""
        if self._reference is None:
            return False  # only one prior is available
        self.prior = "instruction" if self.prior == "reference" else "reference"
        return True

    def _env(self, context: EpisodeContext | None) -> Any:
        sim = getattr(context, "simulator", None) if context is not None else None
        if sim is None:
            return None
        env = getattr(sim, "env", None)
        return getattr(env, "unwrapped", env)

    def _ms_task(self, sim_task: str) -> Any:
        # The ManiSkill simulator has imported its task library before the first episode;
        # importing it here for another simulator would cost seconds and find nothing.
        lib = sys.modules.get("lexibench_plugins.maniskill.tasks")
        if lib is None:
            return None
        try:
            return lib.get_task(sim_task)
        except Exception:  # not a task of the library: the instruction rules stand in
            return None

    def _reference_sequence(self, context: EpisodeContext | None) -> tuple[list[str], list[str]] | None:
        if context is None or not context.task.sim_task:
            return None
        ms = self._ms_task(context.task.sim_task)
        if ms is None:
            return None
        env = self._env(context)
        if callable(ms.phases) or callable(ms.phase_objects):
            if env is None:
                return None  # the sequence depends on the scene: decompose the instruction instead
            labels, objects = list(ms.phases_for(env)), list(ms.phase_objects_for(env))
        else:
            labels, objects = list(ms.phases), list(ms.phase_objects)
        if not labels:
            return None
        objects = (objects + [""] * len(labels))[: len(labels)]
        return labels, objects

    def sequence(self, instruction: str) -> tuple[list[str], list[str], str]:
        """(labels, objects, prior used) of the current decomposition prior."""
        if self.prior == "reference" and self._reference is not None:
            return list(self._reference[0]), list(self._reference[1]), "reference"
        labels, objects = decompose_instruction(instruction)
        return labels, objects, "instruction"

    def plan(self, instruction: str, observation: Observation, context: Mapping[str, Any]) -> list[Subtask]:
        """The phrased reference plan; with ``context["extend"]`` only the steps after the completed ones."""
        labels, objects, _ = self.sequence(instruction)
        task = self.context.task.name if self.context is not None else ""
        if self.style == LABEL_STYLE:
            texts = [label_phrasing(lab, obj) for lab, obj in zip(labels, objects)]
        else:
            texts = phrase_plan(labels, objects, task, instruction, self.cache, self.style)
        steps = [Subtask(instruction=text, action=lab, object=_words(obj))
                 for text, lab, obj in zip(texts, labels, objects)]
        if context.get("extend"):
            return steps[len(context.get("completed") or []):]
        return steps

    # --------------------------------------------------------------- MONITOR
    def monitor(self, observation: Observation, plan: Sequence[Subtask], active: int, trigger: str,
                state: Mapping[str, Any]) -> MonitorDecision:
        """RETRY a lost grasp (with ``grasp_check``); else NEXT after the subtask's expected keyframes,
        else CONTINUE."""
        if self.grasp_check:
            lost = self.lost_grasp(observation, plan, active)
            if lost is not None:
                return lost
        elapsed = int(state.get("elapsed_keyframes", 0))
        if elapsed >= self.keyframes_per_subtask:
            return MonitorDecision(Decision.NEXT, None, f"{elapsed} keyframes spent, expected {self.keyframes_per_subtask}")
        return MonitorDecision(Decision.CONTINUE, None, f"{elapsed} of {self.keyframes_per_subtask} keyframes")

    def lost_grasp(self, observation: Observation, plan: Sequence[Subtask], active: int) -> MonitorDecision | None:
        """RETRY from the approach of the last grasp at or before ``active`` when the gripper is
        closed on nothing; None when no grasp precedes the step or the fingers hold something."""
        actions = [st.action for st in plan]
        grasps = [k for k in range(min(active, len(plan) - 1) + 1) if actions[k] == "grasp"]
        opening = closed_finger_opening(observation)
        if not grasps or opening is None or opening >= self.empty_grip_width:
            return None
        g = grasps[-1]
        return MonitorDecision(Decision.RETRY, grasp_retry_target(actions, g),
                               f"gripper closed on nothing ({1000.0 * opening:.1f} mm) since grasp step {g}")

    def describe(self) -> dict[str, Any]:
        """Configuration for the manifest."""
        out = {"planner": "reference", "phrasings": self.phrasings, "style": self.style,
               "keyframes_per_subtask": self.keyframes_per_subtask, "prior": self.initial_prior}
        if self.grasp_check:
            out.update(grasp_check=True, empty_grip_width=self.empty_grip_width)
        return out

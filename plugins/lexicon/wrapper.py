"""The LexiconVLA policy: a planner, the scene-aware adapter and a backbone, composed (paper Sec. 4.2).

Per episode: PLAN on the first observation (the task instruction and the front/wrist
views), then per keyframe the scheduler (:mod:`.scheduler`) updates its counters, monitors
when a trigger fires and applies the skill; the codes of the active subtask are retrieved
when its key (index, instruction) changes and reused otherwise (paper, "Lexicon entry
reuse"); the backbone acts on the latest observation with the subtask instruction and the
cached codes.

``retriever(observation_at_subtask_start, subtask_instruction)`` returns
``(global_index, detail_indices, global_code, detail_codes)``: the adapter's predicted
indices and the frozen lexicon's code vectors. The backbone gets them one of three ways:

- ``act_with_codes(observation, subtask_instruction, codes, global_history)`` when it has
  that method (``codes`` a :class:`SubtaskCodes`, ``global_history`` the global codes of the
  episode's earlier subtasks);
- a backbone whose ``model.injector`` exists (``plugins/backbones`` ``BackbonePolicy`` trained
  with ``--subtask-codes``) gets plain ``act`` on the observation with
  ``extras["lexicon"] = {"subtask_instruction", "global_code", "detail_codes", "code_history"}``
  and the task instruction kept (with ``no_codebooks`` only the subtask instruction: the
  subtask-only control trained with ``--subtask-only``);
- any other backbone gets plain ``act`` on the observation whose instruction is replaced by
  the subtask instruction (it cannot take codes).

Ablation switches (wrapper options): ``no_planner`` (codes retrieved once from the full task
instruction, a single pass without MONITOR; ``planner: false`` is the same), ``no_codebooks``
(subtask instructions only, no retrieval), ``no_global`` / ``no_detail`` (that part of the
codes is withheld: None, and no global-code history without the global codebook). Any field
of :class:`~.scheduler.SchedulerConfig` (e.g. ``max_calls``) may be overridden too.

Privilege: a planner with ``needs_simulator = True`` (the privileged monitor) makes this
policy privileged so that the runner hands over the simulator, and a planner with
``needs_task = True`` (one that reads the task library by the task's name or simulator id)
makes it ``sees_task``; only the planner receives either: the backbone is reset with
:func:`lexibench.interfaces.context_for` (for a learned backbone the public context: no
simulator, no task identity) and sees nothing but its observations.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from lexibench.errors import LexibenchError
from lexibench.interfaces import (MONITOR_INFO, SUBTASK_INFO, EpisodeContext, KeyframeAction, Observation, Planner,
                                  Policy, Subtask, Wrapper, context_for, subtask_info)

from .scheduler import Scheduler, SchedulerConfig

__all__ = ["SubtaskCodes", "LexiconVLAPolicy", "LexiconVLAWrapper", "Retriever"]

#: (observation, subtask instruction) -> (global_index, detail_indices, global_code, detail_codes)
Retriever = Callable[[Observation, str], tuple[Any, Any, Any, Any]]

_SWITCHES = ("no_planner", "no_codebooks", "no_global", "no_detail")
#: ``codebook_variant`` is read by the artifact pipeline (pipeline.py: which VQAA variant the
#: arm's adapter and policy are built on); the wrapper itself only needs the resulting paths.
_OTHER_OPTIONS = ("retriever", "adapter", "lexicon", "planner", "codebook_variant")


@dataclass
class SubtaskCodes:
    """The lexicon entries retrieved for one subtask (None where the codebook is ablated)."""

    global_index: Any
    detail_indices: Any
    global_code: Any
    detail_codes: Any
    key: tuple[int, str] = (0, "")
    step: int = 0  # keyframe at which they were retrieved

    def summary(self) -> dict[str, Any]:
        """Indices only, JSON-ready (the code vectors stay out of the episode record)."""
        return {"global_index": _ints(self.global_index), "detail_indices": _ints(self.detail_indices),
                "key": [self.key[0], self.key[1]], "step": self.step}


def _ints(x: Any) -> Any:
    if x is None:
        return None
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    arr = np.asarray(x).reshape(-1)
    vals = [int(v) for v in arr]
    return vals[0] if len(vals) == 1 and np.ndim(x) == 0 else vals


def _vector(x: Any, ndim: int) -> Any:
    """A code as a numpy array of ``ndim`` dimensions (the adapter may keep a batch axis)."""
    if x is None:
        return None
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    arr = np.asarray(x, dtype=np.float32)
    while arr.ndim > ndim and arr.shape[0] == 1:
        arr = arr[0]
    return arr


def _conditioning_route(backbone: Policy) -> str:
    """How the backbone takes codes: ``act_with_codes``, ``extras`` (a BackbonePolicy whose model has an
    injector reads ``observation.extras["lexicon"]``) or ``instruction`` (it cannot: subtask instruction only)."""
    if callable(getattr(backbone, "act_with_codes", None)):
        return "act_with_codes"
    model = getattr(backbone, "model", None)
    if model is not None and getattr(model, "injector", None) is not None:
        return "extras"
    return "instruction"


class LexiconVLAPolicy(Policy):
    """LexiconVLA around ``backbone``: plan, monitor, retrieve codes, execute (see the module docstring)."""

    privileged = False  # set per instance from the planner (monitor-only privilege)

    def __init__(self, backbone: Policy, planner: Planner | None, retriever: Retriever | None,
                 options: Mapping[str, Any] | None = None):
        opts = dict(options or {})
        known = set(_SWITCHES) | set(_OTHER_OPTIONS) | set(SchedulerConfig.__dataclass_fields__)
        unknown = sorted(set(opts) - known)
        if unknown:
            raise LexibenchError(f"lexiconvla: unknown wrapper option(s) {unknown} (known: {sorted(known)})")
        for k in _SWITCHES:
            if k in opts and not isinstance(opts[k], bool):
                raise LexibenchError(f"lexiconvla: option {k} must be true or false, got {opts[k]!r}")
        if "planner" in opts and not isinstance(opts["planner"], bool):
            raise LexibenchError(f"lexiconvla: option planner must be true or false, got {opts['planner']!r}")
        self.no_planner = bool(opts.get("no_planner", False) or opts.get("planner", True) is False)
        self.no_codebooks = bool(opts.get("no_codebooks", False))
        self.no_global = bool(opts.get("no_global", False))
        self.no_detail = bool(opts.get("no_detail", False))
        if self.no_global and self.no_detail and not self.no_codebooks:
            raise LexibenchError("lexiconvla: no_global and no_detail together leave no codes: use no_codebooks")
        if planner is None and not self.no_planner:
            raise LexibenchError("lexiconvla: a planner is needed unless no_planner is set")
        if retriever is None and not self.no_codebooks:
            raise LexibenchError("lexiconvla: a code retriever (the adapter) is needed unless no_codebooks is set")
        self.backbone = backbone
        self.planner = None if self.no_planner else planner
        self.retriever = None if self.no_codebooks else retriever
        self.options = {k: v for k, v in opts.items() if k != "retriever"}
        self.config = SchedulerConfig.from_options({**opts, "monitoring": not self.no_planner})
        self._planned_scheduler = self.scheduler = Scheduler(self.planner, self.config)
        # the diagnostic probe's isolated atoms: one given subtask, no planner, no monitor
        self._atom_scheduler = Scheduler(None, SchedulerConfig.from_options({**opts, "monitoring": False}))
        self._fixed_plan: list[Subtask] | None = None
        self.privileged = bool(getattr(self.planner, "needs_simulator", False))
        self.sees_task = bool(getattr(self.planner, "needs_task", False))
        self._route = _conditioning_route(backbone)
        self._uses_injector = self._route != "instruction"
        self._context: EpisodeContext | None = None
        self._started = False
        self._codes: SubtaskCodes | None = None
        self._history: list[Any] = []
        self._plan_version = -1
        self._last_monitor: dict[str, Any] = {}

    # ----------------------------------------------------------------- episode
    def reset(self, context: EpisodeContext) -> None:
        """Start an episode: the backbone never sees the simulator; codes and history are cleared."""
        self._context = context
        self.scheduler, self._fixed_plan = self._planned_scheduler, None
        self.backbone.reset(context_for(self.backbone, dataclasses.replace(context, simulator=None)))
        if self.planner is not None:
            self.planner.reset(context if self.privileged else dataclasses.replace(context, simulator=None))
        self._started = False
        self._codes = None
        self._history = []
        self._plan_version = -1
        self._last_monitor = {}

    def reset_subtask(self, context: EpisodeContext, subtask: Subtask) -> None:
        """Start an isolated atom (``lexibench probe``): the plan is ``subtask`` alone, not
        monitored; its codes are retrieved from the first observation as for any subtask."""
        self.reset(context)
        self.scheduler, self._fixed_plan = self._atom_scheduler, [subtask]

    def act(self, observation: Observation) -> KeyframeAction:
        """One keyframe: schedule, retrieve codes if the subtask key changed, execute the backbone."""
        if self._context is None:
            raise LexibenchError("LexiconVLAPolicy.act() before reset()")
        instruction = self._context.instruction or observation.instruction
        sched = self.scheduler
        if not self._started:
            ctx = {"task": self._context.task, "episode_key": self._context.episode_key,
                   "env_seed": self._context.env_seed}
            plan = [Subtask(instruction=instruction)] if self.no_planner else self._fixed_plan
            sched.start(instruction, observation, ctx, plan=plan)
            self._started = True
            self._last_monitor = {"decision": "PLAN", "reason": "initial plan" if plan is None else
                                  ("isolated atom" if self._fixed_plan else "single pass"),
                                  "trigger": "reset", "step": 0}
        else:
            entry = sched.after_keyframe(observation)
            if entry is not None:
                self._last_monitor = {"decision": entry.decision, "reason": entry.reason, "trigger": entry.trigger,
                                      "step": entry.step, "requested": entry.requested, "target": entry.target}
        active = sched.active
        retrieved = False
        if self.retriever is not None and (self._codes is None or self._codes.key != sched.subtask_key()):
            if self._codes is not None and self._codes.global_code is not None:
                self._history.append(self._codes.global_code)  # the earlier subtasks' global codes (causal)
            self._codes = self._retrieve(observation, active.instruction, sched.subtask_key(), sched.state.keyframe)
            retrieved = True
        action = self._execute(observation, active.instruction)
        if not isinstance(action, KeyframeAction):
            raise LexibenchError(f"the backbone returned {type(action).__name__}, not a KeyframeAction")
        info = dict(action.info or {})
        info[SUBTASK_INFO] = subtask_info(sched.active_index, active)
        info[MONITOR_INFO] = dict(self._last_monitor)
        info["scheduler"] = {"calls": sched.calls, "monitoring": sched.monitoring,
                             "completed": sched.completed(), "elapsed_keyframes": sched.state.elapsed}
        if self._codes is not None:
            info["codes"] = {**self._codes.summary(), "retrieved": retrieved}
        elif not self.no_codebooks:
            info["codes"] = None
        if sched.state.plan_version != self._plan_version:
            self._plan_version = sched.state.plan_version
            info["plan"] = [subtask_info(i, st) for i, st in enumerate(sched.plan)]
        action.info = info
        return action

    def _execute(self, observation: Observation, instruction: str) -> KeyframeAction:
        codes = self._codes
        if self._route == "act_with_codes" and codes is not None:
            return self.backbone.act_with_codes(observation, instruction, codes, list(self._history))
        if self._route == "extras":
            lex: dict[str, Any] = {"subtask_instruction": instruction}
            if codes is not None:
                lex["global_code"] = _vector(codes.global_code, 1)
                lex["detail_codes"] = _vector(codes.detail_codes, 2)
                lex["code_history"] = [_vector(h, 1) for h in self._history] if codes.global_code is not None else []
            return self.backbone.act(dataclasses.replace(observation, extras={**observation.extras, "lexicon": lex}))
        # a backbone that cannot take codes: the subtask instruction replaces the task's
        return self.backbone.act(dataclasses.replace(observation, instruction=instruction))

    def _retrieve(self, observation: Observation, instruction: str, key: tuple[int, str], step: int) -> SubtaskCodes:
        out = self.retriever(observation, instruction)
        try:
            g_idx, d_idx, g_code, d_codes = out
        except (TypeError, ValueError):
            raise LexibenchError("lexiconvla: the retriever must return (global_index, detail_indices, "
                                 "global_code, detail_codes)") from None
        if self.no_global:
            g_idx = g_code = None
        if self.no_detail:
            d_idx = d_codes = None
        return SubtaskCodes(g_idx, d_idx, g_code, d_codes, key=key, step=step)

    # ------------------------------------------------------------- provenance
    def bind_spec(self, spec: dict[str, Any] | None) -> None:
        """Keep the simulator's spec and hand it to the wrapped backbone."""
        super().bind_spec(spec)
        self.backbone.bind_spec(spec)

    def describe(self) -> dict[str, Any]:
        """Wrapper, scheduler, planner, retriever and backbone configuration for the manifest."""
        retr = self.retriever
        return {
            "wrapper": "lexiconvla",
            "options": {k: v for k, v in self.options.items() if isinstance(v, (str, int, float, bool))},
            "scheduler": dataclasses.asdict(self.config),
            "privileged_monitor": self.privileged,
            "code_injection": self._uses_injector and retr is not None,
            "conditioning": self._route,
            "planner": self.planner.describe() if self.planner is not None else None,
            "retriever": (retr.describe() if callable(getattr(retr, "describe", None))
                          else (type(retr).__name__ if retr is not None else None)),
            "backbone": self.backbone.describe(),
        }

    def close(self) -> None:
        """Close the backbone and the planner."""
        self.backbone.close()
        close = getattr(self.planner, "close", None)
        if callable(close):
            close()


def default_adapter_dir() -> str:
    """Where ``train codebook`` + ``train adapter`` put the default adapter: ``<artifacts>/vqaa/default/adapter``."""
    from .codes import default_lexicon_dir

    return str(default_lexicon_dir() / "adapter")


class ObservationRetriever:
    """:class:`.adapter.CodeRetriever` (camera images -> codes) called with an observation."""

    def __init__(self, retriever: Any, adapter_dir: str, lexicon_dir: str):
        self.retriever = retriever
        self.adapter_dir, self.lexicon_dir = adapter_dir, lexicon_dir

    def __call__(self, observation: Observation, instruction: str):
        images = {cam: v["rgb"] for cam, v in (observation.cameras or {}).items() if "rgb" in v}
        return self.retriever(images, instruction)

    def describe(self) -> dict[str, Any]:
        """Checkpoints for the manifest."""
        return {"adapter": self.adapter_dir, "lexicon": self.lexicon_dir}


def _load_adapter_retriever(options: Mapping[str, Any]) -> Retriever:
    """The frozen scene-aware adapter + frozen codebooks (``adapter`` / ``lexicon`` options)."""
    from pathlib import Path

    adapter_dir = str(options.get("adapter") or default_adapter_dir())
    if not Path(adapter_dir).exists():
        raise LexibenchError(f"lexiconvla: no scene-aware adapter at {adapter_dir}: train the codebooks and the "
                             "adapter (`lexibench train codebook`, `lexibench train adapter`) or pass wrapper option "
                             "adapter=DIR; no_codebooks=true runs without codes")
    from .adapter import CodeRetriever, load_adapter  # torch loads here, not at plugin import
    from .vqaa.api import FrozenLexicon

    model, meta = load_adapter(adapter_dir)
    lexicon_dir = str(options.get("lexicon") or meta.get("lexicon") or "")
    if not lexicon_dir:
        raise LexibenchError(f"lexiconvla: the adapter at {adapter_dir} names no codebook checkpoint; pass wrapper "
                             "option lexicon=DIR")
    return ObservationRetriever(CodeRetriever(model, FrozenLexicon.load(lexicon_dir)), adapter_dir, lexicon_dir)


class LexiconVLAWrapper(Wrapper):
    """The ``lexiconvla`` wrapper plugin: builds :class:`LexiconVLAPolicy` from the arm's options."""

    def wrap(self, policy: Policy, planner: Planner | None, options: Mapping[str, Any]) -> Policy:
        """Wrap ``policy``; without a planner the ``reference`` planner is used (unless no_planner)."""
        opts = dict(options or {})
        if getattr(policy, "privileged", False):
            raise LexibenchError(f"lexiconvla wraps learned policies: {type(policy).__name__} is privileged (it reads "
                                 "the simulator), and the wrapper hands its backbone only observations")
        no_planner = bool(opts.get("no_planner", False) or opts.get("planner", True) is False)
        if planner is None and not no_planner:
            from lexibench.plugins import get_registry

            planner = get_registry().build("planner", "reference")
        retriever = opts.get("retriever")
        if retriever is None and not opts.get("no_codebooks", False):
            retriever = _load_adapter_retriever(opts)
        return LexiconVLAPolicy(policy, planner, retriever, opts)

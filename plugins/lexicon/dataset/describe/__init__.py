"""Eight phase-level English descriptions per atomic-action segment (issue 5, paper Appendix
"Dataset Construction and Annotation Pipeline", "Language annotation and dataset assembly").

The paper has GPT-4o write eight descriptions for every phase, one per style (short, clear,
object focused, goal focused, detailed, abstract, natural, instructional), from the
phase-description prompt of Appendix "Prompt Templates". Here the default generator is a
template grammar that follows the same prompt's requirements, so the dataset builds with no
network access:

- each description is correct for its phase only (the verb, manner and completion phrases
  come from the paper's definition of that label in Appendix "Atomic-Action Standard");
- it names the action and, where the task metadata gives them, the manipulated object and
  the local target (a place phase's support, the thing a held tool pushes);
- it never invents details: the only object words it uses are the context's object and
  target; everything else is generic ("the gripper", "its support", "the hinge" where the
  label's definition implies one);
- a label repeated in one task is told apart by its phase context, as the prompt asks
  ("distinguish the target phase using its phase index and neighbouring labels"):
  continuation wording when a neighbour has the same label, "after the lift" / "ready for
  the push" clauses, and an ordinal when the whole context repeats (the third cup of a
  place-cups episode);
- the eight styles differ in wording and in form (terse imperative, imperative with manner,
  a passive object-first sentence, a goal statement, a long sentence with the neighbouring
  phases, an object-free abstract line, a conversational line, a step with its completion
  criterion), deterministic given ``seed`` and varied across seeds.

:class:`~lexibench_plugins.lexicon.dataset.llm.EndpointDescriber` sends the paper's prompt
to an OpenAI-compatible endpoint instead and falls back to these templates on any error;
:func:`make_describer` picks one. :class:`PhrasingCache` indexes the stored phrasings for the
planner (issue 8).

Deviation from the paper: templates rather than GPT-4o by default (no network, no key in
CI). Configure an endpoint (``LEXIBENCH_LLM_BASE_URL``, ``LEXIBENCH_LLM_MODEL``,
``LEXIBENCH_LLM_API_KEY``) and build with ``--describer endpoint`` to restore the original.

Modules: :mod:`.labels` (styles, nouns, label families; the labels and definitions come from
:mod:`lexibench_plugins.maniskill.atomic_actions`), :mod:`.grammar` (the templates and the
describer interface), :mod:`.cache` (:class:`PhrasingCache`).
"""

from .cache import Phrasing, PhrasingCache
from .grammar import (PhaseContext, TemplateDescriber, describe_phase, describe_task, make_describer, noun_phrase,
                      object_words, phase_contexts)
from .labels import (CARRY_LABELS, DEFAULT_OBJECT, DEFINITIONS, HELD_LABELS, LABELS, NOUNS, RELEASE_LABELS, STYLES,
                     TOOL_LABELS)

__all__ = ["CARRY_LABELS", "DEFAULT_OBJECT", "DEFINITIONS", "HELD_LABELS", "LABELS", "NOUNS", "PhaseContext",
           "Phrasing", "PhrasingCache", "RELEASE_LABELS", "STYLES", "TOOL_LABELS", "TemplateDescriber",
           "describe_phase", "describe_task", "make_describer", "noun_phrase", "object_words", "phase_contexts"]

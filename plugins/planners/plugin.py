"""The lexibench plugin for planners and monitors (entry point ``planners`` in group ``lexibench``).

Factories import their modules when called.
"""

from __future__ import annotations

from lexibench.hookspecs import hookimpl


@hookimpl
def register_planners(register):
    """Register the planners (PLAN + MONITOR)."""
    # --- each planner registers here (one line each, lazy factories) ---
    register("reference", _reference, "offline PLAN from the task's reference action sequence; MONITOR by keyframe counts")
    register("privileged", _privileged, "reference PLAN; MONITOR from the simulator's phase predicates (error_rate)")
    register("openai", _openai, "PLAN and MONITOR through an OpenAI-compatible chat-completions endpoint")


def _reference(**options):
    from .reference import ReferencePlanner

    return ReferencePlanner(**options)


def _privileged(**options):
    from .privileged import PrivilegedPlanner

    return PrivilegedPlanner(**options)


def _openai(**options):
    from .openai_planner import OpenAIPlanner

    return OpenAIPlanner(**options)

"""The lexibench plugin for planners and monitors (entry point ``planners`` in group ``lexibench``).

Factories import their modules when called.
"""

from __future__ import annotations

from lexibench.hookspecs import hookimpl
from lexibench.options import lazy_factory


@hookimpl
def register_planners(register):
    """Register the planners (PLAN + MONITOR)."""
    # --- each planner registers here (one line each, lazy factories) ---
    register("reference", _reference, "offline PLAN from the task's reference action sequence; MONITOR by keyframe counts")
    register("privileged", _privileged, "reference PLAN; MONITOR from the simulator's phase predicates (error_rate)")
    register("openai", _openai, "PLAN and MONITOR through an OpenAI-compatible chat-completions endpoint")


_reference = lazy_factory(f"{__package__}.reference:ReferencePlanner")
_privileged = lazy_factory(f"{__package__}.privileged:PrivilegedPlanner")
_openai = lazy_factory(f"{__package__}.openai_planner:OpenAIPlanner")

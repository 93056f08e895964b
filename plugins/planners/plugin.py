"""The lexibench plugin for planners and monitors (entry point ``planners`` in group ``lexibench``).

Factories import their modules when called.
"""

from __future__ import annotations

from lexibench.hookspecs import hookimpl


@hookimpl
def register_planners(register):
    """Register the planners (PLAN + MONITOR)."""
    # --- each planner registers here (one line each, lazy factories) ---

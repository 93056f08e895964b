"""The lexibench plugin for the policy backbones (entry point ``backbones`` in group ``lexibench``).

Factories import their modules when called, so loading the plugin imports no torch model code.
"""

from __future__ import annotations

from lexibench.hookspecs import hookimpl


@hookimpl
def register_backbones(register):
    """Register the trainable keyframe backbones."""
    # --- each backbone registers here (one line each, lazy factories) ---


@hookimpl
def register_commands(cli):
    """Attach the backbones' click commands (``train policy``) to the ``lexibench`` group."""
    # --- the training command is attached here ---

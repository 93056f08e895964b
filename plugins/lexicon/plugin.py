"""The lexibench plugin for the LexiconVLA lexicon (entry point ``lexicon`` in group ``lexibench``).

Commands are attached lazily: loading the plugin imports no torch model code.
"""

from __future__ import annotations

from lexibench.hookspecs import hookimpl


@hookimpl
def register_commands(cli):
    """Attach the lexicon's click commands (train, analyze, ...) to the ``lexibench`` group."""
    # --- each lexicon module attaches its commands here (one line each, lazy imports) ---
    from .commands_vqaa import attach as attach_vqaa  # VQAA: `train codebook`, `analyze codebook`

    attach_vqaa(cli)

"""Planners and monitors for LexiconVLA (reference, privileged, OpenAI-compatible)."""

"""Tests of the planner plugins (reference, privileged, openai)."""

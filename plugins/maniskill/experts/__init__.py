"""Scripted experts for the ManiSkill task library (one module per task or family).

Each module exposes generator functions ``expert(sim) -> Iterator[ExpertKeyframe]`` that
read privileged state from ``sim.env`` and yield keyframes tagged with atomic-action
phases; :mod:`.common` holds the shared pieces, :mod:`.policy` the ``expert`` backbone and
:mod:`.runner` the episode driver used by ``lexibench demos``. Importing this package
imports no simulator code.
"""

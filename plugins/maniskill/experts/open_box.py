"""Scripted expert for OpenBox-v1: grasp the lid's tab from above, flip the lid open."""

from __future__ import annotations

from typing import Any, Iterator

from ..tasks.base import ExpertKeyframe
from .common import unwrap
from .parts_hinges import tab_flip_open


def expert(sim: Any) -> Iterator[ExpertKeyframe]:
    """approach (over the tab) -> grasp (tab) -> flip-open (lid)."""
    env = unwrap(sim)
    yield from tab_flip_open(env, env.box, env.SPEC, "tab", env.TAB.top(env.SPEC), env.GRASP_DEPTH, env.TARGET,
                             pretilt=env.PRETILT, steps=env.STEPS)

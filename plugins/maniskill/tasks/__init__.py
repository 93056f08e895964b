"""The ManiSkill task library: one module per task (or per family of wrapped built-ins)."""

import importlib
import pkgutil

from .base import TASKS, ExpertKeyframe, MSTask, get_task, register_task

__all__ = ["TASKS", "ExpertKeyframe", "MSTask", "get_task", "register_task", "load_all"]

_loaded = False


def load_all() -> None:
    """Import every task module in this package once, so each registers its tasks."""
    global _loaded
    if _loaded:
        return
    for mod in pkgutil.iter_modules(__path__):
        if mod.name != "base":
            importlib.import_module(f"{__name__}.{mod.name}")
    _loaded = True

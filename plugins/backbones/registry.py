"""Which trainable keyframe model each backbone name is (no torch imported here: the plugin
loads cheaply).

Built-in models are listed in :data:`BACKBONE_MODULES`: each module defines
``MODEL_CLASS``, a :class:`~.base.KeyframeBackbone` subclass whose ``config_cls`` is its
config dataclass. Third-party packages add models through the ``register_keyframe_models``
hook (``lexibench.hookspecs``); ``plugin.py`` registers one ``lexibench`` backbone per
model, and ``lexibench train policy --backbone NAME`` trains any of them.
"""

from __future__ import annotations

import importlib
import inspect
from functools import lru_cache
from typing import Any

from lexibench.errors import LexibenchError

#: backbone name -> (module, one-line description). Add a line to add a built-in backbone.
BACKBONE_MODULES: dict[str, tuple[str, str]] = {
    "rvt": ("lexibench_plugins.backbones.rvt", "RVT-style: 5 orthographic virtual views, per-view then cross-view attention"),
    "rvt2": ("lexibench_plugins.backbones.rvt2", "RVT-2-style: 3 views, coarse-to-fine zoom, autoregressive rotation"),
    "peract": ("lexibench_plugins.backbones.peract", "PerAct-style: voxel grid, 3D patches, Perceiver latents with language tokens, voxel Q-values"),
    "bridgevla": ("lexibench_plugins.backbones.bridgevla", "BridgeVLA-style: frozen pretrained encoders over 3 orthographic RGB views, convex-upsampled heatmaps, coarse-to-fine"),
    "bridgevla_pp": ("lexibench_plugins.backbones.bridgevla_pp", "BridgeVLA++-style: BridgeVLA plus a memory of earlier keyframes' features in the episode"),
}


@lru_cache(maxsize=1)
def third_party() -> dict[str, tuple[Any, str, str]]:
    """name -> (class or "module:Class", description, plugin) of every model registered
    through ``register_keyframe_models`` by the installed plugins (loaded once)."""
    from lexibench.plugins import load_plugin_manager

    pm, _dists, failed = load_plugin_manager()
    found: dict[str, tuple[Any, str, str]] = {}
    for impl in pm.hook.register_keyframe_models.get_hookimpls():
        if impl.plugin_name in failed:
            continue

        def register(name: str, model: Any, description: str = "", _plugin: str = impl.plugin_name) -> None:
            if not isinstance(name, str) or not name or any(c.isspace() for c in name):
                raise LexibenchError(f"plugin {_plugin!r} registered a keyframe model with an invalid name {name!r}")
            if name in BACKBONE_MODULES or name in found:
                owner = found[name][2] if name in found else "backbones"
                raise LexibenchError(f"keyframe model {name!r} is registered twice: by {owner!r} and by {_plugin!r}")
            if not (isinstance(model, str) and ":" in model) and not inspect.isclass(model):
                raise LexibenchError(f"plugin {_plugin!r} registered keyframe model {name!r} as {model!r}: "
                                     "give the model class or 'package.module:ClassName'")
            if not description:
                doc = inspect.getdoc(model) if inspect.isclass(model) else ""
                description = doc.splitlines()[0] if doc else ""
            found[name] = (model, description, _plugin)

        impl.function(register=register)
    return found


def descriptions() -> dict[str, str]:
    """Every trainable backbone name -> its one-line description."""
    out = {k: v[1] for k, v in BACKBONE_MODULES.items()}
    out.update({k: v[1] for k, v in third_party().items()})
    return out


def names() -> list[str]:
    """Every trainable backbone name (built-in and third-party)."""
    return sorted(descriptions())


def model_class(name: str):
    """The :class:`~.base.KeyframeBackbone` subclass of backbone ``name``."""
    if name in BACKBONE_MODULES:
        return importlib.import_module(BACKBONE_MODULES[name][0]).MODEL_CLASS
    entry = third_party().get(name)
    if entry is None:
        raise LexibenchError(f"unknown trainable backbone {name!r}; choose from {names()}")
    model = entry[0]
    if isinstance(model, str):
        module, _, attr = model.partition(":")
        try:
            model = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise LexibenchError(f"keyframe model {name!r} ({entry[0]}) cannot be loaded: "
                                 f"{type(exc).__name__}: {exc}".splitlines()[0]) from None
    from .base import KeyframeBackbone

    if not (inspect.isclass(model) and issubclass(model, KeyframeBackbone)):
        raise LexibenchError(f"keyframe model {name!r} from plugin {entry[2]!r} is not a KeyframeBackbone subclass")
    if not getattr(model, "name", ""):
        model.name = name
    return model

"""Which backbone lives in which module (no torch imported here: the plugin loads cheaply).

Each module named here defines ``MODEL_CLASS``: a :class:`~.base.KeyframeBackbone`
subclass whose ``config_cls`` is its config dataclass. ``plugin.py`` registers one
``lexibench`` backbone per entry; ``lexibench train policy --backbone NAME`` trains it.
"""

from __future__ import annotations

import importlib

from lexibench.errors import LexibenchError

#: backbone name -> (module, one-line description). Add a line to add a backbone.
BACKBONE_MODULES: dict[str, tuple[str, str]] = {
    "rvt": ("lexibench_plugins.backbones.rvt", "RVT-style: 5 orthographic virtual views, per-view then cross-view attention"),
    "rvt2": ("lexibench_plugins.backbones.rvt2", "RVT-2-style: 3 views, coarse-to-fine zoom, autoregressive rotation"),
    "peract": ("lexibench_plugins.backbones.peract", "PerAct-style: voxel grid, 3D patches, Perceiver latents with language tokens, voxel Q-values"),
    "bridgevla": ("lexibench_plugins.backbones.bridgevla", "BridgeVLA-style: frozen pretrained encoders over 3 orthographic RGB views, convex-upsampled heatmaps, coarse-to-fine"),
    "bridgevla_pp": ("lexibench_plugins.backbones.bridgevla_pp", "BridgeVLA++-style: BridgeVLA plus a memory of earlier keyframes' features in the episode"),
}


def names() -> list[str]:
    """Every trainable backbone name."""
    return sorted(BACKBONE_MODULES)


def model_class(name: str):
    """The :class:`~.base.KeyframeBackbone` subclass of backbone ``name``."""
    if name not in BACKBONE_MODULES:
        raise LexibenchError(f"unknown trainable backbone {name!r}; choose from {names()}")
    module = importlib.import_module(BACKBONE_MODULES[name][0])
    return module.MODEL_CLASS

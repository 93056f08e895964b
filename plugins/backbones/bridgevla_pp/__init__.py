"""``bridgevla_pp``: the BridgeVLA++-style backbone (BridgeVLA plus an episode memory; :mod:`.model`)."""

from .model import MODEL_CLASS, BridgeVLAPPBackbone, BridgeVLAPPConfig

__all__ = ["MODEL_CLASS", "BridgeVLAPPBackbone", "BridgeVLAPPConfig"]

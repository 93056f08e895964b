"""``peract``: the PerAct-style backbone (:mod:`.model`) and its voxel network and config (:mod:`.network`)."""

from .model import MODEL_CLASS, PerActBackbone, gaussian_voxel_targets, target_voxels
from .network import PerActConfig

__all__ = ["MODEL_CLASS", "PerActBackbone", "PerActConfig", "gaussian_voxel_targets", "target_voxels"]

"""``rvt``: the RVT-style backbone and its config (:mod:`.model`)."""

from .model import MODEL_CLASS, RVT, RVTConfig

__all__ = ["MODEL_CLASS", "RVT", "RVTConfig"]

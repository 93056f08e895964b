"""``rvt2``: the RVT-2-style backbone and its config (:mod:`.model`)."""

from .model import MODEL_CLASS, RVT2, RVT2Config

__all__ = ["MODEL_CLASS", "RVT2", "RVT2Config"]

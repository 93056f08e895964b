"""``bridgevla``: the BridgeVLA-style backbone, its network and config, its heatmap pretraining.

- :mod:`.model`: :class:`BridgeVLABackbone` (the keyframe policy, ``MODEL_CLASS``)
- :mod:`.network`: :class:`BridgeVLAConfig` and the network
- :mod:`.modules`: the frozen image tower, token transformer, convex upsampling
- :mod:`.text`: the frozen text encoder's token embeddings
- :mod:`.pretrain`: ``lexibench train heatmaps`` (object-centre heatmap pretraining)
"""

from .model import MODEL_CLASS, BridgeVLABackbone, text_tokens
from .network import BridgeVLAConfig

__all__ = ["MODEL_CLASS", "BridgeVLABackbone", "BridgeVLAConfig", "text_tokens"]

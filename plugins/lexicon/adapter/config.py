"""The scene-aware adapter's configuration (paper defaults, CPU defaults) and file names."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any


from lexibench.errors import LexibenchError


CONFIG_FILE = "adapter_config.json"
WEIGHTS_FILE = "adapter.safetensors"
META_FILE = "adapter_meta.json"


@dataclass
class AdapterConfig:
    """Everything that defines an adapter; stored with its checkpoint."""

    cameras: tuple[str, ...] = ("front", "wrist")
    tokens_per_camera: int = 64  # an 8 x 8 grid
    text_positions: int = 77
    visual_dim: int = 112  # EfficientNet-Lite0 stride-16 channels (see encoders.py)
    text_dim: int = 384  # all-MiniLM-L6-v2
    global_codebook_size: int = 36  # K_g (taken from the lexicon when trained)
    detail_codebook_size: int = 192  # K_d
    num_detail_codes: int = 9  # N_d
    use_global: bool = True
    use_detail: bool = True
    # Transformer (CPU-sized; AdapterConfig.paper() = 4 x 512 x 8)
    dim: int = 128
    layers: int = 2
    heads: int = 4
    ffn_mult: int = 4
    dropout: float = 0.1
    # training (paper: AdamW 3e-4, batch 64, 100 epochs, 3 warmup epochs, cosine; eta 0.05, lambda_d 1)
    lr: float = 3e-4
    weight_decay: float = 0.01
    batch_size: int = 64
    epochs: int = 30
    warmup_epochs: int = 3
    label_smoothing: float = 0.05
    lambda_detail: float = 1.0
    val_fraction: float = 0.15
    seed: int = 0

    @classmethod
    def paper(cls, **overrides: Any) -> "AdapterConfig":
        """The paper's sizes: 4 layers, 512-d, 8 heads, 100 epochs."""
        return cls(**{"dim": 512, "layers": 4, "heads": 8, "epochs": 100, **overrides})

    @property
    def sequence_length(self) -> int:
        """Visual tokens of every camera + text positions + 1 global + N_d detail queries (215)."""
        return len(self.cameras) * self.tokens_per_camera + self.text_positions + 1 + self.num_detail_codes

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["cameras"] = list(self.cameras)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "AdapterConfig":
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise LexibenchError(f"adapter config has unknown keys: {', '.join(sorted(unknown))}")
        d = dict(d)
        if "cameras" in d:
            d["cameras"] = tuple(d["cameras"])
        return cls(**d)

"""The VQAA configuration: one dataclass the model reads (and nothing else), stored in checkpoints.

Defaults follow the paper where it gives them (K_g = 36, K_d = 192, N_d = 9, d_c = 512, the
64-d gripper-state embedding, 10 Euler steps); hidden sizes are CPU-sized and configurable.
Loss weights, schedules and optimizer settings the paper does not state are our choices
(documented in ``docs/vqaa.md``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lexibench.errors import LexibenchError

#: Codebook-size multipliers of the paper's ablation (global/detail entries).
SIZE_MULTIPLIERS = {"x0.25": (9, 48), "x0.5": (18, 96), "x1": (36, 192), "x2": (72, 384)}


@dataclass
class VQAAConfig:
    """Everything that defines a VQAA model and its training recipe."""

    # --- codebooks (paper defaults) ---
    global_codebook_size: int = 36  # K_g
    detail_codebook_size: int = 192  # K_d
    num_detail_codes: int = 9  # N_d
    code_dim: int = 512  # d_c
    use_global_codebook: bool = True
    use_detail_codebook: bool = True
    nsvq_eps: float = 1e-12  # epsilon in the NSVQ noise scale
    # LayerNorm (no affine) on u_g and U_d before quantization: fixes the feature scale so the
    # encoder cannot outrun the codebook by inflating its outputs (not in the paper; see docs)
    code_norm: bool = True
    codebook_lr_mult: float = 1.0  # learning-rate multiplier of the codebooks
    # dead-code replacement (NSVQ reference: every ~1000 batches, threshold 0.01 uses per batch,
    # stopping well before the end); the period is CPU-sized
    replace_every: int = 100
    replace_threshold: float = 0.01
    replace_stop_fraction: float = 0.9  # no replacement after this fraction of the steps
    # from this fraction of the steps on (1.0: never) the code assignment settles: the trajectory
    # encoder (with P_g, P_d) and the codebooks stop learning and the usage counters restart, so
    # a later replacement counts the final features; a code it finds in use keeps its segments
    # and a re-seeded codeword (a training feature) keeps its own. Decoders and heads train on.
    # Set it a replacement period or more before replace_stop_fraction (not in the paper; docs/vqaa.md).
    # Defaults (code_norm, replacement every 100 to 0.9, freeze at 0.8, settle_passes): every code of
    # both codebooks in use at two seeds of the default model on the 51-task build (docs/vqaa.md)
    freeze_codes_fraction: float = 0.8
    # at the last replacement after the codes freeze (or at the freeze): up to this many passes over the
    # whole training set re-seed every codeword no segment selects with the worst-quantized
    # features of the set, so each code ends in use (0: off; not in the paper, docs/vqaa.md)
    settle_passes: int = 10
    replace_noise: float = 1e-3
    # "data": the last batch's worst-quantized inputs (default: on the 50-task build it keeps 35/36
    # and 125/192 codes in use on held-out segments at two seeds, against 23/36 and 25/192 with
    # "used", NSVQ's reference rule of a used code + noise; docs/vqaa.md)
    replace_from: str = "data"

    # --- trajectory encoder (CPU-sized) ---
    hidden_dim: int = 128  # d
    group_dim: int = 64  # width of each grouped projection before the channel encoder
    gripper_embed_dim: int = 64  # learned embedding of the binary gripper state (paper: 64)
    num_heads: int = 4
    encoder_layers: int = 2
    ffn_mult: int = 4
    dropout: float = 0.0
    rope_base: float = 10000.0

    # --- flow-matching decoder and gripper head ---
    decoder_layers: int = 2
    gripper_layers: int = 1
    euler_steps: int = 10

    # --- V3A ---
    use_v3a: bool = True
    visual_backbone: str = "efficientnet-lite0"  # or "dinov2"
    dinov2_path: str | None = None  # local directory of a DINOv2 checkpoint (transformers)
    dinov2_config: dict[str, Any] | None = None  # a Dinov2Config as a dict: random init (tests)
    image_size: int = 128
    lora_rank: int = 8
    lora_alpha: int = 16
    lora_dropout: float = 0.0
    lora_blocks_from: int = 8  # EfficientNet-Lite0: adapt blocks 8..15 and the head (0 = all)
    visual_dim: int = 128  # attention width of the visual-change encoder
    future_hidden: int = 512  # hidden width of MLP_future
    freeze_visual_fraction: float = 0.5  # the visual encoder (LoRA) is frozen after this fraction

    # --- loss weights (L_AA, L_VQAA) ---
    lambda_rot: float = 1.0
    lambda_grip: float = 0.5
    lambda_sep: float = 0.1
    lambda_ag: float = 0.5  # set to 0 once the visual encoder is frozen
    lambda_future: float = 0.5  # final value of the ramp
    future_ramp_fraction: float = 0.3  # lambda_future ramps linearly 0 -> lambda_future over this

    # --- optimization ---
    steps: int = 1500
    batch_size: int = 32
    lr: float = 3e-4
    weight_decay: float = 0.01
    warmup_steps: int = 100
    grad_clip: float = 1.0
    seed: int = 0
    log_every: int = 10
    save_every: int = 250

    # bookkeeping: the ablation variant this config came from
    variant: str = "default"

    def __post_init__(self) -> None:
        self._check_types_and_ranges()
        if not (self.use_global_codebook or self.use_detail_codebook):
            raise LexibenchError("VQAA needs at least one codebook (global or detail)")
        if self.visual_backbone not in ("efficientnet-lite0", "dinov2"):
            raise LexibenchError(f"unknown visual_backbone {self.visual_backbone!r} "
                                 "(choose efficientnet-lite0 or dinov2)")
        if self.hidden_dim % self.num_heads or (self.hidden_dim // self.num_heads) % 2:
            raise LexibenchError("hidden_dim must split into num_heads heads of even width (RoPE)")
        if self.replace_from not in ("used", "data"):
            raise LexibenchError(f"replace_from must be 'used' or 'data', not {self.replace_from!r}")
        for name in ("replace_stop_fraction", "freeze_codes_fraction", "freeze_visual_fraction"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not 0.0 <= value <= 1.0:
                raise LexibenchError(f"{name} must be a fraction between 0 and 1, not {value!r}")
        if not isinstance(self.settle_passes, int) or isinstance(self.settle_passes, bool) or self.settle_passes < 0:
            raise LexibenchError(f"settle_passes must be a whole number >= 0, not {self.settle_passes!r}")
        if self.visual_dim % self.num_heads:
            raise LexibenchError("visual_dim must be divisible by num_heads")

    #: Fields that may be 0 (the rest of the int fields must be >= 1); float fields that may be 0.
    _MAY_BE_ZERO_INT = ("warmup_steps", "seed", "log_every", "save_every", "lora_blocks_from", "replace_every")
    _MAY_BE_ZERO_FLOAT = ("weight_decay", "dropout", "lora_dropout", "replace_threshold", "replace_noise",
                          "lambda_rot", "lambda_grip", "lambda_sep", "lambda_ag", "lambda_future",
                          "future_ramp_fraction", "grad_clip", "nsvq_eps")
    #: Fields __post_init__ checks with their own words (fractions in [0, 1], a count >= 0).
    _CHECKED_APART = ("replace_stop_fraction", "freeze_codes_fraction", "freeze_visual_fraction", "settle_passes")

    def _check_types_and_ranges(self) -> None:
        """Each field of the type its default has; counts >= 1 (or >= 0 where 0 means off),
        rates and sizes positive, weights non-negative, every number finite."""
        import math

        for f in dataclasses.fields(self):
            if f.name in self._CHECKED_APART:
                continue
            value, default = getattr(self, f.name), f.default
            if isinstance(default, bool):
                if not isinstance(value, bool):
                    raise LexibenchError(f"VQAA config: {f.name} must be true or false, not {value!r}")
            elif isinstance(default, int):
                if isinstance(value, bool) or not isinstance(value, int):
                    raise LexibenchError(f"VQAA config: {f.name} must be a whole number, not {value!r}")
                low = 0 if f.name in self._MAY_BE_ZERO_INT else 1
                if value < low:
                    raise LexibenchError(f"VQAA config: {f.name} must be >= {low}, not {value}")
            elif isinstance(default, float):
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                    raise LexibenchError(f"VQAA config: {f.name} must be a finite number, not {value!r}")
                if value < 0 or (value == 0 and f.name not in self._MAY_BE_ZERO_FLOAT):
                    raise LexibenchError(f"VQAA config: {f.name} must be "
                                         f"{'>= 0' if f.name in self._MAY_BE_ZERO_FLOAT else '> 0'}, not {value}")

    # ------------------------------------------------------------------ (de)serialization
    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> "VQAAConfig":
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise LexibenchError(f"unknown VQAA config keys: {', '.join(unknown)}")
        return cls(**data)

    @classmethod
    def from_file(cls, path: str | Path) -> "VQAAConfig":
        """Read a YAML or JSON file of config fields (a ``variant`` key applies that variant first)."""
        from lexibench.textfile import read_yaml

        path = Path(path)
        data = read_yaml(path, "config file")
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise LexibenchError(f"the config file {path} must hold a mapping of config fields")
        variant = data.pop("variant", "default")
        return make_variant(variant, **data)


#: The ablation variants (paper Table "ablation" and the codebook-size figure).
VARIANTS = ("default", "no-global", "no-detail", "no-v3a", *(f"size-{m}" for m in SIZE_MULTIPLIERS))


def make_variant(name: str = "default", **overrides: Any) -> VQAAConfig:
    """The config of an ablation variant, with field overrides on top."""
    base: dict[str, Any] = {}
    if name == "default":
        pass
    elif name == "no-global":
        base["use_global_codebook"] = False
    elif name == "no-detail":
        base["use_detail_codebook"] = False
    elif name == "no-v3a":
        base["use_v3a"] = False
    elif name.startswith("size-") and name[5:] in SIZE_MULTIPLIERS:
        base["global_codebook_size"], base["detail_codebook_size"] = SIZE_MULTIPLIERS[name[5:]]
    else:
        raise LexibenchError(f"unknown VQAA variant {name!r} (choose from {', '.join(VARIANTS)})")
    base.update(overrides)
    base["variant"] = name
    return VQAAConfig.from_dict(base)

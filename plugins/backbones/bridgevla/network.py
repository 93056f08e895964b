"""The BridgeVLA-style network (pure torch): config dataclass and ``BridgeVLANet``.

BridgeVLA (Li et al. 2025) feeds three orthographic RGB projections of the scene point
cloud and the instruction to a VLM (PaliGemma), reads 2D heatmaps off the image tokens by
convex upsampling, and predicts rotation, gripper and collision from max-pooled tokens
plus the token at the predicted point; one network serves both zoom stages of RVT-2's
coarse-to-fine scheme. Here, at CPU scale:

- the VLM's frozen towers are replaced by frozen pretrained encoders that load offline:
  EfficientNet-Lite0 (ImageNet, stride-8 cut, 40 channels) for the views and
  all-MiniLM-L6-v2 token embeddings (384-d) for the instruction; a small trainable
  Transformer (``dim`` x ``depth``) fuses image patch tokens and text tokens. With
  PaliGemma weights on disk, ``image_encoder="hf:<dir>"`` swaps the image tower (the
  trainable fusion Transformer and heads stay as they are);
- views are ``image_size`` = 64 px (BridgeVLA: 224) so a view has 8x8 patch tokens;
- the heatmap of each view is the convex upsampling (x8) of per-patch logits;
- rotation is 72 bins of 5 degrees per Euler axis, decoded autoregressively
  (x, y | x, z | x, y) as RVT-2 / BridgeVLA do.

The injector hook (LexiconVLA): ``token_hook`` (the shared ``KeyframeBackbone.inject_tokens``)
FiLMs the input token sequence with the global code (+ history) and appends the detail-code
and subtask tokens; they take part in the attention and are dropped after it. Without a
hook (injector absent or off) the network computes exactly the base policy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import torch
import torch.nn as nn

from ..base import PROPRIO_DIM, BackboneConfig
from .modules import (FrozenImageEncoder, TokenTransformer, convex_upsample, sample_grid_tokens,
                                sinusoidal_2d)

__all__ = ["BridgeVLAConfig", "BridgeVLANet"]


@dataclass
class BridgeVLAConfig(BackboneConfig):
    """Hyper-parameters of the BridgeVLA-style backbone (CPU scale; paper values in comments).

    The shared fields (``scene_centre``/``scene_half``: the stage-1 cube, ``num_points``,
    ``cameras``, ``num_rotation_bins`` = 72, ``text_dim`` = 384) come from
    :class:`~lexibench_plugins.backbones.base.BackboneConfig`.
    """

    image_size: int = 64            # orthographic view side in pixels (BridgeVLA: 224)
    views: tuple[str, ...] = ("top", "front", "right")   # RVT-2 / BridgeVLA's three
    image_encoder: str = "efficientnet-lite0"   # frozen; "random" for tests; "hf:<dir>" for a local VLM tower
    channels_last: bool = True      # the frozen tower's memory layout (speed only: same features to rounding)
    max_text_tokens: int = 24
    text: str = "tokens"            # "tokens": MiniLM token embeddings; "sentence": the pooled vector
    dim: int = 96                   # trainable fusion Transformer width
    depth: int = 4
    heads: int = 4
    mlp_ratio: float = 2.0
    proprio_dim: int = PROPRIO_DIM
    zoom: float = 4.0               # stage-2 zoom factor (RVT-2: x4)
    stage2_noise: float = 0.03      # metres of training noise on the stage-2 centre (RVT-2 style)
    memory_size: int = 0            # BridgeVLA++: previous keyframes kept as memory tokens (0 = BridgeVLA)

    @property
    def patch_grid(self) -> int:
        """Patch tokens per view side."""
        return self.image_size // FrozenImageEncoder.stride


class BridgeVLANet(nn.Module):
    """Views + instruction tokens (+ memory / injected tokens) -> heatmaps, rotation, gripper, collision."""

    def __init__(self, cfg: BridgeVLAConfig) -> None:
        super().__init__()
        if cfg.image_size % FrozenImageEncoder.stride:
            raise ValueError(f"bridgevla: image_size must be a multiple of {FrozenImageEncoder.stride}")
        self.cfg = cfg
        d, g, v = cfg.dim, cfg.patch_grid, len(cfg.views)
        self.encoder = FrozenImageEncoder(cfg.image_encoder, cfg.channels_last)
        self.img_proj = nn.Linear(self.encoder.out_channels, d)
        self.txt_proj = nn.Linear(cfg.text_dim, d)
        self.prop_proj = nn.Linear(cfg.proprio_dim, d)
        self.register_buffer("pos2d", sinusoidal_2d(g, g, d), persistent=False)
        self.view_embed = nn.Parameter(torch.zeros(v, d))
        self.stage_embed = nn.Parameter(torch.zeros(2, d))
        self.type_embed = nn.Parameter(torch.zeros(4, d))  # image, text, proprio, memory/injected
        nn.init.normal_(self.view_embed, std=0.02)
        nn.init.normal_(self.stage_embed, std=0.02)
        nn.init.normal_(self.type_embed, std=0.02)
        self.transformer = TokenTransformer(d, cfg.depth, cfg.heads, cfg.mlp_ratio)
        r = cfg.image_size // g
        self.up = r
        self.heat_coarse = nn.Linear(d, 1)
        self.heat_mask = nn.Sequential(nn.Linear(d, d), nn.GELU(), nn.Linear(d, 9 * r * r))
        feat = d * (1 + v)  # max-pooled tokens + the token at the point in every view
        self.feat_mlp = nn.Sequential(nn.Linear(feat, 2 * d), nn.GELU(), nn.Linear(2 * d, 2 * d), nn.GELU())
        nb = cfg.num_rotation_bins
        self.rot_x = nn.Linear(2 * d, nb)
        self.rot_emb = nn.Embedding(nb * 2, 2 * d)  # x bins then y bins, conditioning the next axis
        self.rot_y = nn.Linear(2 * d, nb)
        self.rot_z = nn.Linear(2 * d, nb)
        self.grip = nn.Linear(2 * d, 2)
        self.coll = nn.Linear(2 * d, 2)
        # Summarises a keyframe for BridgeVLA++'s memory (pooled tokens -> one memory token).
        self.memory_proj = nn.Linear(2 * d, d) if cfg.memory_size > 0 else None

    # ------------------------------------------------------------------ encoding

    def encode_views(self, views: torch.Tensor) -> torch.Tensor:
        """Frozen image features: (B, V, 3, H, W) -> (B, V, C, h, w)."""
        b, v = views.shape[:2]
        f = self.encoder(views.reshape(b * v, *views.shape[2:]))
        return f.reshape(b, v, *f.shape[1:])

    def forward(self, views: torch.Tensor, text: torch.Tensor, text_pad: torch.Tensor, proprio: torch.Tensor,
                stage: int, point_uv: Optional[torch.Tensor] = None, rot_teacher: Optional[torch.Tensor] = None,
                extra_tokens: Optional[torch.Tensor] = None, extra_pad: Optional[torch.Tensor] = None,
                token_hook: Optional[Callable[[torch.Tensor], tuple[torch.Tensor, int]]] = None,
                features: Optional[torch.Tensor] = None,
                point_fn: Optional[Callable[[torch.Tensor], torch.Tensor]] = None) -> dict[str, torch.Tensor]:
        """One zoom stage.

        ``views`` (B, V, 3, H, W) RGB in [0, 1]; ``text`` (B, L, text_dim) token embeddings
        with ``text_pad`` (B, L) True at padding; ``proprio`` (B, proprio_dim); ``stage`` 0
        (whole workspace) or 1 (zoomed). ``point_uv`` (B, V, 2): the pixel of the point in
        every view whose tokens feed the rotation/gripper heads (the ground truth when
        training, as RVT-2); None asks ``point_fn(heatmap_logits) -> (B, V, 2)`` (at
        inference: project the 3D point recovered from all views) or, without one, reads
        each view's heatmap argmax. ``rot_teacher`` (B, 3) bins for teacher forcing (None: greedy).
        ``extra_tokens`` (B, T, dim) / ``extra_pad`` (B, T) are BridgeVLA++'s memory tokens.
        ``token_hook(tokens) -> (tokens, n_extra)`` is the code injector's entry
        (``KeyframeBackbone.inject_tokens``): it may FiLM the input token sequence and append
        ``n_extra`` tokens, which are read by the attention and dropped after it.
        ``features`` lets a caller pass precomputed :meth:`encode_views` output.

        Returns ``heatmap`` (B, V, H, W) logits, ``rot`` (B, 3, bins), ``rot_bins`` (B, 3),
        ``grip`` (B, 2), ``coll`` (B, 2), ``summary`` (B, 2 * dim) (the pooled feature,
        BridgeVLA++'s memory source).
        """
        cfg = self.cfg
        b, v = views.shape[:2]
        g, d = cfg.patch_grid, cfg.dim
        f = self.encode_views(views) if features is None else features
        img = self.img_proj(f.flatten(3).transpose(2, 3))  # (B, V, g*g, d)
        img = img + self.pos2d[None, None] + self.view_embed[None, :, None] + self.type_embed[0]
        img = img + self.stage_embed[stage]
        n_img = v * g * g
        txt = self.txt_proj(text) + self.type_embed[1]
        prop = (self.prop_proj(proprio) + self.type_embed[2])[:, None]
        parts = [img.reshape(b, n_img, d), txt, prop]
        pads = [torch.zeros(b, n_img, dtype=torch.bool, device=views.device), text_pad.bool(),
                torch.zeros(b, 1, dtype=torch.bool, device=views.device)]
        if extra_tokens is not None and extra_tokens.shape[1] > 0:
            parts.append(extra_tokens + self.type_embed[3])
            pads.append(torch.zeros(b, extra_tokens.shape[1], dtype=torch.bool, device=views.device)
                        if extra_pad is None else extra_pad.bool())
        tokens, pad = torch.cat(parts, 1), torch.cat(pads, 1)
        n_extra = 0
        if token_hook is not None:
            tokens, n_extra = token_hook(tokens)
        if n_extra:
            pad = torch.cat([pad, torch.zeros(b, n_extra, dtype=torch.bool, device=pad.device)], 1)
        tokens = self.transformer(tokens, pad)
        if n_extra:
            tokens, pad = tokens[:, :-n_extra], pad[:, :-n_extra]
        img_tok = tokens[:, :n_img].reshape(b * v, g, g, d)
        coarse = self.heat_coarse(img_tok).permute(0, 3, 1, 2)          # (B*V, 1, g, g)
        mask = self.heat_mask(img_tok).permute(0, 3, 1, 2)               # (B*V, 9 r^2, g, g)
        heat = convex_upsample(coarse, mask, self.up).reshape(b, v, cfg.image_size, cfg.image_size)

        if point_uv is None and point_fn is not None:
            point_uv = point_fn(heat)
        if point_uv is None:
            flat = heat.flatten(2).argmax(-1)
            point_uv = torch.stack([flat % cfg.image_size, flat // cfg.image_size], -1).float()
        grid = img_tok.reshape(b, v, g, g, d).permute(0, 1, 4, 2, 3)
        at_point = sample_grid_tokens(grid, point_uv, cfg.image_size).reshape(b, v * d)
        keep = ~pad
        pooled = tokens.masked_fill(~keep[..., None], float("-inf")).max(1).values
        h = self.feat_mlp(torch.cat([pooled, at_point], -1))
        nb = cfg.num_rotation_bins
        lx = self.rot_x(h)
        bx = lx.argmax(-1) if rot_teacher is None else rot_teacher[:, 0]
        hy = h + self.rot_emb(bx)
        ly = self.rot_y(hy)
        by = ly.argmax(-1) if rot_teacher is None else rot_teacher[:, 1]
        lz = self.rot_z(hy + self.rot_emb(by + nb))
        bz = lz.argmax(-1)
        return {"heatmap": heat, "rot": torch.stack([lx, ly, lz], 1), "rot_bins": torch.stack([bx, by, bz], 1),
                "grip": self.grip(h), "coll": self.coll(h), "summary": h}

    def memory_token(self, summary: torch.Tensor) -> torch.Tensor:
        """BridgeVLA++: one memory token (B, dim) from a keyframe's pooled feature (B, 2 dim)."""
        if self.memory_proj is None:
            raise RuntimeError("bridgevla: memory_token needs memory_size > 0")
        return self.memory_proj(summary)

    def trainable_parameters(self) -> list[nn.Parameter]:
        """Everything but the frozen image tower."""
        return [p for p in self.parameters() if p.requires_grad]

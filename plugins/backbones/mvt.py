"""The multi-view transformer shared by the RVT family (RVT, RVT-2's two stages).

Per view: a small conv stem over the rendered channels, patchified into tokens; the tokens
of each view first attend only to each other (per-view layers), then the tokens of every
view together with the instruction and proprioception tokens attend jointly (cross-view
layers; the code injector FiLMs and extends this sequence). Each output token (concatenated
with its per-view token) emits the heatmap logits of its patch's pixels and a feature
vector for the rotation/gripper head.

RVT: 220^2 views, patch 11, 8 layers of width 1024 (about 36M parameters), convolutional
upsampling. Here: 64^2 views, patch 8, width 96 (RVT) or 64 (RVT-2), 1 + 2 layers (0.6-0.85M parameters) and a
pixel-shuffle decoder from the tokens, to train in minutes on a CPU.
"""

from __future__ import annotations

from typing import Callable

import torch
import torch.nn.functional as F
from torch import nn

from dataclasses import dataclass

from .base import PROPRIO_DIM, BackboneConfig
from .render import RENDER_CHANNELS, RVT_VIEWS


@dataclass
class MultiViewConfig(BackboneConfig):
    """The multi-view transformer's fields, shared by RVT and RVT-2 (CPU-scale defaults)."""

    views: tuple[str, ...] = RVT_VIEWS
    resolution: int = 64
    patch: int = 8
    d_model: int = 96
    heads: int = 4
    view_layers: int = 1
    cross_layers: int = 2
    feat_channels: int = 32
    head_hidden: int = 256
    sigma: float = 1.5


class MultiViewCore(nn.Module):
    """Rendered views (B, V, 8, R, R) + instruction + proprio -> heatmaps, features, summary.

    Every layer works at patch resolution: pixels enter through a linear patch embedding and
    each output token emits the heatmap logits of its own ``patch x patch`` pixels (a
    pixel-shuffle decoder). RVT upsamples with convolutions at full resolution; on a CPU
    those dominated the cost (about 60% of a training step), hence this decoder.
    """

    def __init__(self, num_views: int, resolution: int, patch: int = 8, d_model: int = 128, heads: int = 4,
                 view_layers: int = 2, cross_layers: int = 2, feat_channels: int = 32, text_dim: int = 384,
                 dropout: float = 0.0):
        super().__init__()
        if resolution % patch:
            raise ValueError(f"view resolution {resolution} must be a multiple of the patch size {patch}")
        self.num_views, self.resolution, self.patch, self.d_model = num_views, resolution, patch, d_model
        g = resolution // patch
        self.grid = g
        self.embed = nn.Linear(RENDER_CHANNELS * patch * patch, d_model)
        self.pos = nn.Parameter(torch.randn(1, 1, g * g, d_model) * 0.02)
        self.view_emb = nn.Parameter(torch.randn(1, num_views, 1, d_model) * 0.02)
        self.lang_in = nn.Linear(text_dim, d_model)
        self.proprio_in = nn.Linear(PROPRIO_DIM, d_model)

        def layer():
            return nn.TransformerEncoderLayer(d_model, heads, 4 * d_model, dropout, activation="gelu",
                                              batch_first=True, norm_first=True)

        self.view_layers = nn.ModuleList([layer() for _ in range(view_layers)])
        self.cross_layers = nn.ModuleList([layer() for _ in range(cross_layers)])
        self.norm = nn.LayerNorm(d_model)
        self.heat = nn.Linear(2 * d_model, patch * patch)
        self.feat = nn.Linear(2 * d_model, feat_channels)
        self.feat_channels = feat_channels

    @classmethod
    def from_config(cls, c: MultiViewConfig, resolution: int | None = None, patch: int | None = None) -> "MultiViewCore":
        """The core of config ``c`` (``resolution`` / ``patch`` default to the config's)."""
        return cls(len(c.views), resolution or c.resolution, patch or c.patch, c.d_model, c.heads, c.view_layers,
                   c.cross_layers, c.feat_channels, c.text_dim)

    def forward(self, images: torch.Tensor, lang: torch.Tensor, proprio: torch.Tensor,
                inject: Callable[[torch.Tensor], tuple[torch.Tensor, int]] | None = None) -> dict[str, torch.Tensor]:
        """``inject(tokens) -> (tokens, n_extra)`` is the backbone's injector hook (or None).

        Returns ``heatmap`` (B, V, R, R) logits, ``features`` (B, V, F, g, g) per-patch
        features, ``summary`` (B, d) max-pooled image tokens.
        """
        b, v, c, r, _ = images.shape
        p, g, d = self.patch, self.grid, self.d_model
        patches = images.reshape(b * v, c, g, p, g, p).permute(0, 2, 4, 1, 3, 5).reshape(b * v, g * g, c * p * p)
        t = self.embed(patches).view(b, v, g * g, d) + self.pos + self.view_emb
        t = t.reshape(b * v, g * g, d)
        for blk in self.view_layers:
            t = blk(t)
        local = t  # per-view tokens, kept for the decoder (skip connection)
        n_img = v * g * g
        seq = torch.cat([t.reshape(b, n_img, d), self.lang_in(lang)[:, None], self.proprio_in(proprio)[:, None]], 1)
        if inject is not None:
            seq, _ = inject(seq)
        for blk in self.cross_layers:
            seq = blk(seq)
        seq = self.norm(seq)
        img = seq[:, :n_img]
        summary = img.max(dim=1).values
        both = torch.cat([img, local.reshape(b, n_img, d)], dim=-1)  # (B, V*g*g, 2d)
        heat = self.heat(both).view(b, v, g, g, p, p).permute(0, 1, 2, 4, 3, 5).reshape(b, v, r, r)
        feat = self.feat(both).view(b, v, g, g, self.feat_channels).permute(0, 1, 4, 2, 3)
        return {"heatmap": heat, "features": feat.contiguous(), "summary": summary}


def heatmap_pooled_features(features: torch.Tensor, heat_logits: torch.Tensor) -> torch.Tensor:
    """RVT's rotation/gripper input: each view's features weighted by its heatmap softmax,
    (B, V, F, g, g) patch features x (B, V, R, R) logits -> (B, V * F) (the pixel
    probabilities are summed per patch)."""
    b, v, f, g, _ = features.shape
    r = heat_logits.shape[-1]
    prob = F.softmax(heat_logits.flatten(2), dim=-1).view(b, v, g, r // g, g, r // g).sum(dim=(3, 5))
    pooled = torch.einsum("bvfn,bvn->bvf", features.flatten(3), prob.flatten(2))
    return pooled.reshape(b, v * f)


def point_features(features: torch.Tensor, uv: torch.Tensor, resolution: int) -> torch.Tensor:
    """Patch features sampled (bilinear) at per-view pixel coordinates ``uv`` (B, V, 2) of a
    ``resolution``-pixel view -> (B, V * F)."""
    b, v, f, g, _ = features.shape
    grid = (uv + 0.5) / resolution * 2.0 - 1.0
    s = F.grid_sample(features.reshape(b * v, f, g, g), grid.reshape(b * v, 1, 1, 2), mode="bilinear",
                      padding_mode="border", align_corners=False)
    return s.view(b, v * f)

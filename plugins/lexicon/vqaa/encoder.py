"""The Atomic Action-NSVQ trajectory encoder (paper Eqs. 2-4).

``H = E_temp^RoPE(E_ch(Phi(A)))``: grouped feature projections Phi (end effector 9-D, joints
21-D, gripper measurements 8-D, gripper state through a learned 64-d embedding), a channel
encoder E_ch with gating and a feed-forward layer, and a bidirectional Transformer with RoPE.
The global feature is the masked mean of H; the N_d detail features come from learnable
queries cross-attending to H under the validity mask. Separate linear projections P_g and
P_d map them to the code dimension d_c.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from . import GRIPPER_STATE, GROUPS
from .config import VQAAConfig
from .layers import CrossAttentionBlock, TransformerBlock, feed_forward, masked_mean


@dataclass
class EncoderOutput:
    H: torch.Tensor  # (B, T, d) contextualized features
    h_global: torch.Tensor | None  # (B, d) masked mean of H (bar h_g)
    h_detail: torch.Tensor | None  # (B, N_d, d) detail features (bar H_d)
    u_global: torch.Tensor | None  # (B, d_c) = P_g(bar h_g)
    u_detail: torch.Tensor | None  # (B, N_d, d_c) = P_d(bar H_d)


class GroupedProjection(nn.Module):
    """Phi: embeds each field group separately and concatenates the embeddings."""

    def __init__(self, cfg: VQAAConfig):
        super().__init__()
        g = cfg.group_dim
        self.ee = nn.Linear(GROUPS["ee"].stop - GROUPS["ee"].start, g)
        self.joints = nn.Linear(GROUPS["joints"].stop - GROUPS["joints"].start, g)
        self.gripper = nn.Linear(GROUPS["gripper"].stop - GROUPS["gripper"].start, g)
        # the binary gripper state is a category, not a magnitude: a learned embedding (paper: 64-d)
        self.state_embedding = nn.Embedding(2, cfg.gripper_embed_dim)
        self.state = nn.Linear(cfg.gripper_embed_dim, g)
        self.out_dim = 4 * g

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        state = (x[..., GRIPPER_STATE] > 0.5).long()
        return torch.cat([
            self.ee(x[..., GROUPS["ee"]]),
            self.joints(x[..., GROUPS["joints"]]),
            self.gripper(x[..., GROUPS["gripper"]]),
            self.state(self.state_embedding(state)),
        ], dim=-1)


class ChannelEncoder(nn.Module):
    """E_ch: a gated fusion of the group embeddings (value * sigmoid(gate)) and a residual FFN.

    The gate lets each timestep weigh the field groups (e.g. contact forces matter during a
    grasp, not during free motion) before temporal mixing.
    """

    def __init__(self, in_dim: int, dim: int, ffn_mult: int = 4, dropout: float = 0.0):
        super().__init__()
        self.value = nn.Linear(in_dim, dim)
        self.gate = nn.Linear(in_dim, dim)
        self.norm = nn.LayerNorm(dim)
        self.ffn = feed_forward(dim, ffn_mult, dropout)

    def forward(self, e: torch.Tensor) -> torch.Tensor:
        x = self.value(e) * torch.sigmoid(self.gate(e))
        return x + self.ffn(self.norm(x))


class TrajectoryEncoder(nn.Module):
    """Segment (B, T, 39) + mask -> H, the global and detail features and their projections u."""

    def __init__(self, cfg: VQAAConfig):
        super().__init__()
        d = cfg.hidden_dim
        self.phi = GroupedProjection(cfg)
        self.channel = ChannelEncoder(self.phi.out_dim, d, cfg.ffn_mult, cfg.dropout)
        self.temporal = nn.ModuleList([
            TransformerBlock(d, cfg.num_heads, cfg.ffn_mult, rope=True, rope_base=cfg.rope_base, dropout=cfg.dropout)
            for _ in range(cfg.encoder_layers)
        ])
        self.norm = nn.LayerNorm(d)
        self.use_global, self.use_detail = cfg.use_global_codebook, cfg.use_detail_codebook
        # optional fixed-scale code features (config.code_norm): LayerNorm without affine after P_g/P_d
        self.code_norm = nn.LayerNorm(cfg.code_dim, elementwise_affine=False) if cfg.code_norm else nn.Identity()
        if self.use_global:
            self.P_g = nn.Linear(d, cfg.code_dim)
        if self.use_detail:
            self.detail_queries = nn.Parameter(torch.randn(cfg.num_detail_codes, d) * 0.02)  # Q_d
            self.detail_attn = CrossAttentionBlock(d, cfg.num_heads, cfg.ffn_mult, dropout=cfg.dropout)
            self.detail_norm = nn.LayerNorm(d)
            self.P_d = nn.Linear(d, cfg.code_dim)

    def forward(self, x: torch.Tensor, mask: torch.Tensor) -> EncoderOutput:
        # Zero padded inputs: padding then cannot reach anything, even as NaN/inf (0 * inf = nan).
        x = x.masked_fill(~mask[..., None], 0.0)
        h = self.channel(self.phi(x))
        for block in self.temporal:
            h = block(h, key_mask=mask)
        H = self.norm(h)
        h_g = u_g = h_d = u_d = None
        if self.use_global:
            h_g = masked_mean(H, mask)
            u_g = self.code_norm(self.P_g(h_g))
        if self.use_detail:
            q = self.detail_queries[None].expand(x.shape[0], -1, -1)
            h_d = self.detail_norm(self.detail_attn(q, H, key_mask=mask))
            u_d = self.code_norm(self.P_d(h_d))
        return EncoderOutput(H=H, h_global=h_g, h_detail=h_d, u_global=u_g, u_detail=u_d)

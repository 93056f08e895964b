"""The scene-aware adapter network: the attention rules, the Transformer, the heads, the loss."""

from __future__ import annotations


import torch
import torch.nn.functional as F
from torch import nn

from .config import AdapterConfig


def attention_mask(cfg: AdapterConfig, text_valid: torch.Tensor) -> torch.Tensor:
    """(B, L, L) boolean mask, True where query row i may attend to key column j.

    ``text_valid`` (B, text_positions) marks real text tokens; padded positions are never
    attended to (but their own rows attend to the observations so no row is empty).
    """
    b = text_valid.shape[0]
    n_vis = len(cfg.cameras) * cfg.tokens_per_camera
    n_obs = n_vis + cfg.text_positions
    g = n_obs
    L = cfg.sequence_length
    valid = torch.ones(b, L, dtype=torch.bool, device=text_valid.device)
    valid[:, n_vis:n_obs] = text_valid
    obs = torch.zeros(L, dtype=torch.bool, device=text_valid.device)
    obs[:n_obs] = True
    allowed = torch.zeros(L, L, dtype=torch.bool, device=text_valid.device)
    allowed[:n_obs, :n_obs] = True  # observations -> observations
    allowed[g, :n_obs] = True  # the global query -> observations
    allowed[g, g] = True  # ... and itself
    allowed[g + 1:, :] = True  # detail queries -> every token
    return allowed[None] & valid[:, None, :]


class _Block(nn.Module):
    def __init__(self, dim: int, heads: int, ffn_mult: int, dropout: float):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim)
        self.attn = nn.MultiheadAttention(dim, heads, dropout=dropout, batch_first=True)
        self.norm2 = nn.LayerNorm(dim)
        self.ffn = nn.Sequential(nn.Linear(dim, ffn_mult * dim), nn.GELU(), nn.Dropout(dropout),
                                 nn.Linear(ffn_mult * dim, dim))

    def forward(self, x: torch.Tensor, blocked: torch.Tensor) -> torch.Tensor:
        h = self.norm1(x)
        x = x + self.attn(h, h, h, attn_mask=blocked, need_weights=False)[0]
        return x + self.ffn(self.norm2(x))


def _mlp(inp: int, hidden: int, out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(inp, hidden), nn.GELU(), nn.Linear(hidden, out))


class SceneAwareAdapter(nn.Module):
    """Cached frozen tokens -> global and detail code logits."""

    def __init__(self, cfg: AdapterConfig):
        super().__init__()
        self.config = cfg
        d = cfg.dim
        self.visual_proj = nn.Linear(cfg.visual_dim, d)
        self.text_proj = nn.Linear(cfg.text_dim, d)
        self.spatial_embed = nn.Parameter(torch.randn(cfg.tokens_per_camera, d) * 0.02)
        self.camera_embed = nn.Parameter(torch.randn(len(cfg.cameras), d) * 0.02)
        self.text_pos_embed = nn.Parameter(torch.randn(cfg.text_positions, d) * 0.02)
        self.global_query = nn.Parameter(torch.randn(1, d) * 0.02)
        self.detail_queries = nn.Parameter(torch.randn(cfg.num_detail_codes, d) * 0.02)
        self.blocks = nn.ModuleList(_Block(d, cfg.heads, cfg.ffn_mult, cfg.dropout) for _ in range(cfg.layers))
        self.norm = nn.LayerNorm(d)
        self.f_g = _mlp(d, d, cfg.global_codebook_size) if cfg.use_global else None
        self.f_d = _mlp(2 * d, d, cfg.detail_codebook_size) if cfg.use_detail else None

    def forward(self, visual: torch.Tensor, text: torch.Tensor, text_valid: torch.Tensor):
        """``visual`` (B, cameras, 64, C_v), ``text`` (B, 77, C_t), ``text_valid`` (B, 77) ->
        (global logits (B, K_g) or None, detail logits (B, N_d, K_d) or None)."""
        cfg = self.config
        b = visual.shape[0]
        vis = self.visual_proj(visual) + self.spatial_embed[None, None] + self.camera_embed[None, :, None]
        txt = self.text_proj(text) + self.text_pos_embed[None]
        queries = torch.cat([self.global_query, self.detail_queries], 0)[None].expand(b, -1, -1)
        x = torch.cat([vis.flatten(1, 2), txt, queries], 1)
        allowed = attention_mask(cfg, text_valid.bool())
        # nn.MultiheadAttention takes a (B*heads, L, L) mask, True = blocked
        blocked = (~allowed).repeat_interleave(cfg.heads, dim=0)
        for block in self.blocks:
            x = block(x, blocked)
        x = self.norm(x)
        g = x[:, -(cfg.num_detail_codes + 1)]
        det = x[:, -cfg.num_detail_codes:]
        global_logits = self.f_g(g) if self.f_g is not None else None
        detail_logits = None
        if self.f_d is not None:
            detail_logits = self.f_d(torch.cat([det, g[:, None].expand_as(det)], -1))
        return global_logits, detail_logits


def adapter_loss(cfg: AdapterConfig, global_logits, detail_logits, k_g, k_d) -> torch.Tensor:
    """``CE_eta(o_g, k_g) + lambda_d / N_d * sum_n CE_eta(o_{d,n}, k_{d,n})``."""
    loss = torch.zeros(())
    if global_logits is not None:
        loss = loss + F.cross_entropy(global_logits, k_g, label_smoothing=cfg.label_smoothing)
    if detail_logits is not None:
        # mean over slots = (1 / N_d) sum_n
        ce = F.cross_entropy(detail_logits.flatten(0, 1), k_d.flatten(), label_smoothing=cfg.label_smoothing)
        loss = loss + cfg.lambda_detail * ce
    return loss

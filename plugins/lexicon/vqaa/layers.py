"""Building blocks shared by the VQAA encoder, decoders and V3A: masked multi-head attention
with optional rotary position embeddings (RoPE), pre-LN Transformer blocks, and the adaLN-modulated
decoder block.

Masks are boolean with True = valid. Key masks keep padded timesteps out of every attention;
padded query rows still compute (their outputs are never read: pooling and losses are masked).
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn


# ----------------------------------------------------------------------------- RoPE
def rope_angles(positions: torch.Tensor, head_dim: int, base: float = 10000.0) -> tuple[torch.Tensor, torch.Tensor]:
    """cos and sin of the rotary angles, (N, head_dim/2) each, for integer or real ``positions`` (N,)."""
    inv_freq = 1.0 / (base ** (torch.arange(0, head_dim, 2, dtype=torch.float32, device=positions.device) / head_dim))
    angles = positions.float()[:, None] * inv_freq[None]
    return angles.cos(), angles.sin()


def apply_rope(x: torch.Tensor, positions: torch.Tensor, base: float = 10000.0) -> torch.Tensor:
    """Rotate channel pairs of ``x`` (..., N, head_dim) by position-dependent angles (RoFormer).

    Pairs are (i, i + head_dim/2) ("rotate half"); rotating queries and keys by their positions
    makes q.k depend only on the offset between the two positions.
    """
    half = x.shape[-1] // 2
    cos, sin = rope_angles(positions, x.shape[-1], base)
    x1, x2 = x[..., :half], x[..., half:]
    return torch.cat([x1 * cos - x2 * sin, x1 * sin + x2 * cos], dim=-1)


# ----------------------------------------------------------------------------- attention
class Attention(nn.Module):
    """Multi-head attention: self-attention (``context=None``) or cross-attention.

    ``q_dim``/``kv_dim`` let queries and keys/values come from spaces of other widths (V3A's
    visual-change encoder attends from backbone features to an attention width ``dim``).
    ``rope=True`` applies RoPE to queries and keys (self-attention over a sequence only).
    """

    def __init__(self, dim: int, num_heads: int, q_dim: int | None = None, kv_dim: int | None = None,
                 rope: bool = False, rope_base: float = 10000.0, dropout: float = 0.0):
        super().__init__()
        if dim % num_heads:
            raise ValueError("dim must be divisible by num_heads")
        self.num_heads, self.head_dim = num_heads, dim // num_heads
        self.q = nn.Linear(q_dim or dim, dim)
        self.k = nn.Linear(kv_dim or dim, dim)
        self.v = nn.Linear(kv_dim or dim, dim)
        self.o = nn.Linear(dim, dim)
        self.rope, self.rope_base, self.dropout = rope, rope_base, dropout

    def _heads(self, t: torch.Tensor) -> torch.Tensor:
        b, n, _ = t.shape
        return t.view(b, n, self.num_heads, self.head_dim).transpose(1, 2)

    def forward(self, x: torch.Tensor, context: torch.Tensor | None = None,
                key_mask: torch.Tensor | None = None) -> torch.Tensor:
        ctx = x if context is None else context
        q, k, v = self._heads(self.q(x)), self._heads(self.k(ctx)), self._heads(self.v(ctx))
        if self.rope:
            q = apply_rope(q, torch.arange(q.shape[-2], device=x.device), self.rope_base)
            k = apply_rope(k, torch.arange(k.shape[-2], device=x.device), self.rope_base)
        attn_mask = None if key_mask is None else key_mask[:, None, None, :]
        out = F.scaled_dot_product_attention(q, k, v, attn_mask=attn_mask,
                                             dropout_p=self.dropout if self.training else 0.0)
        b, _, n, _ = out.shape
        return self.o(out.transpose(1, 2).reshape(b, n, -1))


def feed_forward(dim: int, mult: int = 4, dropout: float = 0.0, out_dim: int | None = None) -> nn.Sequential:
    return nn.Sequential(nn.Linear(dim, dim * mult), nn.GELU(), nn.Dropout(dropout), nn.Linear(dim * mult, out_dim or dim))


class TransformerBlock(nn.Module):
    """Pre-LN bidirectional self-attention block (optionally with RoPE)."""

    def __init__(self, dim: int, num_heads: int, ffn_mult: int = 4, rope: bool = False,
                 rope_base: float = 10000.0, dropout: float = 0.0):
        super().__init__()
        self.norm1, self.norm2 = nn.LayerNorm(dim), nn.LayerNorm(dim)
        self.attn = Attention(dim, num_heads, rope=rope, rope_base=rope_base, dropout=dropout)
        self.ffn = feed_forward(dim, ffn_mult, dropout)

    def forward(self, x: torch.Tensor, key_mask: torch.Tensor | None = None) -> torch.Tensor:
        x = x + self.attn(self.norm1(x), key_mask=key_mask)
        return x + self.ffn(self.norm2(x))


class CrossAttentionBlock(nn.Module):
    """Queries attend to a (masked) memory, then a feed-forward layer (pre-LN, residual)."""

    def __init__(self, dim: int, num_heads: int, ffn_mult: int = 4, kv_dim: int | None = None, dropout: float = 0.0):
        super().__init__()
        self.norm_q, self.norm_kv, self.norm2 = nn.LayerNorm(dim), nn.LayerNorm(kv_dim or dim), nn.LayerNorm(dim)
        self.attn = Attention(dim, num_heads, kv_dim=kv_dim, dropout=dropout)
        self.ffn = feed_forward(dim, ffn_mult, dropout)

    def forward(self, q: torch.Tensor, memory: torch.Tensor, key_mask: torch.Tensor | None = None) -> torch.Tensor:
        q = q + self.attn(self.norm_q(q), self.norm_kv(memory), key_mask=key_mask)
        return q + self.ffn(self.norm2(q))


class AdaLNDecoderBlock(nn.Module):
    """Decoder block modulated by a conditioning vector (DiT-style adaLN-Zero).

    The conditioning vector (flow-time embedding plus, in the main decoder, the global code)
    sets shift, scale and gate of the self-attention and feed-forward sublayers; a memory of
    tokens (detail codes, or V3A's visual-change tokens) enters through cross-attention. The
    modulation is zero-initialized so every block starts as the identity, which keeps early
    training stable.
    """

    def __init__(self, dim: int, num_heads: int, ffn_mult: int = 4, use_memory: bool = True,
                 rope_base: float = 10000.0, dropout: float = 0.0):
        super().__init__()
        self.norm1 = nn.LayerNorm(dim, elementwise_affine=False)
        self.norm2 = nn.LayerNorm(dim, elementwise_affine=False)
        self.self_attn = Attention(dim, num_heads, rope=True, rope_base=rope_base, dropout=dropout)
        self.use_memory = use_memory
        if use_memory:
            self.norm_x, self.norm_m = nn.LayerNorm(dim), nn.LayerNorm(dim)
            self.cross_attn = Attention(dim, num_heads, dropout=dropout)
        self.ffn = feed_forward(dim, ffn_mult, dropout)
        self.modulation = nn.Sequential(nn.SiLU(), nn.Linear(dim, 6 * dim))
        nn.init.zeros_(self.modulation[1].weight)
        nn.init.zeros_(self.modulation[1].bias)

    def forward(self, x: torch.Tensor, cond: torch.Tensor, mask: torch.Tensor,
                memory: torch.Tensor | None = None, memory_mask: torch.Tensor | None = None) -> torch.Tensor:
        sh1, sc1, g1, sh2, sc2, g2 = self.modulation(cond)[:, None].chunk(6, dim=-1)
        x = x + g1 * self.self_attn(self.norm1(x) * (1 + sc1) + sh1, key_mask=mask)
        if self.use_memory and memory is not None:
            x = x + self.cross_attn(self.norm_x(x), self.norm_m(memory), key_mask=memory_mask)
        return x + g2 * self.ffn(self.norm2(x) * (1 + sc2) + sh2)


# ----------------------------------------------------------------------------- embeddings
def sinusoidal(values: torch.Tensor, dim: int, max_period: float = 10000.0) -> torch.Tensor:
    """Sinusoidal features of real ``values`` (...,) -> (..., dim)."""
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(half, dtype=torch.float32, device=values.device) / half)
    args = values.float()[..., None] * freqs
    return torch.cat([args.cos(), args.sin()], dim=-1)


def masked_mean(h: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """sum_t m_t h_t / sum_t m_t over dim 1: (B, T, D), (B, T) -> (B, D)."""
    m = mask.to(h.dtype)[..., None]
    return (h * m).sum(1) / m.sum(1).clamp_min(1.0)


def progress(mask: torch.Tensor) -> torch.Tensor:
    """Normalized progress t / (L - 1) in [0, 1] of each valid timestep ((B, T) -> (B, T)).

    Gives the decoders a length-independent clock; RoPE alone only gives relative offsets.
    """
    lengths = mask.sum(1, keepdim=True).to(torch.float32)
    t = torch.arange(mask.shape[1], device=mask.device, dtype=torch.float32)[None]
    return (t / (lengths - 1).clamp_min(1.0)).clamp(max=1.0)

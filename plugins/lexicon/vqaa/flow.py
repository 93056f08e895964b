"""Conditional flow matching for the 9-D end-effector trajectory and the gripper head.

Flow matching as the paper writes it (after Lipman et al., 2023): for ``s ~ U(0, 1)`` and
Gaussian noise ``eps``, ``x_s = (1 - s) eps + s x`` with target velocity ``x - eps``; samples are
drawn by integrating the learned velocity from noise (s = 0) to data (s = 1) with a few Euler
steps. The decoder ``v_theta(x_s, s | cond, memory)`` is a RoPE Transformer whose blocks are
modulated (adaLN) by the flow-time embedding plus an optional conditioning vector (the global
code) and which cross-attends to an optional memory (the detail codes, or V3A's visual-change
tokens).
"""

from __future__ import annotations

from typing import Callable

import torch
from torch import nn

from . import EE_DIM
from .layers import AdaLNDecoderBlock, progress, sinusoidal


def flow_matching_pair(x: torch.Tensor, eps: torch.Tensor, s: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The noisy point and target velocity: ``x_s = (1 - s) eps + s x``, ``v = x - eps``.

    ``s`` has one value per sequence (B,), broadcast over time and channels.
    """
    s_ = s.view(-1, *([1] * (x.dim() - 1)))
    return (1 - s_) * eps + s_ * x, x - eps


def euler_sample(velocity: Callable[[torch.Tensor, torch.Tensor], torch.Tensor], x0: torch.Tensor,
                 steps: int = 10) -> torch.Tensor:
    """Integrate dx/ds = velocity(x, s) from s = 0 (noise ``x0``) to s = 1 with ``steps`` Euler steps."""
    x, ds = x0, 1.0 / steps
    for i in range(steps):
        s = torch.full((x.shape[0],), i * ds, device=x.device, dtype=x.dtype)
        x = x + ds * velocity(x, s)
    return x


class ConditionalTransformer(nn.Module):
    """Tokens (B, T, d) -> (B, T, d) through adaLN-modulated RoPE blocks with optional cross-attention."""

    def __init__(self, dim: int, num_heads: int, layers: int, ffn_mult: int, use_memory: bool,
                 rope_base: float, dropout: float):
        super().__init__()
        self.blocks = nn.ModuleList([
            AdaLNDecoderBlock(dim, num_heads, ffn_mult, use_memory, rope_base, dropout) for _ in range(layers)
        ])
        self.norm = nn.LayerNorm(dim, elementwise_affine=False)
        self.final_mod = nn.Sequential(nn.SiLU(), nn.Linear(dim, 2 * dim))
        nn.init.zeros_(self.final_mod[1].weight)
        nn.init.zeros_(self.final_mod[1].bias)

    def forward(self, x, cond, mask, memory=None, memory_mask=None):
        for block in self.blocks:
            x = block(x, cond, mask, memory, memory_mask)
        shift, scale = self.final_mod(cond)[:, None].chunk(2, dim=-1)
        return self.norm(x) * (1 + scale) + shift


class _Conditioned(nn.Module):
    """Shared plumbing: progress clock, optional conditioning vector and optional memory tokens."""

    def __init__(self, dim: int, cond_dim: int | None, memory_dim: int | None):
        super().__init__()
        self.dim = dim
        self.progress_proj = nn.Linear(dim, dim)
        self.cond_proj = nn.Linear(cond_dim, dim) if cond_dim else None
        self.memory_proj = nn.Linear(memory_dim, dim) if memory_dim else None

    def _clock(self, mask: torch.Tensor) -> torch.Tensor:
        return self.progress_proj(sinusoidal(progress(mask) * 100.0, self.dim))

    def _cond(self, base: torch.Tensor, cond: torch.Tensor | None) -> torch.Tensor:
        return base if self.cond_proj is None or cond is None else base + self.cond_proj(cond)

    def _memory(self, memory: torch.Tensor | None) -> torch.Tensor | None:
        return None if self.memory_proj is None or memory is None else self.memory_proj(memory)


class FlowDecoder(_Conditioned):
    """v_theta: predicts the velocity of the 9-D end-effector trajectory at flow time s."""

    def __init__(self, dim: int, num_heads: int, layers: int, ffn_mult: int = 4, cond_dim: int | None = None,
                 memory_dim: int | None = None, rope_base: float = 10000.0, dropout: float = 0.0,
                 out_dim: int = EE_DIM):
        super().__init__(dim, cond_dim, memory_dim)
        self.out_dim = out_dim
        self.in_proj = nn.Linear(out_dim, dim)
        self.time_mlp = nn.Sequential(nn.Linear(dim, dim), nn.SiLU(), nn.Linear(dim, dim))
        self.core = ConditionalTransformer(dim, num_heads, layers, ffn_mult, memory_dim is not None, rope_base, dropout)
        self.out = nn.Linear(dim, out_dim)

    def forward(self, x_s: torch.Tensor, s: torch.Tensor, mask: torch.Tensor, cond: torch.Tensor | None = None,
                memory: torch.Tensor | None = None, memory_mask: torch.Tensor | None = None) -> torch.Tensor:
        x_s = x_s.masked_fill(~mask[..., None], 0.0)
        h = self.in_proj(x_s) + self._clock(mask)
        c = self._cond(self.time_mlp(sinusoidal(s * 1000.0, self.dim)), cond)
        return self.out(self.core(h, c, mask, self._memory(memory), memory_mask))

    @torch.no_grad()
    def sample(self, mask: torch.Tensor, cond: torch.Tensor | None = None, memory: torch.Tensor | None = None,
               memory_mask: torch.Tensor | None = None, steps: int = 10,
               generator: torch.Generator | None = None) -> torch.Tensor:
        """Reconstruct (B, T, 9) by Euler integration from Gaussian noise; padded steps are zero."""
        x0 = torch.randn(*mask.shape, self.out_dim, generator=generator, device=mask.device)
        x = euler_sample(lambda x, s: self(x, s, mask, cond, memory, memory_mask), x0, steps)
        return x.masked_fill(~mask[..., None], 0.0)


class GripperHead(_Conditioned):
    """Per-timestep gripper-state logits from the codes (trained with masked BCE)."""

    def __init__(self, dim: int, num_heads: int, layers: int, ffn_mult: int = 4, cond_dim: int | None = None,
                 memory_dim: int | None = None, rope_base: float = 10000.0, dropout: float = 0.0):
        super().__init__(dim, cond_dim, memory_dim)
        self.base_cond = nn.Parameter(torch.zeros(dim))
        self.core = ConditionalTransformer(dim, num_heads, layers, ffn_mult, memory_dim is not None, rope_base, dropout)
        self.out = nn.Linear(dim, 1)

    def forward(self, mask: torch.Tensor, cond: torch.Tensor | None = None, memory: torch.Tensor | None = None,
                memory_mask: torch.Tensor | None = None) -> torch.Tensor:
        h = self._clock(mask)
        c = self._cond(self.base_cond[None].expand(mask.shape[0], -1), cond)
        return self.out(self.core(h, c, mask, self._memory(memory), memory_mask)).squeeze(-1)

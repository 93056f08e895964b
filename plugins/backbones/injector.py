"""The code injector: conditions a backbone on LexiconVLA's retrieved action codes.

Paper, Sec. "LexiconVLA": ``b_t ~ pi(. | O_t, s_t, l_i, z_g, Z_d)``: the policy sees the
active subtask instruction ``l_i`` beside the task instruction, the global code ``z_g`` and
the ``N_d`` detail codes ``Z_d`` of the active subtask. Here (the paper gives no layer-level
design) the injection is:

- FiLM from the global code plus a masked mean of the episode's causal history of global
  codes (codes of earlier subtasks only): every backbone token ``x`` becomes
  ``x * (1 + gamma) + beta``; the last layer is zero-initialised, so a freshly built
  injector starts as the identity on the tokens;
- the detail codes (with a learned type embedding) and the subtask instruction (a frozen
  MiniLM sentence embedding) as ``N_d + 1`` condition tokens, read in one of two ways
  (``InjectorConfig.mode``):

  - ``gated`` (the default): a gated cross-attention layer over the condition tokens,
    ``x + tanh(alpha) * CrossAttn(LN(x), c)``, with ``alpha`` zero-initialised (as
    Flamingo's gated cross-attention; the paper's detail codes "condition through
    cross-attention"). With the FiLM's zero-initialised last layer, a freshly built
    injector is an exact identity, so a code-conditioned policy initialised from a trained
    base (``train policy --init-from``) acts exactly as that base at step 0;
  - ``append`` (checkpoints written before ``mode`` existed): the condition tokens are
    appended to the backbone's joint sequence, read by its self-attention and dropped
    after it (not an identity at initialisation: their keys take part in every softmax).

A backbone calls :meth:`~.base.KeyframeBackbone.inject_tokens` on its token sequence, which
applies the FiLM and the cross-attention, or appends the condition tokens for the backbone
to drop after its attention layers. With the injector absent, disabled, or the batch
carrying no codes, the backbone skips it and computes exactly the base policy.

Batch keys (tensors): ``subtask_lang`` (B, 384), ``global_code`` (B, d_c),
``detail_codes`` (B, N_d, d_c), ``code_history`` (B, H, d_c), ``code_history_mask`` (B, H).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import torch
from torch import nn

#: Batch keys the injector reads.
INJECTION_KEYS = ("subtask_lang", "global_code", "detail_codes", "code_history", "code_history_mask")


@dataclass
class InjectorConfig:
    """What the injector conditions on (flags give the paper's ablations, e.g. subtask-only)."""

    code_dim: int = 512
    num_detail: int = 4
    max_history: int = 25
    use_global: bool = True
    use_detail: bool = True
    use_history: bool = True
    use_subtask: bool = True
    enabled: bool = True
    text_dim: int = 384
    mode: str = "gated"   # "gated" cross-attention (identity at init) or "append" (tokens in the joint sequence)

    def __post_init__(self) -> None:
        if self.mode not in ("gated", "append"):
            raise ValueError(f"injector mode must be 'gated' or 'append', not {self.mode!r}")

    @classmethod
    def from_dict(cls, data: Mapping[str, object]) -> "InjectorConfig":
        """From a checkpoint's ``injector`` record; one written before ``mode`` existed appended its tokens."""
        data = dict(data)
        data.setdefault("mode", "append")
        return cls(**data)


def has_injection(batch: Mapping[str, object]) -> bool:
    """Whether a batch carries anything for the injector (subtask text or codes)."""
    return any(batch.get(k) is not None for k in ("subtask_lang", "global_code", "detail_codes"))


class CodeInjector(nn.Module):
    """FiLM from global codes + history, extra tokens from detail codes and the subtask text."""

    def __init__(self, config: InjectorConfig, d_model: int):
        super().__init__()
        self.config = config
        c = config
        self.d_model = int(d_model)
        if c.use_global or c.use_history:
            self.code_in = nn.Linear(c.code_dim, d_model)
            self.history_in = nn.Linear(c.code_dim, d_model) if c.use_history else None
            self.film = nn.Sequential(nn.GELU(), nn.Linear(d_model, 2 * d_model))
            nn.init.zeros_(self.film[-1].weight)
            nn.init.zeros_(self.film[-1].bias)
        else:
            self.code_in = self.history_in = self.film = None
        self.detail_in = nn.Linear(c.code_dim, d_model) if c.use_detail else None
        self.detail_type = nn.Parameter(torch.zeros(1, c.num_detail, d_model)) if c.use_detail else None
        self.subtask_in = nn.Linear(c.text_dim, d_model) if c.use_subtask else None
        if c.mode == "gated" and (c.use_detail or c.use_subtask):
            heads = next(h for h in (8, 4, 2, 1) if d_model % h == 0)
            self.cross_norm = nn.LayerNorm(d_model)
            self.cross = nn.MultiheadAttention(d_model, heads, batch_first=True)
            self.cross_gate = nn.Parameter(torch.zeros(1))
        else:
            self.cross_norm = self.cross = self.cross_gate = None

    def active(self, batch: Mapping[str, object]) -> bool:
        """Whether this injector changes the backbone's computation for ``batch``."""
        return bool(self.config.enabled) and has_injection(batch)

    def _film_params(self, batch: Mapping[str, torch.Tensor]):
        if self.film is None:
            return None
        h = None
        g = batch.get("global_code")
        if self.config.use_global and g is not None:
            h = self.code_in(g)
        hist = batch.get("code_history")
        if self.history_in is not None and hist is not None and hist.shape[1] > 0:
            m = batch.get("code_history_mask")
            m = torch.ones(hist.shape[:2], dtype=torch.bool) if m is None else m.bool()
            w = m.float().unsqueeze(-1)
            pooled = (self.history_in(hist) * w).sum(1) / w.sum(1).clamp_min(1.0)
            h = pooled if h is None else h + pooled
        if h is None:
            return None
        gamma, beta = self.film(h).chunk(2, dim=-1)
        return gamma, beta

    def modulate(self, tokens: torch.Tensor, batch: Mapping[str, torch.Tensor]) -> torch.Tensor:
        """FiLM the (B, L, d) tokens (or (B, d, H, W) feature maps) with the global code."""
        p = self._film_params(batch)
        if p is None:
            return tokens
        gamma, beta = p
        if tokens.dim() == 4:  # (B, C, H, W)
            return tokens * (1.0 + gamma[:, :, None, None]) + beta[:, :, None, None]
        return tokens * (1.0 + gamma[:, None, :]) + beta[:, None, :]

    def extra_tokens(self, batch: Mapping[str, torch.Tensor]) -> torch.Tensor | None:
        """(B, T, d) tokens to append to the backbone's sequence (None when there are none)."""
        parts = []
        d = batch.get("detail_codes")
        if self.detail_in is not None and d is not None:
            parts.append(self.detail_in(d) + self.detail_type[:, : d.shape[1]])
        s = batch.get("subtask_lang")
        if self.subtask_in is not None and s is not None:
            parts.append(self.subtask_in(s)[:, None, :])
        return torch.cat(parts, dim=1) if parts else None

    def cross_attend(self, tokens: torch.Tensor, condition: torch.Tensor) -> torch.Tensor:
        """``tokens + tanh(gate) * CrossAttn(LN(tokens), condition)`` (``gated`` mode; the
        gate starts at 0, so this starts as the identity)."""
        read = self.cross(self.cross_norm(tokens), condition, condition, need_weights=False)[0]
        return tokens + torch.tanh(self.cross_gate) * read

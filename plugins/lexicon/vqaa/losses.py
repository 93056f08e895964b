"""The VQAA loss terms, each masked so that padded timesteps never count.

``||X||_m^2 = sum_t m_t ||X_t||^2 / sum_t m_t`` per sequence (paper), averaged over the batch.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

POS, ROT = slice(0, 3), slice(3, 9)


def masked_sq_norm(err: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """E_batch[ ||err||_m^2 ] for err (B, T, C) and mask (B, T)."""
    m = mask.to(err.dtype)
    per_seq = (err.pow(2).sum(-1) * m).sum(1) / m.sum(1).clamp_min(1.0)
    return per_seq.mean()


def flow_matching_losses(v_pred: torch.Tensor, v_target: torch.Tensor, mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """L_FM^pos and L_FM^rot: masked squared velocity errors on the position and 6-D rotation parts."""
    err = v_pred - v_target
    return masked_sq_norm(err[..., POS], mask), masked_sq_norm(err[..., ROT], mask)


def masked_bce(logits: torch.Tensor, target: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """L_grip: binary cross-entropy averaged over valid timesteps of each sequence, then the batch."""
    m = mask.to(logits.dtype)
    target = target.masked_fill(~mask, 0.0)
    bce = F.binary_cross_entropy_with_logits(logits, target, reduction="none")
    return ((bce * m).sum(1) / m.sum(1).clamp_min(1.0)).mean()


def separation_loss(h_global: torch.Tensor, h_detail: torch.Tensor) -> torch.Tensor:
    """L_sep = E[ |cos(bar h_g, N_d^-1 sum_n bar h_{d,n})| ]: discourages global/detail redundancy."""
    return F.cosine_similarity(h_global, h_detail.mean(1), dim=-1).abs().mean()


def future_cosine_loss(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """L_future = 1/P sum_p [1 - cos(hat f_end,p, sg(f_end,p))], averaged over the batch."""
    return (1 - F.cosine_similarity(pred, target.detach(), dim=-1)).mean()

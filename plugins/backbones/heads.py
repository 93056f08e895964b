"""Keyframe heads shared by the heatmap backbones: targets, losses and 3D recovery.

- translation: one heatmap per view; the target is a Gaussian (sigma 1.5 px) at the
  projection of the target point, normalised to sum 1, trained with soft cross-entropy
  over the view's pixels (RVT). The 3D point is recovered by projecting a grid of candidate
  points into every view and averaging the (bilinearly sampled) heatmap probabilities; the
  best candidate is refined on a finer local grid.
- rotation: 72 bins per Euler axis; gripper open and ignore-collisions: 2 classes each;
  all cross-entropy (PerAct).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from .render import ViewSet

#: RVT's Gaussian target width in pixels.
HEATMAP_SIGMA = 1.5


def gaussian_targets(views: ViewSet, target: torch.Tensor, centre: torch.Tensor, half: torch.Tensor,
                     sigma: float = HEATMAP_SIGMA) -> torch.Tensor:
    """(B, V, H, W) soft targets (each view sums to 1) for the world points ``target`` (B, 3)."""
    res = views.resolution
    uvd = views.project(target[:, None, :], centre, half)[:, :, 0]  # (B, V, 3)
    grid = torch.arange(res, dtype=target.dtype, device=target.device)
    du = (grid.view(1, 1, 1, res) - uvd[..., 0, None, None]) ** 2
    dv = (grid.view(1, 1, res, 1) - uvd[..., 1, None, None]) ** 2
    g = torch.exp(-(du + dv) / (2.0 * sigma ** 2))
    return g / g.sum(dim=(-1, -2), keepdim=True).clamp_min(1e-12)


def soft_cross_entropy(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean over leading dims of -sum(target * log_softmax(logits)) over the last two (pixels)."""
    flat = logits.flatten(-2)
    return -(target.flatten(-2) * F.log_softmax(flat, dim=-1)).sum(-1).mean()


def heatmap_probs(logits: torch.Tensor) -> torch.Tensor:
    """Per-view softmax over pixels: (B, V, H, W) logits -> probabilities."""
    shape = logits.shape
    return F.softmax(logits.flatten(-2), dim=-1).view(shape)


def sample_views(views: ViewSet, probs: torch.Tensor, pts: torch.Tensor, centre: torch.Tensor,
                 half: torch.Tensor) -> torch.Tensor:
    """Mean over views of the heatmap probability at each world point: (B, N)."""
    b, v_count, res, _ = probs.shape
    uvd = views.project(pts, centre, half)  # (B, V, N, 3)
    # grid_sample's align_corners=False maps -1/+1 to the outer pixel edges, matching u + 0.5
    gx = (uvd[..., 0] + 0.5) / res * 2.0 - 1.0
    gy = (uvd[..., 1] + 0.5) / res * 2.0 - 1.0
    grid = torch.stack([gx, gy], dim=-1).reshape(b * v_count, 1, -1, 2)
    vals = F.grid_sample(probs.reshape(b * v_count, 1, res, res), grid, mode="bilinear",
                         padding_mode="zeros", align_corners=False)
    return vals.view(b, v_count, -1).mean(dim=1)


def recover_point(views: ViewSet, probs: torch.Tensor, centre: torch.Tensor, half: torch.Tensor,
                  coarse: int = 32, fine: int = 7) -> torch.Tensor:
    """The 3D point (B, 3) whose projections score highest in every view on average.

    A ``coarse``^3 grid of candidates spans each sample's cube; the best one is refined on
    a ``fine``^3 grid spanning one coarse cell around it.
    """
    b = probs.shape[0]
    lin = (torch.arange(coarse, dtype=probs.dtype, device=probs.device) + 0.5) / coarse * 2.0 - 1.0
    gx, gy, gz = torch.meshgrid(lin, lin, lin, indexing="ij")
    unit = torch.stack([gx, gy, gz], dim=-1).view(1, -1, 3)
    cand = centre[:, None, :] + unit * half.view(-1, 1, 1)
    score = sample_views(views, probs, cand, centre, half)
    rows = torch.arange(b, device=probs.device)
    best = cand[rows, score.argmax(dim=1)]  # (B, 3)
    step = 2.0 * half / coarse
    off = torch.linspace(-1.0, 1.0, fine, dtype=probs.dtype, device=probs.device)
    fx, fy, fz = torch.meshgrid(off, off, off, indexing="ij")
    local = torch.stack([fx, fy, fz], dim=-1).view(1, -1, 3) * step.view(-1, 1, 1)
    cand2 = best[:, None, :] + local
    score2 = sample_views(views, probs, cand2, centre, half)
    return cand2[rows, score2.argmax(dim=1)]


def rotation_loss(logits: torch.Tensor, bins: torch.Tensor) -> torch.Tensor:
    """Cross-entropy summed over the three Euler axes: logits (B, 3, n_bins), bins (B, 3)."""
    return sum(F.cross_entropy(logits[:, i], bins[:, i]) for i in range(3))


def discrete_losses(out: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Rotation, gripper-open and ignore-collisions cross-entropies of a head's output."""
    return {
        "rot": rotation_loss(out["rot_logits"], batch["target_rot_bins"]),
        "grip": F.cross_entropy(out["grip_logits"], batch["target_grip"]),
        "coll": F.cross_entropy(out["coll_logits"], batch["target_coll"]),
    }

"""PerAct-style backbone (``peract``): voxel grid, 3D patches, Perceiver latents, voxel Q-values.

The model (:mod:`.network`) follows PerAct (Shridhar et al. 2022) at CPU scale: the
fused point cloud becomes a ``grid``^3 voxel grid (10 channels per voxel: mean xyz, mean
rgb, occupancy, voxel coordinates) over the workspace box, a 3D conv stem and 4^3 patch
embedding give 512 voxel tokens, Perceiver latents cross-attend to the voxel tokens, the
instruction's MiniLM token embeddings and a proprio token, a latent self-attention stack
follows, the voxel tokens read the latents back and are upsampled to a Q-value per voxel.
Translation = the best voxel (cross-entropy over the whole grid: PerAct's one-hot
target, or a Gaussian of ``trans_sigma`` voxels) plus a sub-voxel offset (CPU-scale
addition, see :mod:`.network`); rotation (72 bins x 3 Euler axes, independent as in
PerAct), gripper open and ignore-collisions come from the max-pooled latents and decoded
voxel features (PerAct), plus, with ``rot_readout="local"``, the decoded patch token and
voxel features at the translation voxel (the target voxel when training, the best one when
acting: RVT-2's and BridgeVLA's read-out at the predicted point, not PerAct's).

Deviations (and what restores them): grid 32^3 over a 0.70 x 0.90 x 0.605 m box instead of
100^3 over a 1 m cube (``--option grid=100`` with a cubic ``voxel_bounds``, at ~30x the
compute); 128 latents x 128 (PerAct: 2048 x 512) and 4 latent layers (6); MiniLM tokens
instead of CLIP's; PerAct's own voxel-space augmentation is replaced by the shared SE(3)
augmentation of the point cloud (same ranges).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
import torch
import torch.nn.functional as F

from ..base import KeyframeBackbone
from ..bridgevla.model import text_tokens
from ..heads import discrete_losses, soft_cross_entropy
from .network import PerActConfig, PerActNet, voxel_centres, voxelize

__all__ = ["PerActConfig", "PerActBackbone", "MODEL_CLASS", "target_voxels", "gaussian_voxel_targets"]


def _voxel_coords(pos: torch.Tensor, bounds, grid: int) -> torch.Tensor:
    """(B, 3) continuous voxel coordinates of world points (B, 3): 0 at the box's lower
    corner, ``grid`` at its upper one (not clamped)."""
    lo = torch.tensor(bounds[0], dtype=torch.float32, device=pos.device)
    hi = torch.tensor(bounds[1], dtype=torch.float32, device=pos.device)
    return (pos.float() - lo) / (hi - lo) * grid


def target_voxels(pos: torch.Tensor, bounds, grid: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Flat voxel indices (B,) of world points (B, 3) and their sub-voxel offsets (B, 3) in
    voxel units, in [-0.5, 0.5] (points outside the box are clamped onto its border voxels)."""
    cont = _voxel_coords(pos, bounds, grid)
    idx = torch.clamp(cont.floor().long(), 0, grid - 1)
    offset = torch.clamp(cont - idx.float() - 0.5, -0.5, 0.5)
    flat = (idx[:, 0] * grid + idx[:, 1]) * grid + idx[:, 2]
    return flat, offset


def gaussian_voxel_targets(pos: torch.Tensor, bounds, grid: int, sigma: float) -> torch.Tensor:
    """(B, G^3) soft translation targets of world points (B, 3): a Gaussian of std ``sigma``
    voxels (per axis, in voxel units) around each point's continuous voxel coordinate,
    normalised to sum to one over the grid (flattened in the (x, y, z) order of
    :func:`target_voxels`). Points outside the box are clamped onto it first."""
    cont = torch.clamp(_voxel_coords(pos, bounds, grid), 0.0, float(grid))          # (B, 3)
    centres = torch.arange(grid, dtype=torch.float32, device=pos.device) + 0.5     # (G,)
    axis = torch.exp(-0.5 * ((centres[None, None] - cont[:, :, None]) / sigma) ** 2)  # (B, 3, G)
    axis = axis / axis.sum(-1, keepdim=True)                                        # separable: the product sums to one
    return (axis[:, 0, :, None, None] * axis[:, 1, None, :, None] * axis[:, 2, None, None, :]).flatten(1)


class PerActBackbone(KeyframeBackbone):
    """The ``peract`` backbone (see the module docstring)."""

    name = "peract"
    config_cls = PerActConfig

    def __init__(self, config: PerActConfig, injector=None):
        super().__init__(config, injector)
        self.net = PerActNet(config)
        lo, hi = np.asarray(config.voxel_bounds[0], np.float32), np.asarray(config.voxel_bounds[1], np.float32)
        self.register_buffer("voxel_size", torch.from_numpy((hi - lo) / config.grid), persistent=False)
        self.register_buffer("centres", torch.from_numpy(
            voxel_centres(config.voxel_bounds, config.grid).reshape(-1, 3).astype(np.float32)), persistent=False)
        self.build_injector(config.dim)

    def _voxels(self, batch: Mapping[str, Any]) -> torch.Tensor:
        pts, mask = batch["points"], batch["point_mask"].bool()
        return torch.stack([voxelize(pts[i][mask[i]], self.config.voxel_bounds, self.config.grid)
                            for i in range(pts.shape[0])])

    def forward(self, batch: Mapping[str, Any], teacher: bool = True) -> dict[str, torch.Tensor]:
        """Voxel logits, offsets and discrete logits of a batch; with ``rot_readout="local"``
        the discrete heads read the target voxel (``teacher``, training) or the best one."""
        cfg = self.config
        text, pad = (t.to(batch["points"].device) for t in text_tokens(batch, cfg.max_text_tokens, cfg.text))
        hook = (lambda t: self.inject_tokens(t, batch)) if self.injection_active(batch) else None
        point = None
        if teacher and cfg.rot_readout == "local":
            point = target_voxels(batch["target_pos"], cfg.voxel_bounds, cfg.grid)[0]
        out = self.net(self._voxels(batch), text, pad, batch["proprio"].float(), token_hook=hook, point_index=point)
        return {"q": out["q"], "offset": out["offset"], "rot_logits": out["rot"], "grip_logits": out["grip"],
                "coll_logits": out["coll"]}

    def compute_loss(self, batch: Mapping[str, Any], out: Mapping[str, torch.Tensor]):
        """CE over the grid (one-hot, or soft on a Gaussian with ``trans_sigma`` > 0) + offset
        L1 at the target voxel + rotation/gripper/collision CE."""
        cfg = self.config
        flat, offset = target_voxels(batch["target_pos"], cfg.voxel_bounds, cfg.grid)
        if cfg.trans_sigma > 0:
            soft = gaussian_voxel_targets(batch["target_pos"], cfg.voxel_bounds, cfg.grid, cfg.trans_sigma)
            trans = soft_cross_entropy(out["q"][:, None], soft[:, None])  # one "view" of G^3 cells
        else:
            trans = F.cross_entropy(out["q"], flat)
        b = flat.shape[0]
        off = out["offset"][torch.arange(b, device=flat.device), :, flat]  # (B, 3)
        off_loss = (off - offset).abs().sum(-1).mean() if cfg.offset_head else torch.zeros((), device=flat.device)
        parts = {"trans": trans, "offset": off_loss, **discrete_losses(out, batch)}
        return (trans + off_loss + parts["rot"] + parts["grip"] + parts["coll"],
                {k: float(v.detach()) for k, v in parts.items()})

    @torch.no_grad()
    def predict(self, batch: Mapping[str, Any]) -> dict[str, torch.Tensor]:
        """The best voxel's centre (+ offset), the best rotation bins, gripper, collision."""
        out = self.forward(batch, teacher=False)
        best = out["q"].argmax(-1)
        b = best.shape[0]
        pos = self.centres.to(best.device)[best] + out["offset"][torch.arange(b, device=best.device), :, best] * self.voxel_size
        return {"position": pos, "rot_bins": out["rot_logits"].argmax(-1),
                "gripper_open": out["grip_logits"].argmax(-1) == 1,
                "ignore_collisions": out["coll_logits"].argmax(-1) == 1}


MODEL_CLASS = PerActBackbone

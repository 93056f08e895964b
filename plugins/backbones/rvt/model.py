"""``rvt``: an RVT-style keyframe policy (Goyal et al. 2023), CPU-sized.

The fused point cloud is re-rendered into five orthographic virtual views (top, front,
back, left, right) of the scene cube; a multi-view transformer (per-view, then cross-view
attention with the instruction and proprioception tokens) predicts one heatmap per view.
Translation: the 3D point whose projections score highest averaged over the views.
Rotation (3 x 72 bins), gripper open and ignore-collisions: an MLP over the heatmap-
weighted features of every view and the max-pooled tokens.

Deviations (CPU scale; see docs/backbones.md): 64^2 views instead of 220^2, width 96 and
1 per-view + 2 cross-view attention layers instead of 8 x 1024, MiniLM sentence embedding instead of CLIP tokens.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import torch

from ..base import PROPRIO_DIM, KeyframeBackbone, mlp, scene_cube
from ..heads import discrete_losses, gaussian_targets, heatmap_probs, recover_point, soft_cross_entropy
from ..injector import InjectorConfig
from ..mvt import MultiViewConfig, MultiViewCore, heatmap_pooled_features
from ..render import ViewSet, render_views


@dataclass
class RVTConfig(MultiViewConfig):
    """RVT's architecture at CPU scale (the fields are ``mvt.MultiViewConfig``'s: five views, width 96)."""


class RVT(KeyframeBackbone):
    """RVT-style multi-view heatmap policy."""

    name = "rvt"
    config_cls = RVTConfig

    def __init__(self, config: RVTConfig, injector: InjectorConfig | None = None):
        super().__init__(config, injector)
        c = config
        self.views = ViewSet.make(c.views, c.resolution)
        self.core = MultiViewCore.from_config(c)
        n_bins = c.num_rotation_bins
        self.head = mlp([len(c.views) * c.feat_channels + c.d_model + PROPRIO_DIM, c.head_hidden, c.head_hidden,
                         3 * n_bins + 4])
        self.build_injector(c.d_model)

    def forward(self, batch: Mapping[str, Any]) -> dict[str, torch.Tensor]:
        """Render, attend, decode: heatmap logits (B, V, R, R) and discrete-head logits."""
        b = batch["points"].shape[0]
        centre, half = scene_cube(self.config, b, batch["points"].device)
        images = render_views(self.views, batch["points"], batch["point_mask"], centre, half)
        out = self.core(images, batch["lang"], batch["proprio"], lambda s: self.inject_tokens(s, batch))
        pooled = heatmap_pooled_features(out["features"], out["heatmap"])
        logits = self.head(torch.cat([pooled, out["summary"], batch["proprio"]], dim=1))
        n = self.config.num_rotation_bins
        return {"heatmap": out["heatmap"], "centre": centre, "half": half,
                "rot_logits": logits[:, :3 * n].view(b, 3, n), "grip_logits": logits[:, 3 * n:3 * n + 2],
                "coll_logits": logits[:, 3 * n + 2:]}

    def compute_loss(self, batch: Mapping[str, Any], out: Mapping[str, torch.Tensor]):
        """Soft cross-entropy of the heatmaps + rotation/gripper/collision cross-entropies."""
        target = gaussian_targets(self.views, batch["target_pos"], out["centre"], out["half"], self.config.sigma)
        losses = {"trans": soft_cross_entropy(out["heatmap"], target), **discrete_losses(out, batch)}
        return sum(losses.values()), {k: v.detach() for k, v in losses.items()}

    @torch.no_grad()
    def predict(self, batch: Mapping[str, Any]) -> dict[str, torch.Tensor]:
        """The keyframe: recovered 3D point, argmax rotation bins, gripper and collision flags."""
        out = self.forward(batch)
        pos = recover_point(self.views, heatmap_probs(out["heatmap"]), out["centre"], out["half"])
        return {"position": pos, "rot_bins": out["rot_logits"].argmax(-1),
                "gripper_open": out["grip_logits"].argmax(-1) == 1,
                "ignore_collisions": out["coll_logits"].argmax(-1) == 1}


MODEL_CLASS = RVT

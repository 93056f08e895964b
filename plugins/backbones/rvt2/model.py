"""``rvt2``: an RVT-2-style coarse-to-fine keyframe policy (Goyal et al. 2024), CPU-sized.

Stage 1 renders three orthographic views (top, front, right) of the whole scene cube and
predicts a heatmap per view; the recovered 3D point re-centres a cube ``zoom`` times
smaller (RVT-2: 4) in which stage 2 re-renders the cloud and predicts the final heatmaps.
During training stage 2 is centred on the ground-truth point plus uniform noise (the
stage-1 prediction is not yet reliable), at inference on the stage-1 prediction.
Rotation is autoregressive over the Euler axes (x, then y | x, then z | x, y; teacher
forcing in training), from stage-2 features sampled at the predicted point in every view
plus the max-pooled tokens; gripper open and ignore-collisions come from the same input.
The two stages are separate networks, as in RVT-2.

Deviations (CPU scale, docs/backbones.md): 64^2 stage-1 and 48^2 stage-2 views instead of
224^2, 1 per-view + 2 cross-view layers of width 64 per stage, MiniLM sentence embedding instead of CLIP.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import torch
from torch import nn

from ..base import PROPRIO_DIM, KeyframeBackbone, mlp, scene_cube
from ..heads import gaussian_targets, heatmap_probs, recover_point, soft_cross_entropy
from ..injector import InjectorConfig
from ..mvt import MultiViewConfig, MultiViewCore, point_features
from ..render import RVT2_VIEWS, ViewSet, render_views

import torch.nn.functional as F


@dataclass
class RVT2Config(MultiViewConfig):
    """RVT-2's architecture at CPU scale: ``mvt.MultiViewConfig``'s fields (three views, width
    64 per stage) plus the zoomed second stage and the autoregressive rotation's embeddings."""

    views: tuple[str, ...] = RVT2_VIEWS
    d_model: int = 64
    fine_resolution: int = 48
    fine_patch: int = 6
    zoom: float = 4.0
    train_noise: float = 0.03  # metres, uniform per axis, around the true point in stage 2
    bin_embed: int = 32


class RVT2(KeyframeBackbone):
    """RVT-2-style coarse-to-fine multi-view policy."""

    name = "rvt2"
    config_cls = RVT2Config

    def __init__(self, config: RVT2Config, injector: InjectorConfig | None = None):
        super().__init__(config, injector)
        c = config
        self.coarse_views = ViewSet.make(c.views, c.resolution)
        self.fine_views = ViewSet.make(c.views, c.fine_resolution)
        self.coarse = MultiViewCore.from_config(c)
        self.fine = MultiViewCore.from_config(c, c.fine_resolution, c.fine_patch)
        n = c.num_rotation_bins
        feat = len(c.views) * c.feat_channels + c.d_model + PROPRIO_DIM
        self.trunk = mlp([feat, c.head_hidden, c.head_hidden])
        self.bin_emb = nn.ModuleList([nn.Embedding(n, c.bin_embed) for _ in range(2)])
        self.rot_x = mlp([c.head_hidden, c.head_hidden, n])
        self.rot_y = mlp([c.head_hidden + c.bin_embed, c.head_hidden, n])
        self.rot_z = mlp([c.head_hidden + 2 * c.bin_embed, c.head_hidden, n])
        self.grip = mlp([c.head_hidden, 64, 4])
        self.build_injector(c.d_model)

    def _stage(self, core, views, batch, centre, half):
        images = render_views(views, batch["points"], batch["point_mask"], centre, half)
        return core(images, batch["lang"], batch["proprio"], lambda s: self.inject_tokens(s, batch))

    def _fine_centre(self, batch: Mapping[str, Any], coarse_heat: torch.Tensor, centre, half) -> torch.Tensor:
        if self.training and "target_pos" in batch:
            noise = (torch.rand_like(batch["target_pos"]) * 2.0 - 1.0) * self.config.train_noise
            return batch["target_pos"] + noise
        with torch.no_grad():
            return recover_point(self.coarse_views, heatmap_probs(coarse_heat), centre, half)

    def _head_input(self, fine: Mapping[str, torch.Tensor], point: torch.Tensor, centre2, half2, batch):
        uv = self.fine_views.project(point[:, None], centre2, half2)[:, :, 0, :2]
        f = point_features(fine["features"], uv, self.config.fine_resolution)
        return self.trunk(torch.cat([f, fine["summary"], batch["proprio"]], dim=1))

    def _rotation(self, h: torch.Tensor, bins: torch.Tensor | None):
        """Autoregressive logits; ``bins`` (B, 3) teacher-forces, None decodes greedily."""
        lx = self.rot_x(h)
        bx = bins[:, 0] if bins is not None else lx.argmax(-1)
        ex = self.bin_emb[0](bx)
        ly = self.rot_y(torch.cat([h, ex], dim=1))
        by = bins[:, 1] if bins is not None else ly.argmax(-1)
        lz = self.rot_z(torch.cat([h, ex, self.bin_emb[1](by)], dim=1))
        return torch.stack([lx, ly, lz], dim=1)

    def forward(self, batch: Mapping[str, Any]) -> dict[str, torch.Tensor]:
        """Both stages; heads read stage-2 features at the true point (training) or the prediction."""
        b = batch["points"].shape[0]
        centre, half = scene_cube(self.config, b, batch["points"].device)
        coarse = self._stage(self.coarse, self.coarse_views, batch, centre, half)
        centre2 = self._fine_centre(batch, coarse["heatmap"], centre, half)
        half2 = half / self.config.zoom
        fine = self._stage(self.fine, self.fine_views, batch, centre2, half2)
        training = self.training and "target_pos" in batch
        if training:
            point = batch["target_pos"]
        else:
            with torch.no_grad():
                point = recover_point(self.fine_views, heatmap_probs(fine["heatmap"]), centre2, half2)
        h = self._head_input(fine, point, centre2, half2, batch)
        rot = self._rotation(h, batch["target_rot_bins"] if training else None)
        g = self.grip(h)
        return {"coarse_heatmap": coarse["heatmap"], "fine_heatmap": fine["heatmap"], "centre": centre,
                "half": half, "centre2": centre2, "half2": half2, "point": point, "rot_logits": rot,
                "grip_logits": g[:, :2], "coll_logits": g[:, 2:]}

    def compute_loss(self, batch: Mapping[str, Any], out: Mapping[str, torch.Tensor]):
        """Heatmap soft cross-entropies of both stages + the discrete heads' cross-entropies."""
        c = self.config
        t1 = gaussian_targets(self.coarse_views, batch["target_pos"], out["centre"], out["half"], c.sigma)
        t2 = gaussian_targets(self.fine_views, batch["target_pos"], out["centre2"], out["half2"], c.sigma)
        rot = out["rot_logits"]
        losses = {
            "coarse": soft_cross_entropy(out["coarse_heatmap"], t1),
            "fine": soft_cross_entropy(out["fine_heatmap"], t2),
            "rot": sum(F.cross_entropy(rot[:, i], batch["target_rot_bins"][:, i]) for i in range(3)),
            "grip": F.cross_entropy(out["grip_logits"], batch["target_grip"]),
            "coll": F.cross_entropy(out["coll_logits"], batch["target_coll"]),
        }
        return sum(losses.values()), {k: v.detach() for k, v in losses.items()}

    @torch.no_grad()
    def predict(self, batch: Mapping[str, Any]) -> dict[str, torch.Tensor]:
        """Stage-2 point, greedy autoregressive rotation bins, gripper and collision flags."""
        was = self.training
        self.eval()
        try:
            out = self.forward({k: v for k, v in batch.items() if not k.startswith("target_")})
        finally:
            self.train(was)
        return {"position": out["point"], "rot_bins": out["rot_logits"].argmax(-1),
                "gripper_open": out["grip_logits"].argmax(-1) == 1,
                "ignore_collisions": out["coll_logits"].argmax(-1) == 1}


MODEL_CLASS = RVT2

"""``TwoView``: the point cloud rendered into a top and a front view, a small CNN per view
modulated by the instruction (FiLM), one translation heatmap per view, and rotation /
gripper / collision logits from the heatmap-pooled features.

Everything the shared training loop and policy need is the four members of
``KeyframeBackbone``: ``forward``, ``compute_loss``, ``predict`` and the class attributes
``name`` / ``config_cls``.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from lexibench_plugins.backbones.base import PROPRIO_DIM, BackboneConfig, KeyframeBackbone, mlp, scene_cube
from lexibench_plugins.backbones.heads import (discrete_losses, gaussian_targets, heatmap_probs, recover_point,
                                               soft_cross_entropy)
from lexibench_plugins.backbones.render import RENDER_CHANNELS, ViewSet, render_views


@dataclass
class TwoViewConfig(BackboneConfig):
    """Its own fields beside the shared ones (scene cube, points, cameras, bins)."""

    resolution: int = 32
    channels: int = 32
    sigma: float = 1.5


class TwoView(KeyframeBackbone):
    """Top + front orthographic views, a 4-layer CNN per view, FiLM from the instruction."""

    name = "twoview"
    config_cls = TwoViewConfig

    def __init__(self, config: TwoViewConfig, injector=None):
        super().__init__(config, injector)
        c = config.channels
        self.views = ViewSet.make(("top", "front"), config.resolution)
        self.stem = nn.Sequential(nn.Conv2d(RENDER_CHANNELS, c, 3, padding=1), nn.GELU(),
                                  nn.Conv2d(c, c, 3, padding=1), nn.GELU())
        self.film = nn.Linear(config.text_dim + PROPRIO_DIM, 2 * c)
        self.body = nn.Sequential(nn.Conv2d(c, c, 3, padding=2, dilation=2), nn.GELU(),
                                  nn.Conv2d(c, c, 3, padding=4, dilation=4), nn.GELU())
        self.heat = nn.Conv2d(c, 1, 1)
        n = config.num_rotation_bins
        self.head = mlp([2 * c + PROPRIO_DIM, 128, 3 * n + 4])
        self.build_injector(c)  # no injector in this example; kept so the contract holds

    def forward(self, batch):
        b = batch["points"].shape[0]
        centre, half = scene_cube(self.config, b)
        img = render_views(self.views, batch["points"], batch["point_mask"], centre, half)  # (B, 2, 8, R, R)
        r = self.config.resolution
        x = self.stem(img.flatten(0, 1))
        gamma, beta = self.film(torch.cat([batch["lang"], batch["proprio"]], 1)).chunk(2, dim=1)
        x = x * (1 + gamma.repeat_interleave(2, 0)[..., None, None]) + beta.repeat_interleave(2, 0)[..., None, None]
        x = self.body(x)
        heat = self.heat(x).view(b, 2, r, r)
        prob = torch.softmax(heat.flatten(2), -1)  # (B, 2, R*R)
        pooled = torch.einsum("bvcn,bvn->bvc", x.view(b, 2, -1, r * r), prob).reshape(b, -1)
        logits = self.head(torch.cat([pooled, batch["proprio"]], 1))
        n = self.config.num_rotation_bins
        return {"heatmap": heat, "centre": centre, "half": half, "rot_logits": logits[:, :3 * n].view(b, 3, n),
                "grip_logits": logits[:, 3 * n:3 * n + 2], "coll_logits": logits[:, 3 * n + 2:]}

    def compute_loss(self, batch, out):
        target = gaussian_targets(self.views, batch["target_pos"], out["centre"], out["half"], self.config.sigma)
        losses = {"trans": soft_cross_entropy(out["heatmap"], target), **discrete_losses(out, batch)}
        return sum(losses.values()), {k: v.detach() for k, v in losses.items()}

    @torch.no_grad()
    def predict(self, batch):
        out = self.forward(batch)
        pos = recover_point(self.views, heatmap_probs(out["heatmap"]), out["centre"], out["half"])
        return {"position": pos, "rot_bins": out["rot_logits"].argmax(-1),
                "gripper_open": out["grip_logits"].argmax(-1) == 1,
                "ignore_collisions": out["coll_logits"].argmax(-1) == 1}

"""BridgeVLA-style backbone (``bridgevla``): frozen pretrained encoders, heatmaps by convex
upsampling, one network for both zoom stages.

Pipeline (one keyframe), following BridgeVLA (Li et al. 2025) on RVT-2's coarse-to-fine scheme:

1. Stage 1: the fused point cloud is rendered into three orthographic RGB views (top,
   front, right; the shared z-buffer renderer ``render.render_views``) of the scene cube.
2. The views go through the frozen image tower (EfficientNet-Lite0 with ImageNet weights,
   stride-8 cut), the instruction through the frozen all-MiniLM-L6-v2 (token embeddings);
   a trainable Transformer fuses image patch tokens, text tokens and a proprio token.
3. Per view, a per-patch logit and a 9 x 8^2 convex mask are read off the image tokens and
   convex-upsampled to a full-resolution heatmap (:func:`~.modules.convex_upsample`).
   The 3D point is recovered from the three heatmaps (``heads.recover_point``).
4. Stage 2: the cloud is re-rendered in a cube ``zoom`` (4) times smaller centred on that
   point, and the SAME network (with a stage embedding) predicts the final heatmap.
5. Rotation (72 bins per Euler axis, autoregressive x, y | x, z | x, y), gripper open and
   ignore-collisions come from the max-pooled tokens plus, in every view, the token at the
   projection of the predicted point (the ground-truth point when training, as RVT-2).

Training: soft cross-entropy on Gaussian targets (sigma 1.5 px) in both stages, the
stage-2 centre being the target plus uniform noise (``stage2_noise``); cross-entropy for
the discrete heads. Deviations from BridgeVLA (CPU scale; what restores each): PaliGemma
(3B, frozen) -> EfficientNet-Lite0 + MiniLM towers (frozen) and a 4-layer 96-d fusion
Transformer (``image_encoder="hf:<PaliGemma dir>"`` with the weights on disk swaps the
image tower; the Gemma text side has no switch here); 224 px views -> 64 px; the optional
heatmap pretraining uses object-centre Gaussians computed from the demos' segmentation
masks (see :mod:`.pretrain`), not BridgeVLA's 120k detection images.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional

import numpy as np
import torch
import torch.nn.functional as F

from ..base import KeyframeBackbone, scene_cube
from .network import BridgeVLAConfig, BridgeVLANet
from ..heads import gaussian_targets, heatmap_probs, recover_point, soft_cross_entropy
from ..render import ViewSet, render_views

__all__ = ["BridgeVLAConfig", "BridgeVLABackbone", "MODEL_CLASS", "text_tokens"]


def _strings_of_embeddings(lang: torch.Tensor) -> Optional[list[str]]:
    """The instruction strings whose frozen sentence embeddings are the rows of ``lang``.

    The shared batches carry the pooled MiniLM embedding (``batch["lang"]``), which the
    shared ``language.encode`` computed and cached per string; looking the rows up in that
    cache gives back the strings, so the token embeddings can be taken without the batch
    carrying text. None when a row is not in the cache.
    """
    from .. import language

    table = getattr(language, "_MEMORY", None)
    if not table:
        return None
    global _REVERSE, _REVERSE_SIZE
    if _REVERSE is None or _REVERSE_SIZE != len(table):
        _REVERSE = {np.asarray(v, np.float32).tobytes(): k for k, v in list(table.items())}
        _REVERSE_SIZE = len(table)
    rows = lang.detach().float().cpu().numpy()
    out = [_REVERSE.get(np.ascontiguousarray(r).tobytes()) for r in rows]
    return None if any(t is None for t in out) else out


_REVERSE: Optional[dict[bytes, str]] = None
_REVERSE_SIZE = 0


def text_tokens(batch: Mapping[str, Any], max_tokens: int, mode: str = "tokens") -> tuple[torch.Tensor, torch.Tensor]:
    """(B, L, 384) instruction token embeddings and (B, L) padding mask of a batch.

    ``mode="tokens"``: the frozen MiniLM's per-token outputs of the instruction strings
    (``batch["instructions"]``, or the strings recovered from ``batch["lang"]`` through the
    shared embedding cache); if no string can be found, the pooled embedding as one token.
    ``mode="sentence"``: always the pooled sentence embedding ``batch["lang"]`` as one token.
    """
    texts = batch.get("instructions") if mode == "tokens" else None
    if texts is None and mode == "tokens" and "lang" in batch:
        texts = _strings_of_embeddings(batch["lang"])
    if texts is not None:
        from .text import token_embeddings

        emb, pad = token_embeddings(list(texts), max_tokens)
        keep = max(1, int((~pad).sum(1).max()))  # all-padding columns change nothing but cost
        return torch.from_numpy(emb[:, :keep]), torch.from_numpy(pad[:, :keep])
    if mode not in ("tokens", "sentence"):
        from lexibench.errors import LexibenchError

        raise LexibenchError(f"text mode must be 'tokens' or 'sentence', not {mode!r}")
    lang = batch["lang"]
    return lang[:, None, :].float(), torch.zeros(lang.shape[0], 1, dtype=torch.bool, device=lang.device)


class BridgeVLABackbone(KeyframeBackbone):
    """The ``bridgevla`` backbone (see the module docstring)."""

    name = "bridgevla"
    config_cls = BridgeVLAConfig

    def __init__(self, config: BridgeVLAConfig, injector=None):
        super().__init__(config, injector)
        self.net = BridgeVLANet(config)
        self.views = ViewSet.make(config.views, config.image_size)
        self.build_injector(config.dim)

    # -------------------------------------------------------------- helpers

    def _hook(self, batch: Mapping[str, Any]):
        if not self.injection_active(batch):
            return None
        return lambda tokens: self.inject_tokens(tokens, batch)

    def _render(self, batch: Mapping[str, Any], centre: torch.Tensor, half: torch.Tensor) -> torch.Tensor:
        """(B, V, 3, H, W) RGB orthographic views of the batch's clouds in the given cubes."""
        img = render_views(self.views, batch["points"].float(), batch["point_mask"].bool(), centre, half)
        return img[:, :, :3]

    def _uv(self, point: torch.Tensor, centre: torch.Tensor, half: torch.Tensor) -> torch.Tensor:
        return self.views.project(point[:, None, :], centre, half)[:, :, 0, :2]

    def _memory(self, batch: Mapping[str, Any], training: bool) -> tuple[Optional[torch.Tensor], Optional[torch.Tensor]]:
        """Extra memory tokens (BridgeVLA++ overrides); BridgeVLA has none."""
        return None, None

    def _stage(self, batch: Mapping[str, Any], stage: int, centre: torch.Tensor, half: torch.Tensor,
               text: torch.Tensor, pad: torch.Tensor, memory, **kw) -> dict[str, torch.Tensor]:
        views = self._render(batch, centre, half)
        mem, mem_pad = memory
        return self.net(views, text, pad, batch["proprio"].float(), stage, extra_tokens=mem, extra_pad=mem_pad,
                        token_hook=self._hook(batch), **kw)

    # -------------------------------------------------------------- training

    def forward(self, batch: Mapping[str, Any]) -> dict[str, torch.Tensor]:
        """Both stages with ground-truth point features (teacher forcing); returns logits and targets."""
        cfg = self.config
        b = batch["points"].shape[0]
        text, pad = (t.to(batch["points"].device) for t in text_tokens(batch, cfg.max_text_tokens, cfg.text))
        memory = self._memory(batch, training=True)
        target = batch["target_pos"].float()
        bins = batch["target_rot_bins"].long()
        c0, h0 = scene_cube(cfg, b, batch["points"].device)
        out0 = self._stage(batch, 0, c0, h0, text, pad, memory, point_uv=self._uv(target, c0, h0), rot_teacher=bins)
        # drawn on the CPU generator (its state is in the checkpoint), then moved
        noise = ((torch.rand(b, 3) * 2.0 - 1.0) * cfg.stage2_noise).to(target.device)
        c1, h1 = target + noise, h0 / cfg.zoom
        out1 = self._stage(batch, 1, c1, h1, text, pad, memory, point_uv=self._uv(target, c1, h1), rot_teacher=bins)
        self._after_forward(batch, out1)
        return {"heatmap0": out0["heatmap"], "target0": gaussian_targets(self.views, target, c0, h0),
                "heatmap1": out1["heatmap"], "target1": gaussian_targets(self.views, target, c1, h1),
                "rot_logits": out1["rot"], "grip_logits": out1["grip"], "coll_logits": out1["coll"]}

    def _after_forward(self, batch: Mapping[str, Any], out: Mapping[str, torch.Tensor]) -> None:
        """Hook after a training forward (BridgeVLA++ stores memory features)."""

    def compute_loss(self, batch: Mapping[str, Any], out: Mapping[str, torch.Tensor]):
        """Soft CE of both stages' heatmaps + rotation (3 axes) + gripper + collision CE."""
        h0 = soft_cross_entropy(out["heatmap0"], out["target0"])
        h1 = soft_cross_entropy(out["heatmap1"], out["target1"])
        rot = sum(F.cross_entropy(out["rot_logits"][:, i], batch["target_rot_bins"][:, i].long()) for i in range(3))
        grip = F.cross_entropy(out["grip_logits"], batch["target_grip"].long())
        coll = F.cross_entropy(out["coll_logits"], batch["target_coll"].long())
        loss = h0 + h1 + rot + grip + coll
        parts = {"heat0": h0, "heat1": h1, "rot": rot, "grip": grip, "coll": coll}
        return loss, {k: float(v.detach()) for k, v in parts.items()}

    # -------------------------------------------------------------- inference

    @torch.no_grad()
    def predict(self, batch: Mapping[str, Any]) -> dict[str, torch.Tensor]:
        """Coarse-to-fine: stage-1 point -> zoomed stage 2 -> final point, rotation, gripper, collision."""
        cfg = self.config
        b = batch["points"].shape[0]
        text, pad = (t.to(batch["points"].device) for t in text_tokens(batch, cfg.max_text_tokens, cfg.text))
        memory = self._memory(batch, training=False)
        c0, h0 = scene_cube(cfg, b, batch["points"].device)
        out0 = self._stage(batch, 0, c0, h0, text, pad, memory,
                           point_uv=torch.zeros(b, len(self.views.names), 2, device=c0.device))
        p0 = recover_point(self.views, heatmap_probs(out0["heatmap"]), c0, h0)
        c1, h1 = p0, h0 / cfg.zoom
        found: dict[str, torch.Tensor] = {}

        def point_fn(heat: torch.Tensor) -> torch.Tensor:
            found["p"] = recover_point(self.views, heatmap_probs(heat), c1, h1)
            return self._uv(found["p"], c1, h1)

        out1 = self._stage(batch, 1, c1, h1, text, pad, memory, point_fn=point_fn)
        self._after_predict(batch, out1)
        return {"position": found["p"], "rot_bins": out1["rot_bins"],
                "gripper_open": out1["grip"].argmax(-1) == 1, "ignore_collisions": out1["coll"].argmax(-1) == 1,
                "stage1_position": p0}

    def _after_predict(self, batch: Mapping[str, Any], out: Mapping[str, torch.Tensor]) -> None:
        """Hook after inference (BridgeVLA++ appends to its episode memory)."""

    # -------------------------------------------------------------- heatmap pretraining

    def pretrain_loss(self, batch: Mapping[str, Any]) -> torch.Tensor:
        """Heatmap pretraining on object-centre targets (:mod:`.pretrain`).

        ``batch`` holds ``points``/``point_mask``/``proprio`` and either ``instructions`` or
        ``lang``, plus ``object_centres`` (B, M, 3) and ``object_mask`` (B, M). Target: the
        normalised sum of Gaussians at every object's projection, per view; stage 1 over the
        scene cube and stage 2 zoomed on one object (chosen by ``zoom_object`` (B,)).
        """
        cfg = self.config
        b = batch["points"].shape[0]
        text, pad = (t.to(batch["points"].device) for t in text_tokens(batch, cfg.max_text_tokens, cfg.text))
        memory = (None, None)
        centres, omask = batch["object_centres"].float(), batch["object_mask"].bool()
        loss = torch.zeros(())
        c0, h0 = scene_cube(cfg, b, batch["points"].device)
        zoom_at = centres[torch.arange(b), batch["zoom_object"].long()]
        c1, h1 = zoom_at, h0 / cfg.zoom
        for stage, (c, h) in enumerate(((c0, h0), (c1, h1))):
            out = self._stage(batch, stage, c, h, text, pad, memory, point_uv=self._uv(zoom_at, c, h))
            tgt = torch.zeros_like(out["heatmap"])
            for m in range(centres.shape[1]):
                g = gaussian_targets(self.views, centres[:, m], c, h)
                tgt = tgt + g * omask[:, m, None, None, None].float()
            tgt = tgt / tgt.flatten(2).sum(-1).clamp_min(1e-12)[..., None, None]
            loss = loss + soft_cross_entropy(out["heatmap"], tgt)
        return loss

    def describe(self) -> dict[str, Any]:
        """Config summary for manifests."""
        return {"backbone": self.name, "trainable_parameters": self.num_parameters(),
                "frozen_parameters": int(sum(p.numel() for p in self.parameters() if not p.requires_grad)),
                "image_encoder": self.config.image_encoder}


MODEL_CLASS = BridgeVLABackbone

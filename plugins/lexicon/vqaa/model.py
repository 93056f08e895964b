"""The VQAA model: Atomic Action-NSVQ (trajectory encoder, global and detail codebooks, flow-matching
decoder, gripper head) plus the V3A branch (visual encoder with LoRA, visual-change encoder,
independent action-grounding decoder, future prediction).

The model reads only its :class:`~.config.VQAAConfig`. ``forward`` returns every loss term and
the codebook statistics; the training loop supplies the scheduled weights (``lambda_AG``,
``lambda_future``) and whether the visual encoder still trains.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from torch import nn

from . import EE_DIM, GRIPPER_STATE
from .config import VQAAConfig
from .encoder import EncoderOutput, TrajectoryEncoder
from .flow import FlowDecoder, GripperHead, flow_matching_pair
from .losses import flow_matching_losses, future_cosine_loss, masked_bce, separation_loss
from .nsvq import NSVQ


@dataclass
class Codes:
    """The quantized representation of a batch of segments (absent branches are None)."""

    encoder: EncoderOutput
    z_global: torch.Tensor | None  # (B, d_c): z~_g in training, e_k*_g at inference
    z_detail: torch.Tensor | None  # (B, N_d, d_c)
    global_idx: torch.Tensor | None  # (B,)
    detail_idx: torch.Tensor | None  # (B, N_d)
    global_codeword: torch.Tensor | None
    detail_codeword: torch.Tensor | None
    stats: dict[str, torch.Tensor] = field(default_factory=dict)


def _relative_error(u: torch.Tensor, e: torch.Tensor) -> torch.Tensor:
    """Mean ||u - e_k*|| / ||u||: how far features sit from their codewords (a health statistic)."""
    with torch.no_grad():
        return ((u - e).norm(dim=-1) / u.norm(dim=-1).clamp_min(1e-8)).mean()


class VQAA(nn.Module):
    """Vector-Quantized Atomic Action model (paper Sec. 4.3)."""

    def __init__(self, config: VQAAConfig):
        super().__init__()
        self.config = cfg = config
        d, dc = cfg.hidden_dim, cfg.code_dim
        self.encoder = TrajectoryEncoder(cfg)
        self.global_vq = NSVQ(cfg.global_codebook_size, dc, cfg.nsvq_eps) if cfg.use_global_codebook else None
        self.detail_vq = NSVQ(cfg.detail_codebook_size, dc, cfg.nsvq_eps) if cfg.use_detail_codebook else None
        cond_dim = dc if cfg.use_global_codebook else None
        mem_dim = dc if cfg.use_detail_codebook else None
        common = dict(ffn_mult=cfg.ffn_mult, rope_base=cfg.rope_base, dropout=cfg.dropout)
        # the global code (with the flow time) modulates the decoder; detail codes enter by cross-attention
        self.decoder = FlowDecoder(d, cfg.num_heads, cfg.decoder_layers, cond_dim=cond_dim, memory_dim=mem_dim, **common)
        self.gripper_head = GripperHead(d, cfg.num_heads, cfg.gripper_layers, cond_dim=cond_dim, memory_dim=mem_dim,
                                        **common)
        self.visual = None
        if cfg.use_v3a:
            from .v3a import FuturePredictor, VisualChangeEncoder, build_visual_encoder

            self.visual = build_visual_encoder(cfg)
            dv, P = self.visual.feature_dim, self.visual.num_patches
            self.change_encoder = VisualChangeEncoder(dv, P, cfg.visual_dim, cfg.num_heads, cfg.ffn_mult, cfg.dropout)
            # the independent action-grounding decoder sees only the visual-change tokens
            self.ag_decoder = FlowDecoder(d, cfg.num_heads, cfg.decoder_layers, memory_dim=cfg.visual_dim, **common)
            self.ag_gripper_head = GripperHead(d, cfg.num_heads, cfg.gripper_layers, memory_dim=cfg.visual_dim, **common)
            # future prediction is conditioned on the global code: without a global codebook it has no input
            self.future = FuturePredictor(dc, dv, cfg.future_hidden) if cfg.use_global_codebook else None

    # ------------------------------------------------------------------ encoding
    def quantize(self, x: torch.Tensor, mask: torch.Tensor) -> Codes:
        """Encode (B, T, 39) segments and quantize their global and detail features with NSVQ."""
        enc = self.encoder(x, mask)
        out = dict(encoder=enc, z_global=None, z_detail=None, global_idx=None, detail_idx=None,
                   global_codeword=None, detail_codeword=None)
        stats = {}
        if self.global_vq is not None:
            q = self.global_vq(enc.u_global)
            out.update(z_global=q.z, global_idx=q.indices, global_codeword=q.codeword)
            stats["perplexity_global"] = q.perplexity
            stats["quant_error_global"] = _relative_error(enc.u_global, q.codeword)
        if self.detail_vq is not None:
            q = self.detail_vq(enc.u_detail)
            out.update(z_detail=q.z, detail_idx=q.indices, detail_codeword=q.codeword)
            stats["perplexity_detail"] = q.perplexity
            stats["quant_error_detail"] = _relative_error(enc.u_detail, q.codeword)
        return Codes(**out, stats=stats)

    # ------------------------------------------------------------------ losses
    @staticmethod
    def _reconstruction(decoder: FlowDecoder, gripper: GripperHead, x: torch.Tensor, mask: torch.Tensor,
                        cond, memory, memory_mask) -> dict[str, torch.Tensor]:
        """Masked flow-matching losses on position/rotation and masked BCE on the gripper state."""
        target = x[..., :EE_DIM].masked_fill(~mask[..., None], 0.0)
        eps = torch.randn_like(target)
        s = torch.rand(x.shape[0], device=x.device)
        x_s, v_target = flow_matching_pair(target, eps, s)
        v = decoder(x_s, s, mask, cond=cond, memory=memory, memory_mask=memory_mask)
        pos, rot = flow_matching_losses(v, v_target, mask)
        logits = gripper(mask, cond=cond, memory=memory, memory_mask=memory_mask)
        grip = masked_bce(logits, (x[..., GRIPPER_STATE] > 0.5).to(logits.dtype), mask)
        return {"pos": pos, "rot": rot, "grip": grip}

    def visual_features(self, images: torch.Tensor, trainable: bool) -> torch.Tensor:
        """Patch features of a stack of images; without gradients once the visual encoder is frozen."""
        if trainable:
            return self.visual(images)
        with torch.no_grad():
            return self.visual(images)

    def forward(self, batch: dict, lambda_ag: float | None = None, lambda_future: float | None = None,
                train_visual: bool = True) -> dict[str, torch.Tensor]:
        """All loss terms for a batch: L_pos, L_rot, L_grip, L_sep, L_AA, L_AG, L_future and L_VQAA.

        ``lambda_ag``/``lambda_future`` default to the config's values; a term whose weight is 0
        is not computed (reported as 0).
        """
        cfg = self.config
        x, mask = batch["x"], batch["mask"].bool()
        lambda_ag = cfg.lambda_ag if lambda_ag is None else lambda_ag
        lambda_future = cfg.lambda_future if lambda_future is None else lambda_future
        codes = self.quantize(x, mask)
        rec = self._reconstruction(self.decoder, self.gripper_head, x, mask, codes.z_global, codes.z_detail, None)
        zero = x.new_zeros(())
        enc = codes.encoder
        l_sep = separation_loss(enc.h_global, enc.h_detail) if enc.h_global is not None and enc.h_detail is not None \
            else zero
        l_aa = rec["pos"] + cfg.lambda_rot * rec["rot"] + cfg.lambda_grip * rec["grip"] + cfg.lambda_sep * l_sep
        out = {"L_pos": rec["pos"], "L_rot": rec["rot"], "L_grip": rec["grip"], "L_sep": l_sep, "L_AA": l_aa,
               "L_AG": zero, "L_future": zero, **codes.stats}
        total = l_aa
        need_future = self.visual is not None and self.future is not None and lambda_future > 0
        need_ag = self.visual is not None and lambda_ag > 0
        if need_future or need_ag:
            if "start_features" in batch and not train_visual:
                # the frozen encoder's features, computed earlier (train.FrozenVisualFeatures)
                f_start, f_end = batch["start_features"], batch["end_features"]
            elif "start_image" not in batch or "end_image" not in batch:
                raise ValueError("V3A needs start_image and end_image in the batch")
            else:
                b = x.shape[0]
                feats = self.visual_features(torch.cat([batch["start_image"], batch["end_image"]]), train_visual)
                f_start, f_end = feats[:b], feats[b:]
            if need_ag:
                f_delta = self.change_encoder(f_start, f_end)
                ag = self._reconstruction(self.ag_decoder, self.ag_gripper_head, x, mask, None, f_delta, None)
                out["L_AG"] = ag["pos"] + cfg.lambda_rot * ag["rot"] + cfg.lambda_grip * ag["grip"]
                total = total + lambda_ag * out["L_AG"]
            if need_future:
                # sg(F_end) is inside the loss; the start-feature and global-code paths stay differentiable
                out["L_future"] = future_cosine_loss(self.future(codes.z_global, f_start), f_end)
                total = total + lambda_future * out["L_future"]
        out["L_VQAA"] = total
        return out

    # ------------------------------------------------------------------ decoding
    @torch.no_grad()
    def decode(self, z_global: torch.Tensor | None, z_detail: torch.Tensor | None, mask: torch.Tensor,
               steps: int | None = None, generator: torch.Generator | None = None) -> dict[str, torch.Tensor]:
        """Reconstruct the end-effector trajectory (B, T, 9) and gripper probabilities (B, T) from codes."""
        steps = steps or self.config.euler_steps
        ee = self.decoder.sample(mask, cond=z_global, memory=z_detail, steps=steps, generator=generator)
        grip = torch.sigmoid(self.gripper_head(mask, cond=z_global, memory=z_detail)).masked_fill(~mask, 0.0)
        return {"ee": ee, "gripper": grip}

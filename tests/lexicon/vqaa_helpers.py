"""Tiny VQAA configurations and batches shared by the VQAA tests."""

from __future__ import annotations

from lexibench_plugins.lexicon.vqaa.config import make_variant
from lexibench_plugins.lexicon.vqaa.synthetic import SyntheticSegments, collate_segments

TINY = dict(hidden_dim=32, group_dim=16, gripper_embed_dim=8, code_dim=16, num_heads=2, encoder_layers=1,
            decoder_layers=1, global_codebook_size=6, detail_codebook_size=12, num_detail_codes=3,
            visual_dim=32, future_hidden=32, ffn_mult=2, batch_size=8, log_every=5, replace_every=10,
            warmup_steps=5, lr=2e-3)


def tiny_config(variant: str = "no-v3a", **overrides):
    return make_variant(variant, **{**TINY, **overrides})


def tiny_batch(n: int = 6, images: bool = False, image_size: int = 32, seed: int = 0, min_len: int = 8,
               max_len: int = 16):
    ds = SyntheticSegments(n=n, num_tasks=3, min_len=min_len, max_len=max_len, image_size=image_size,
                           images=images, seed=seed)
    return collate_segments([ds[i] for i in range(n)])

"""Deployment: the frozen adapter and codebooks, (images, subtask instruction) -> codes."""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
import torch

from lexibench.errors import LexibenchError
from .model import SceneAwareAdapter


# -- deployment ------------------------------------------------------------------------
class CodeRetriever:
    """The frozen adapter + the frozen codebooks: (images, subtask instruction) -> codes.

    Returns ``(global_index, detail_indices, global_code, detail_codes)`` (ints / lists and
    tensors of the codebook vectors; None for a codebook the variant lacks). This is what
    the LexiconVLA wrapper calls when the active subtask changes (CONTINUE reuses its codes).
    """

    def __init__(self, adapter: SceneAwareAdapter, lexicon: Any, image_tokenizer=None, text_tokenizer=None):
        from ..encoders import FrozenImageTokenizer, FrozenTextTokenizer

        self.adapter = adapter.eval()
        self.lexicon = lexicon
        cfg = adapter.config
        self.image_tokenizer = image_tokenizer or FrozenImageTokenizer(grid=int(math.isqrt(cfg.tokens_per_camera)))
        self.text_tokenizer = text_tokenizer or FrozenTextTokenizer(cfg.text_positions)
        self._text_cache: dict[str, tuple[torch.Tensor, torch.Tensor]] = {}

    @torch.no_grad()
    def visual_tokens(self, images: Sequence[dict[str, np.ndarray]]) -> torch.Tensor:
        """(B, cameras, tokens, C) frozen tokens of B observations' camera images (HxWx3 uint8)."""
        cfg = self.adapter.config
        per_cam = []
        for cam in cfg.cameras:
            batch = []
            for imgs in images:
                if cam not in imgs:
                    raise LexibenchError(f"the adapter needs the {cam!r} camera; the observation has {sorted(imgs)}")
                t = torch.as_tensor(np.asarray(imgs[cam]), dtype=torch.float32)
                if t.ndim == 3 and t.shape[-1] == 3:  # HxWx3 uint8 -> 3xHxW in [0, 1]
                    t = t.permute(2, 0, 1) / 255.0
                batch.append(t)
            per_cam.append(self.image_tokenizer(torch.stack(batch)))
        return torch.stack(per_cam, 1)

    @torch.no_grad()
    def indices(self, visual: torch.Tensor, instructions: Sequence[str]):
        """Arg-max code indices (global (B,) or None, detail (B, N_d) or None) of B
        observations' ``visual`` tokens with one subtask instruction each."""
        for text in set(instructions) - set(self._text_cache):
            self._text_cache[text] = self.text_tokenizer([text])
        text = torch.cat([self._text_cache[t][0] for t in instructions])
        valid = torch.cat([self._text_cache[t][1] for t in instructions])
        gl, dl = self.adapter(visual, text, valid)
        return (gl.argmax(-1) if gl is not None else None), (dl.argmax(-1) if dl is not None else None)

    def __call__(self, images: dict[str, np.ndarray], instruction: str):
        g_idx, d_idx = self.indices(self.visual_tokens([images]), [instruction])
        g_code, d_code = self.lexicon.lookup(g_idx, d_idx)
        return (None if g_idx is None else int(g_idx[0]), None if d_idx is None else d_idx[0].tolist(),
                None if g_code is None else g_code[0], None if d_code is None else d_code[0])

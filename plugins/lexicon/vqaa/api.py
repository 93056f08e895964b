"""The frozen lexicon: a trained VQAA encoder and its two codebooks, for the adapter and the policies.

>>> lex = FrozenLexicon.load(CKPT)  # a train codebook output, default <artifacts>/vqaa/default
>>> global_idx, detail_idx, global_code, detail_codes = lex.encode(batch)

Everything runs in eval mode under ``torch.no_grad``: hard nearest codewords (no NSVQ noise).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from .checkpoint import load_checkpoint
from .model import VQAA


class FrozenLexicon:
    """Segment -> (global index, detail indices, code vectors), with the codebooks and decoder frozen."""

    def __init__(self, model: VQAA, meta: dict[str, Any] | None = None):
        self.model = model.eval()
        for p in self.model.parameters():
            p.requires_grad_(False)
        self.meta = meta or {}
        self.config = model.config

    @classmethod
    def load(cls, ckpt: str | Path, map_location: str = "cpu") -> "FrozenLexicon":
        """Load a checkpoint directory written by ``lexibench train codebook`` (LexibenchError if unusable)."""
        model, meta = load_checkpoint(ckpt, map_location=map_location)
        return cls(model, meta)

    @property
    def normalization(self) -> Any:
        """The normalization statistics (or their reference) the encoder's inputs must follow."""
        return self.meta.get("normalization")

    @torch.no_grad()
    def encode(self, batch: dict[str, Any]):
        """Codes of a batch (``x`` (B, T, 39) normalized, ``mask`` (B, T) bool; images not needed).

        Returns ``(global_idx (B,), detail_idx (B, N_d), global_code (B, d_c), detail_codes (B, N_d, d_c))``;
        the entries of a codebook the variant does not have are None.
        """
        x = torch.as_tensor(batch["x"], dtype=torch.float32)
        mask = torch.as_tensor(batch["mask"]).bool() if "mask" in batch else torch.ones(x.shape[:2], dtype=torch.bool)
        codes = self.model.quantize(x, mask)
        return codes.global_idx, codes.detail_idx, codes.global_codeword, codes.detail_codeword

    @torch.no_grad()
    def features(self, batch: dict[str, Any]) -> dict[str, torch.Tensor | None]:
        """Pre-quantization encoder features u_g (B, d_c) and U_d (B, N_d, d_c) (for analyses)."""
        x = torch.as_tensor(batch["x"], dtype=torch.float32)
        mask = torch.as_tensor(batch["mask"]).bool()
        enc = self.model.encoder(x, mask)
        return {"global": enc.u_global, "detail": enc.u_detail}

    def codebooks(self) -> tuple[torch.Tensor | None, torch.Tensor | None]:
        """The global (K_g, d_c) and detail (K_d, d_c) codebooks (None where the variant has none)."""
        g = self.model.global_vq.codebook.detach() if self.model.global_vq is not None else None
        d = self.model.detail_vq.codebook.detach() if self.model.detail_vq is not None else None
        return g, d

    def lookup(self, global_idx: torch.Tensor | None, detail_idx: torch.Tensor | None):
        """Code vectors of indices: (global_code (B, d_c), detail_codes (B, N_d, d_c))."""
        g, d = self.codebooks()
        return (None if global_idx is None or g is None else g[global_idx],
                None if detail_idx is None or d is None else d[detail_idx])

    @torch.no_grad()
    def decode(self, global_code: torch.Tensor | None, detail_codes: torch.Tensor | None, T: int | torch.Tensor,
               steps: int | None = None, seed: int | None = 0) -> dict[str, torch.Tensor]:
        """Reconstruct a trajectory of length ``T`` (int, or (B,) lengths) from code vectors.

        Returns ``ee`` (B, T_max, 9: normalized position + 6-D rotation), ``gripper`` (B, T_max)
        probabilities and ``mask``; flow sampling uses ``steps`` Euler steps (config default 10).
        """
        ref = global_code if global_code is not None else detail_codes
        b = ref.shape[0]
        lengths = torch.full((b,), int(T)) if isinstance(T, int) else torch.as_tensor(T).long()
        mask = torch.arange(int(lengths.max()))[None] < lengths[:, None]
        gen = None if seed is None else torch.Generator().manual_seed(seed)
        out = self.model.decode(global_code, detail_codes, mask, steps=steps, generator=gen)
        return {**out, "mask": mask}

"""Noise Substitution in Vector Quantization (NSVQ; Vali & Baeckstroem, 2022).

Training replaces the quantized vector by the input plus noise scaled to the quantization
error, ``z~ = u + ||u - e_k*|| / (||xi|| + eps) * xi`` with ``xi ~ N(0, I)``: the decoder sees a
perturbation as large as the one quantization will cause, and reconstruction gradients reach
both the encoder (through ``u``) and the selected codeword (through ``||u - e_k*||``) without a
straight-through estimator, a codebook loss or a commitment loss. Inference uses the hard
nearest codeword. Unused codewords are replaced on a schedule by used ones plus tiny noise
(``replace_dead_codes``), as in the reference implementation, or (option) by recent inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn


@dataclass
class NSVQOutput:
    """What one quantization returns: the vector the decoder sees and the hard assignment."""

    z: torch.Tensor  # (..., D): z~ in training, the hard codeword e_k* at inference
    indices: torch.Tensor  # (...,) long: k*
    codeword: torch.Tensor  # (..., D): e_k* (differentiable w.r.t. the codebook)
    perplexity: torch.Tensor  # scalar: exp(entropy of the batch-averaged one-hot assignments)


def perplexity_from_counts(counts: torch.Tensor) -> torch.Tensor:
    """exp(entropy) of the assignment distribution given per-code counts (0 counts contribute 0)."""
    p = counts.float() / counts.sum().clamp_min(1)
    entropy = -(p * torch.log(p.clamp_min(1e-12))).sum()
    return torch.exp(entropy)


class NSVQ(nn.Module):
    """A codebook of ``num_codes`` vectors of size ``dim`` quantized with NSVQ.

    Buffers ``usage`` (assignments per code since the last replacement) and ``batches``
    (training batches since then) drive dead-code replacement and are saved with the weights.
    """

    def __init__(self, num_codes: int, dim: int, eps: float = 1e-12, data_init: bool = True):
        super().__init__()
        self.num_codes = num_codes
        self.dim = dim
        self.eps = eps
        # A small random init; with data_init the first training batch overwrites it with
        # (noisy) encoder outputs so that every codeword starts inside the data's range
        # (a random init far from the data leaves most codes unused until replaced).
        self.codebook = nn.Parameter(torch.randn(num_codes, dim) / math.sqrt(dim))
        self.register_buffer("usage", torch.zeros(num_codes))
        self.register_buffer("batches", torch.zeros((), dtype=torch.long))
        self.register_buffer("initialized", torch.tensor(not data_init))
        #: the last training batch's inputs (detached, not saved): where ``replace_dead_codes``
        #: with ``source="data"`` re-seeds dead codewords
        self.recent: torch.Tensor | None = None

    @torch.no_grad()
    def _data_init(self, flat: torch.Tensor) -> None:
        pick = torch.randint(0, flat.shape[0], (self.num_codes,), device=flat.device)
        spread = flat.std(dim=0, keepdim=True).clamp_min(1e-3)
        self.codebook.data.copy_(flat[pick] + 0.1 * spread * torch.randn_like(self.codebook))
        self.initialized.fill_(True)

    def nearest(self, u: torch.Tensor) -> torch.Tensor:
        """k* = argmin_k ||u - e_k||^2 for every vector in ``u`` (..., D) -> (...,)."""
        flat = u.reshape(-1, self.dim)
        with torch.no_grad():
            e = self.codebook
            d2 = flat.pow(2).sum(1, keepdim=True) - 2 * flat @ e.t() + e.pow(2).sum(1)[None]
            return d2.argmin(dim=1).reshape(u.shape[:-1])

    def forward(self, u: torch.Tensor, noise: torch.Tensor | None = None) -> NSVQOutput:
        """Quantize ``u`` (..., D). In training mode returns z~ and counts usage; else the hard codeword.

        ``noise`` (same shape as ``u``) fixes xi, for tests.
        """
        if self.training and not bool(self.initialized):
            self._data_init(u.detach().reshape(-1, self.dim))
        idx = self.nearest(u)
        codeword = self.codebook[idx]
        counts = torch.bincount(idx.reshape(-1), minlength=self.num_codes)
        if self.training:
            xi = torch.randn_like(u) if noise is None else noise
            err = (u - codeword).norm(dim=-1, keepdim=True)
            z = u + err / (xi.norm(dim=-1, keepdim=True) + self.eps) * xi
            with torch.no_grad():
                self.usage += counts.to(self.usage.dtype)
                self.batches += 1
                self.recent = u.detach().reshape(-1, self.dim)
        else:
            z = codeword
        return NSVQOutput(z=z, indices=idx, codeword=codeword, perplexity=perplexity_from_counts(counts))

    @torch.no_grad()
    def replace_dead_codes(self, threshold: float = 0.01, noise: float = 1e-3, source: str = "used") -> int:
        """Replace codes used fewer than ``threshold`` times per batch since the last call.

        ``source="used"`` (NSVQ's reference rule): each dead code becomes a randomly chosen
        used code plus tiny Gaussian noise, so it lands where the data is and can win
        assignments again. ``source="data"``: dead codes take the last training batch's
        inputs that lie farthest from their nearest codeword (the worst-quantized ones,
        without repeats while there are enough), plus the same noise; a copy of a used code
        shares that code's inputs and often dies again, an input vector claims its own.
        Resets the counters and returns how many codes were replaced.
        """
        if source not in ("used", "data"):
            raise ValueError(f"unknown replacement source {source!r} (used or data)")
        batches = int(self.batches)
        if batches == 0:
            return 0
        dead = (self.usage / batches) < threshold
        used = torch.nonzero(~dead).flatten()
        n_dead = int(dead.sum())
        if n_dead and source == "data" and self.recent is not None and len(self.recent):
            recent = self.recent.to(self.codebook.device)
            err = (recent - self.codebook.data[self.nearest(recent)]).norm(dim=1)
            order = torch.argsort(err, descending=True)
            pick = order[torch.arange(n_dead, device=order.device) % len(order)]
            self.codebook.data[dead] = recent[pick] + noise * torch.randn(n_dead, self.dim,
                                                                          device=self.codebook.device)
        elif n_dead and len(used):
            pick = used[torch.randint(0, len(used), (n_dead,), device=used.device)]
            self.codebook.data[dead] = self.codebook.data[pick] + noise * torch.randn(
                n_dead, self.dim, device=self.codebook.device)
        else:
            n_dead = 0
        self.restart_usage()
        return n_dead

    @torch.no_grad()
    def settle(self, features: torch.Tensor, max_passes: int, noise: float = 1e-3) -> tuple[int, int]:
        """Re-seed every codeword that none of ``features`` (N, D: all the data) selects.

        Each pass counts the hard assignment of every feature; the codewords no feature selects
        take the worst-quantized features (distinct, farthest from their nearest codeword) plus
        ``noise``, so each lands on a feature it now quantizes. A re-seeded codeword can take
        every feature of another code, which the next pass finds. Stops when every code is in
        use or after ``max_passes``; returns (codes re-seeded in all, codes still unused).
        """
        flat = features.reshape(-1, self.dim).to(self.codebook.device)
        reseeded = 0
        for _ in range(max_passes):
            idx = self.nearest(flat)
            dead = torch.bincount(idx, minlength=self.num_codes) == 0
            n_dead = int(dead.sum())
            if n_dead == 0:
                return reseeded, 0
            err = (flat - self.codebook.data[idx]).norm(dim=1)
            pick = torch.argsort(err, descending=True)[:n_dead]
            if len(pick) < n_dead:  # fewer features than dead codes: repeats
                pick = pick[torch.arange(n_dead, device=pick.device) % len(pick)]
            self.codebook.data[dead] = flat[pick] + noise * torch.randn(n_dead, self.dim, device=flat.device)
            reseeded += n_dead
        unused = int((torch.bincount(self.nearest(flat), minlength=self.num_codes) == 0).sum())
        return reseeded, unused

    @torch.no_grad()
    def restart_usage(self) -> None:
        """Zero the usage counters: the next replacement counts only the batches after this."""
        self.usage.zero_()
        self.batches.zero_()

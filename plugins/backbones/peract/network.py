"""The PerAct-style network (pure torch): the voxelizer, the config dataclass and ``PerActNet``.

PerAct (Shridhar et al. 2022) voxelizes the fused RGB-D point cloud into a 100^3 grid over
a 1 m cube (10 channels per voxel), encodes it with a 3D conv stem and 5^3 patches, runs a
Perceiver (2048 latents x 512, 6 layers) over the patch tokens and 77 CLIP language
tokens, decodes a Q-value per voxel (translation = the best voxel, cross-entropy over the
grid) and predicts 72 rotation bins per Euler axis, gripper open and ignore-collisions
from pooled features. Here, at CPU scale (say so wherever numbers are quoted):

- the grid is ``grid`` = 32 voxels per axis over the simulator's workspace box
  (0.70 x 0.90 x 0.605 m: voxels of 2.2 x 2.8 x 1.9 cm, anisotropic; PerAct: 1 cm cubes);
  ``offset_head`` adds a sub-voxel offset regression (PerAct has none; its 1 cm voxels do
  not need it; ``offset_head=False`` restores PerAct's argmax-voxel-centre translation);
- ``trans_sigma`` > 0 replaces PerAct's one-hot voxel target by a Gaussian over the voxels
  (soft cross-entropy, as RVT's heatmaps); the default 0 is PerAct's target (a sigma of one
  voxel gave no measured gain at 3,606 steps: docs/results.md);
- ``rot_readout="local"`` adds the features at the translation voxel to the rotation,
  gripper and collision heads' input (not in PerAct, whose heads read pooled features
  only; "global" restores it);
- 4^3 patches (8^3 = 512 tokens), 128 latents x 128, 4 self-attention layers;
- language tokens are all-MiniLM-L6-v2 token embeddings (PerAct: CLIP's 77 tokens; no CLIP
  weights can be fetched here).

The injector hook (LexiconVLA): ``token_hook`` (the shared ``KeyframeBackbone.inject_tokens``)
FiLMs the inputs the latents cross-attend to with the global code (+ history) and appends
the detail-code and subtask tokens to them. No hook: the base policy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np
import torch
import torch.nn as nn

from ..base import PROPRIO_DIM, BackboneConfig

__all__ = ["PerActConfig", "PerActNet", "voxelize", "VOXEL_CHANNELS"]

#: Channels per voxel: mean point xyz (normalised to the box), mean rgb, occupancy, voxel
#: index coordinates (normalised), as PerAct's 10.
VOXEL_CHANNELS = 10


def voxelize(points: torch.Tensor | np.ndarray, bounds: Sequence[Sequence[float]], grid: int) -> torch.Tensor:
    """(N, 6) world xyz + rgb points -> (10, G, G, G) voxel features over the box ``bounds``.

    Axis order of the grid is (x, y, z): voxel ``[i, j, k]`` covers
    ``lo + ([i, j, k] + [0, 1)) * (hi - lo) / G``. Channels: 0-2 mean xyz of the voxel's
    points normalised to [0, 1] in the box, 3-5 mean rgb, 6 occupancy (1 where any point
    falls), 7-9 the voxel's index coordinates ``i / (G - 1)`` (present in empty voxels
    too, PerAct's positional channels). Points outside the box are dropped; a point on the
    upper face belongs to the last voxel.
    """
    pts = torch.as_tensor(np.asarray(points) if not isinstance(points, torch.Tensor) else points, dtype=torch.float32)
    dev = pts.device
    lo = torch.as_tensor(np.asarray(bounds[0], dtype=np.float32), device=dev)
    hi = torch.as_tensor(np.asarray(bounds[1], dtype=np.float32), device=dev)
    g = int(grid)
    out = torch.zeros(VOXEL_CHANNELS, g, g, g, device=dev)
    axis = torch.linspace(0.0, 1.0, g, device=dev) if g > 1 else torch.zeros(1, device=dev)
    ii, jj, kk = torch.meshgrid(axis, axis, axis, indexing="ij")
    out[7], out[8], out[9] = ii, jj, kk
    if pts.numel() == 0:
        return out
    xyz, rgb = pts[:, :3], pts[:, 3:6]
    inside = torch.all((xyz >= lo) & (xyz <= hi), dim=1)
    xyz, rgb = xyz[inside], rgb[inside]
    if xyz.shape[0] == 0:
        return out
    unit = (xyz - lo) / (hi - lo)
    idx = torch.clamp((unit * g).long(), 0, g - 1)
    flat = (idx[:, 0] * g + idx[:, 1]) * g + idx[:, 2]
    count = torch.zeros(g ** 3, device=dev).index_add_(0, flat, torch.ones(flat.shape[0], device=dev))
    feats = torch.cat([unit, rgb], 1)
    sums = torch.zeros(g ** 3, 6, device=dev).index_add_(0, flat, feats)
    occ = count > 0
    means = torch.where(occ[:, None], sums / count.clamp(min=1)[:, None], torch.zeros((), device=dev))
    out[:6] = means.t().reshape(6, g, g, g)
    out[6] = occ.float().reshape(g, g, g)
    return out


def voxel_centres(bounds: Sequence[Sequence[float]], grid: int) -> np.ndarray:
    """(G, G, G, 3) world coordinates of the voxel centres (same axis order as :func:`voxelize`)."""
    lo, hi = np.asarray(bounds[0], np.float64), np.asarray(bounds[1], np.float64)
    c = (np.arange(grid) + 0.5) / grid
    ii, jj, kk = np.meshgrid(c, c, c, indexing="ij")
    return lo + np.stack([ii, jj, kk], -1) * (hi - lo)


@dataclass
class PerActConfig(BackboneConfig):
    """Hyper-parameters of the PerAct-style backbone (CPU scale; PerAct's values in comments).

    The voxel grid covers ``voxel_bounds`` (the simulator's workspace box by default), not
    the shared ``scene_centre``/``scene_half`` cube: the box wastes no voxels below the table.
    """

    voxel_bounds: tuple[tuple[float, float, float], tuple[float, float, float]] = (
        (-0.35, -0.45, -0.005), (0.35, 0.45, 0.6))
    grid: int = 32                 # voxels per axis (PerAct: 100)
    stem_channels: int = 8         # 3D conv stem width (PerAct: 64; 16 costs 1.5x the CPU per step)
    patch: int = 4                 # 3D patch side (PerAct: 5)
    dim: int = 128                 # token / latent width (PerAct: 512)
    num_latents: int = 128         # Perceiver latents (PerAct: 2048)
    latent_layers: int = 4         # self-attention layers over the latents (PerAct: 6)
    heads: int = 4
    max_text_tokens: int = 24      # (PerAct: 77)
    text: str = "tokens"            # "tokens": MiniLM token embeddings; "sentence": the pooled vector
    proprio_dim: int = PROPRIO_DIM
    offset_head: bool = True       # sub-voxel offset (not in PerAct; see module docstring)
    trans_sigma: float = 0.0       # translation target: 0 = PerAct's one-hot; > 0: a Gaussian of this std (voxels)
    rot_readout: str = "global"     # rotation/gripper/collision features: "global" = PerAct's max-pooled
    #                                 latents + voxels; "local" adds the features at the translation voxel

    def __post_init__(self) -> None:
        # checkpoints store the box as nested lists; keep one canonical (hashable) form
        lo, hi = self.voxel_bounds
        self.voxel_bounds = (tuple(float(x) for x in lo), tuple(float(x) for x in hi))
        if not self.trans_sigma >= 0:
            raise ValueError(f"trans_sigma must be >= 0 voxels (0: one-hot), got {self.trans_sigma}")
        if self.rot_readout not in ("global", "local"):
            raise ValueError(f"rot_readout must be 'global' or 'local', got {self.rot_readout!r}")


class _CrossAttn(nn.Module):
    def __init__(self, dim: int, heads: int) -> None:
        super().__init__()
        self.nq, self.nkv = nn.LayerNorm(dim), nn.LayerNorm(dim)
        self.attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        self.n2 = nn.LayerNorm(dim)
        self.mlp = nn.Sequential(nn.Linear(dim, 4 * dim), nn.GELU(), nn.Linear(4 * dim, dim))

    def forward(self, q: torch.Tensor, kv: torch.Tensor, pad: Optional[torch.Tensor] = None) -> torch.Tensor:
        k = self.nkv(kv)
        q = q + self.attn(self.nq(q), k, k, key_padding_mask=pad, need_weights=False)[0]
        return q + self.mlp(self.n2(q))


class PerActNet(nn.Module):
    """Voxel grid + language tokens -> voxel Q-values, rotation, gripper, collision."""

    def __init__(self, cfg: PerActConfig) -> None:
        super().__init__()
        if cfg.grid % cfg.patch:
            raise ValueError("peract: grid must be a multiple of patch")
        self.cfg = cfg
        d, c, p = cfg.dim, cfg.stem_channels, cfg.patch
        g = cfg.grid // p
        self.stem = nn.Sequential(nn.Conv3d(VOXEL_CHANNELS, c, 3, padding=1), nn.GELU())
        self.patchify = nn.Conv3d(c, d, p, stride=p)
        self.patch_pos = nn.Parameter(torch.zeros(1, g ** 3, d))
        nn.init.normal_(self.patch_pos, std=0.02)
        self.txt_proj = nn.Linear(cfg.text_dim, d)
        self.prop_proj = nn.Linear(cfg.proprio_dim, d)
        self.type_embed = nn.Parameter(torch.zeros(3, d))  # voxel patches, text, proprio
        nn.init.normal_(self.type_embed, std=0.02)
        self.latents = nn.Parameter(torch.randn(cfg.num_latents, d) * 0.02)
        self.encode = _CrossAttn(d, cfg.heads)
        layer = nn.TransformerEncoderLayer(d, cfg.heads, 4 * d, dropout=0.0, activation="gelu",
                                           batch_first=True, norm_first=True)
        self.latent_stack = nn.TransformerEncoder(layer, cfg.latent_layers, enable_nested_tensor=False)
        self.decode = _CrossAttn(d, cfg.heads)
        self.unpatch = nn.ConvTranspose3d(d, c, p, stride=p)
        self.q_head = nn.Conv3d(2 * c, 4 if cfg.offset_head else 1, 1)
        feat = d + 2 * c
        if cfg.rot_readout == "local":
            feat *= 2  # + the decoded patch token and the voxel features at the translation voxel
        self.feat_mlp = nn.Sequential(nn.Linear(feat, 2 * d), nn.GELU(), nn.Linear(2 * d, 2 * d), nn.GELU())
        self.rot = nn.Linear(2 * d, 3 * cfg.num_rotation_bins)
        self.grip = nn.Linear(2 * d, 2)
        self.coll = nn.Linear(2 * d, 2)

    def forward(self, voxels: torch.Tensor, text: torch.Tensor, text_pad: torch.Tensor, proprio: torch.Tensor,
                token_hook: Optional[Callable[[torch.Tensor], tuple[torch.Tensor, int]]] = None,
                point_index: Optional[torch.Tensor] = None) -> dict[str, torch.Tensor]:
        """``voxels`` (B, 10, G, G, G) from :func:`voxelize`; ``text`` (B, L, text_dim) with
        ``text_pad`` (B, L) True at padding; ``proprio`` (B, proprio_dim).
        ``token_hook(tokens) -> (tokens, n_extra)`` is the code injector's entry
        (``KeyframeBackbone.inject_tokens``): it FiLMs the input sequence the latents read
        and appends ``n_extra`` tokens to it; None computes the base policy.
        ``point_index`` (B,) flat voxel indices where ``rot_readout="local"`` reads its
        features (the target voxel when training, as RVT-2 and BridgeVLA do); None: the
        best voxel of ``q``.

        Returns ``q`` (B, G^3) voxel logits (flattened in (x, y, z) order), ``offset``
        (B, 3, G^3) sub-voxel offsets in voxel units in [-0.5, 0.5] (zeros without the
        offset head), ``rot`` (B, 3, bins), ``grip`` (B, 2), ``coll`` (B, 2).
        """
        cfg = self.cfg
        b = voxels.shape[0]
        # channels-last 3D: the same convolution; measured 1.8x faster for the stem, 1.2x per training step
        s = self.stem(voxels.contiguous(memory_format=torch.channels_last_3d))
        pt = self.patchify(s)                                   # (B, d, g, g, g)
        g = pt.shape[-1]
        tok = pt.flatten(2).transpose(1, 2) + self.patch_pos + self.type_embed[0]
        txt = self.txt_proj(text) + self.type_embed[1]
        prop = (self.prop_proj(proprio) + self.type_embed[2])[:, None]
        inputs = [tok, txt, prop]
        dev = tok.device
        pads = [torch.zeros(b, tok.shape[1], dtype=torch.bool, device=dev), text_pad.bool(),
                torch.zeros(b, 1, dtype=torch.bool, device=dev)]
        kv, pad = torch.cat(inputs, 1), torch.cat(pads, 1)
        if token_hook is not None:
            kv, n_extra = token_hook(kv)
            if n_extra:
                pad = torch.cat([pad, torch.zeros(b, n_extra, dtype=torch.bool, device=dev)], 1)
        lat = self.encode(self.latents[None].expand(b, -1, -1), kv, pad)
        lat = self.latent_stack(lat)
        dec = self.decode(tok, lat)                             # patch tokens read the latents back
        up = self.unpatch(dec.transpose(1, 2).reshape(b, cfg.dim, g, g, g))
        vox = torch.cat([up, s], 1)
        head = self.q_head(vox).flatten(2)                      # (B, 1|4, G^3)
        q = head[:, 0]
        offset = (torch.sigmoid(head[:, 1:4]) - 0.5) if cfg.offset_head else torch.zeros(b, 3, q.shape[1], device=dev)
        feats = [lat.max(1).values, vox.flatten(2).max(2).values]
        if cfg.rot_readout == "local":
            idx = q.argmax(-1) if point_index is None else point_index
            gg, p = cfg.grid, cfg.patch
            i, j, k = idx // (gg * gg), idx // gg % gg, idx % gg
            patch = ((i // p) * g + j // p) * g + k // p
            rows = torch.arange(b, device=dev)
            feats += [dec[rows, patch], vox.flatten(2)[rows, :, idx]]
        h = self.feat_mlp(torch.cat(feats, -1))
        return {"q": q, "offset": offset, "rot": self.rot(h).view(b, 3, cfg.num_rotation_bins),
                "grip": self.grip(h), "coll": self.coll(h), "summary": h}

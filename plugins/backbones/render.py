"""Orthographic virtual views of a point cloud, rendered in PyTorch (RVT's re-rendering).

A view is an orthographic camera on one face of a cube (centre ``c``, half-size ``s``):
``forward`` is its viewing direction, ``up`` the image's up. In camera coordinates a world
point ``p`` is ``(right . (p - c), up . (p - c), forward . (p - c))``; its pixel is

    u = ((right . (p - c)) / s + 1) / 2 * W - 0.5      (column, integer = pixel centre)
    v = ((-up . (p - c)) / s + 1) / 2 * H - 0.5        (row, growing downwards)

and its depth ``forward . (p - c) + s`` (0 at the face nearest the camera, 2s at the far
face). Rendering splats each point into its pixel and keeps the nearest point per pixel
(a z-buffer: for the top view, the highest point), giving per pixel RGB, normalised
depth, occupancy and the point's normalised world coordinates (RVT's extra xyz channels).

RVT renders 220x220 views with PyTorch3D; here the splatting is a plain scatter (no
PyTorch3D), and views are CPU-sized (64x64 by default), see docs/backbones.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import torch

#: (forward, up) of every named face view. RVT uses five (no bottom), RVT-2 three.
VIEW_DIRECTIONS: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "top": ((0.0, 0.0, -1.0), (1.0, 0.0, 0.0)),
    "front": ((-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),  # camera on the +x side (facing the robot)
    "back": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "left": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),  # camera on the +y side
    "right": ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
}
RVT_VIEWS = ("top", "front", "back", "left", "right")
RVT2_VIEWS = ("top", "front", "right")

#: Channels of a rendered view: rgb (3), depth (1), occupancy (1), world xyz (3).
RENDER_CHANNELS = 8


@dataclass(frozen=True)
class ViewSet:
    """A set of orthographic face views: ``rotations`` (V, 3, 3) rows = right, up, forward."""

    names: tuple[str, ...]
    rotations: torch.Tensor
    resolution: int

    @classmethod
    def make(cls, names: Sequence[str], resolution: int) -> "ViewSet":
        """The views ``names`` (keys of :data:`VIEW_DIRECTIONS`) at ``resolution`` pixels."""
        rows = []
        for n in names:
            if n not in VIEW_DIRECTIONS:
                raise ValueError(f"unknown view {n!r}; choose from {sorted(VIEW_DIRECTIONS)}")
            f, u = (torch.tensor(v, dtype=torch.float32) for v in VIEW_DIRECTIONS[n])
            right = torch.linalg.cross(f, u)  # OpenCV-style: x = y_down x z_forward = forward x up
            rows.append(torch.stack([right, u, f]))
        return cls(tuple(names), torch.stack(rows), int(resolution))

    def project(self, xyz: torch.Tensor, centre: torch.Tensor, half: torch.Tensor) -> torch.Tensor:
        """World points (B, N, 3) -> (B, V, N, 3) continuous (u, v, depth) per view.

        ``centre`` is (B, 3) and ``half`` (B,) (each sample its own cube: RVT-2 zooms).
        """
        res = self.resolution
        rel = xyz - centre[:, None, :].to(xyz.device)  # (B, N, 3)
        cam = torch.einsum("vij,bnj->bvni", self.rotations.to(xyz), rel)  # (B, V, N, 3)
        h = half.view(-1, 1, 1)
        u = (cam[..., 0] / h + 1.0) * 0.5 * res - 0.5
        v = (-cam[..., 1] / h + 1.0) * 0.5 * res - 0.5
        d = cam[..., 2] + h
        return torch.stack([u, v, d], dim=-1)

    def unproject(self, uvd: torch.Tensor, centre: torch.Tensor, half: torch.Tensor) -> torch.Tensor:
        """Inverse of :meth:`project`: (B, V, N, 3) (u, v, depth) -> (B, V, N, 3) world points."""
        res = self.resolution
        h = half.view(-1, 1, 1)
        x = ((uvd[..., 0] + 0.5) / res * 2.0 - 1.0) * h
        y = -((uvd[..., 1] + 0.5) / res * 2.0 - 1.0) * h
        z = uvd[..., 2] - h
        cam = torch.stack([x, y, z], dim=-1)
        return torch.einsum("vji,bvnj->bvni", self.rotations.to(uvd), cam) + centre[:, None, None, :]


def render_views(views: ViewSet, points: torch.Tensor, mask: torch.Tensor, centre: torch.Tensor,
                 half: torch.Tensor) -> torch.Tensor:
    """Z-buffer splatting of clouds into the views: (B, V, 8, H, W).

    ``points`` (B, N, 6) world xyz + rgb in [0, 1]; ``mask`` (B, N) marks real points
    (padding is ignored). Points outside a sample's cube are dropped. Channels: rgb,
    depth / (2 s) (1 = empty), occupancy, world xyz normalised to the cube ([-1, 1]).
    """
    b, n, _ = points.shape
    v_count, res = len(views.names), views.resolution
    xyz, rgb = points[..., :3], points[..., 3:6]
    uvd = views.project(xyz, centre, half)  # (B, V, N, 3)
    col = torch.round(uvd[..., 0]).long()
    row = torch.round(uvd[..., 1]).long()
    depth = uvd[..., 2] / (2.0 * half.view(-1, 1, 1))
    inside = ((xyz - centre[:, None]).abs() <= half.view(-1, 1, 1)).all(-1) & mask  # (B, N)
    valid = inside[:, None, :] & (col >= 0) & (col < res) & (row >= 0) & (row < res)
    dev = points.device
    flat = (torch.arange(b * v_count, device=dev).view(b, v_count, 1) * (res * res) + row.clamp(0, res - 1) * res
            + col.clamp(0, res - 1))
    flat = torch.where(valid, flat, torch.full_like(flat, b * v_count * res * res))  # dump bucket
    total = b * v_count * res * res + 1
    # nearest point per pixel: max of -depth; ties keep any one of the tied points
    zbuf = torch.full((total,), -float("inf"), dtype=points.dtype, device=dev)
    zbuf.scatter_reduce_(0, flat.reshape(-1), (-depth).reshape(-1), reduce="amax", include_self=True)
    winner = valid & ((-depth) >= zbuf[flat])
    wb, wv, wn = winner.nonzero(as_tuple=True)  # gather only the winning points' features
    norm_xyz = (xyz[wb, wn] - centre[wb]) / half[wb, None]
    vals = torch.cat([rgb[wb, wn], depth[wb, wv, wn, None], torch.ones_like(norm_xyz[:, :1]), norm_xyz], dim=1)
    img = torch.zeros((total, RENDER_CHANNELS), dtype=points.dtype, device=dev)
    img[:, 3] = 1.0  # empty pixels read as "far"
    img[flat[wb, wv, wn]] = vals
    img = img[:-1].view(b, v_count, res, res, RENDER_CHANNELS)
    return img.permute(0, 1, 4, 2, 3).contiguous()

"""The orthographic virtual-view renderer and the heatmap heads (targets, 3D recovery)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lexibench_plugins.backbones.heads import gaussian_targets, heatmap_probs, recover_point, soft_cross_entropy
from lexibench_plugins.backbones.render import RVT_VIEWS, ViewSet, render_views


def _cube(b=1):
    return torch.tensor([[0.0, 0.0, 0.3]]).expand(b, 3), torch.full((b,), 0.45)


def test_known_projection_top_and_front():
    views = ViewSet.make(("top", "front"), 64)
    centre, half = _cube()
    p = torch.tensor([[[0.1, -0.2, 0.4]]])
    uvd = views.project(p, centre, half)[0, :, 0]
    # top view: image up = +x, right = forward x up = (0,0,-1) x (1,0,0) = (0,-1,0)
    s = 0.45
    u_top = ((0.2) / s + 1) / 2 * 64 - 0.5
    v_top = ((-0.1) / s + 1) / 2 * 64 - 0.5
    assert uvd[0, 0].item() == pytest.approx(u_top, abs=1e-4)
    assert uvd[0, 1].item() == pytest.approx(v_top, abs=1e-4)
    assert uvd[0, 2].item() == pytest.approx(-(0.4 - 0.3) + s, abs=1e-5)  # depth from the top face
    # front view (camera on +x looking at -x): right = (-1,0,0) x (0,0,1) = (0,1,0), up = +z
    u_front = ((-0.2) / s + 1) / 2 * 64 - 0.5
    v_front = ((-(0.4 - 0.3)) / s + 1) / 2 * 64 - 0.5
    assert uvd[1, 0].item() == pytest.approx(u_front, abs=1e-4)
    assert uvd[1, 1].item() == pytest.approx(v_front, abs=1e-4)
    assert uvd[1, 2].item() == pytest.approx(-0.1 + s, abs=1e-5)


def test_unproject_inverts_project():
    views = ViewSet.make(RVT_VIEWS, 32)
    centre, half = _cube(2)
    p = torch.rand(2, 20, 3) * 0.6 - 0.3 + torch.tensor([0.0, 0.0, 0.3])
    back = views.unproject(views.project(p, centre, half), centre, half)
    assert torch.allclose(back, p[:, None].expand_as(back), atol=1e-5)


def test_render_zbuffer_keeps_the_nearest_point():
    views = ViewSet.make(("top", "front"), 16)
    centre, half = _cube()
    # two points on the same vertical line: the top view must show the higher (red) one,
    # the front view sees both in different rows
    pts = torch.tensor([[[0.0, 0.0, 0.5, 1.0, 0.0, 0.0], [0.0, 0.0, 0.1, 0.0, 0.0, 1.0],
                         [0.0, 0.0, 0.0, 0.0, 1.0, 0.0]]])
    mask = torch.tensor([[True, True, False]])  # the green point is padding
    img = render_views(views, pts, mask, centre, half)
    assert img.shape == (1, 2, 8, 16, 16)
    top = img[0, 0]
    occ = top[4]
    assert int(occ.sum()) == 1
    r, c = (occ > 0).nonzero()[0].tolist()
    uv = views.project(pts[:, :1, :3], centre, half)[0, 0, 0]
    assert (c, r) == (round(uv[0].item()), round(uv[1].item()))
    assert top[:3, r, c].tolist() == [1.0, 0.0, 0.0]
    assert top[3, r, c].item() == pytest.approx((0.45 - 0.2) / 0.9, abs=1e-5)
    assert top[5:, r, c].tolist() == pytest.approx([0.0, 0.0, 0.2 / 0.45], abs=1e-5)
    assert top[3].max().item() == 1.0 and top[1].sum().item() == 0.0  # empty pixels: far, and no green
    assert int(img[0, 1, 4].sum()) == 2


def test_points_outside_the_cube_are_dropped():
    views = ViewSet.make(("top",), 8)
    centre, half = _cube()
    pts = torch.tensor([[[0.0, 0.0, 0.9, 1.0, 1.0, 1.0]]])
    img = render_views(views, pts, torch.ones(1, 1, dtype=torch.bool), centre, half)
    assert img[0, 0, 4].sum().item() == 0.0


def test_gaussian_target_peaks_at_the_projection():
    views = ViewSet.make(RVT_VIEWS, 32)
    centre, half = _cube()
    t = torch.tensor([[0.05, 0.1, 0.2]])
    g = gaussian_targets(views, t, centre, half)
    assert torch.allclose(g.sum(dim=(-1, -2)), torch.ones(1, 5))
    uv = views.project(t[:, None], centre, half)[0, :, 0]
    for v in range(5):
        r, c = divmod(int(g[0, v].argmax()), 32)
        assert abs(c - uv[v, 0].item()) <= 0.5 + 1e-4 and abs(r - uv[v, 1].item()) <= 0.5 + 1e-4
    # the soft cross-entropy of the target's own log is its entropy, and it is minimal there
    ce_self = soft_cross_entropy(torch.log(g + 1e-12), g)
    ce_other = soft_cross_entropy(torch.log(gaussian_targets(views, t + 0.05, centre, half) + 1e-12), g)
    assert ce_self < ce_other


@pytest.mark.parametrize("res", [32, 64])
def test_3d_recovery_of_a_synthetic_point(res):
    views = ViewSet.make(RVT_VIEWS, res)
    centre, half = _cube(3)
    rng = np.random.default_rng(0)
    t = torch.tensor(rng.uniform([-0.3, -0.3, 0.05], [0.3, 0.3, 0.5], (3, 3)), dtype=torch.float32)
    probs = heatmap_probs(torch.log(gaussian_targets(views, t, centre, half) + 1e-12))
    got = recover_point(views, probs, centre, half)
    # well within one pixel (0.9 m / res) of the truth in every axis
    assert (got - t).abs().max().item() < 0.5 * 0.9 / res

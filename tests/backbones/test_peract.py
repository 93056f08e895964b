"""PerAct-style backbone: the voxelizer on hand-placed points, voxel targets, a tiny
forward/backward, the injector no-op and a checkpoint round trip."""

from __future__ import annotations

import numpy as np
import pytest
import torch

BOX = ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))


def _tiny(**kw):
    from lexibench_plugins.backbones.peract import PerActConfig

    base = dict(grid=8, stem_channels=4, patch=4, dim=32, num_latents=8, latent_layers=1, heads=2,
                max_text_tokens=8, num_points=256, voxel_bounds=((-0.4, -0.4, 0.0), (0.4, 0.4, 0.4)))
    base.update(kw)
    return PerActConfig(**base)


def _model(cfg, injector=None, seed=0):
    from lexibench_plugins.backbones.peract import PerActBackbone

    torch.manual_seed(seed)
    return PerActBackbone(cfg, injector)


def _batch(synthetic, lang_table, cfg, idx=(0, 1, 2, 3), augment=False):
    from lexibench_plugins.backbones.samples import make_batch

    return make_batch(synthetic, np.asarray(idx), cfg, lang_table, np.random.default_rng(1) if augment else None)


def test_voxelizer_hand_placed_points():
    from lexibench_plugins.backbones.peract.network import VOXEL_CHANNELS, voxelize

    pts = np.array([
        [0.10, 0.10, 0.10, 1.0, 0.0, 0.0],   # voxel (0, 0, 0), red
        [0.20, 0.05, 0.15, 0.0, 0.0, 1.0],   # same voxel, blue: colours and positions average
        [0.90, 0.60, 0.30, 0.0, 1.0, 0.0],   # voxel (3, 2, 1), green
        [1.00, 1.00, 1.00, 0.5, 0.5, 0.5],   # on the upper face: the last voxel
        [1.20, 0.50, 0.50, 1.0, 1.0, 1.0],   # outside the box: dropped
        [0.50, -0.01, 0.50, 1.0, 1.0, 1.0],  # outside the box: dropped
    ], dtype=np.float32)
    v = voxelize(pts, BOX, 4)
    assert v.shape == (VOXEL_CHANNELS, 4, 4, 4)
    occ = v[6]
    assert int(occ.sum()) == 3
    assert occ[0, 0, 0] == 1 and occ[3, 2, 1] == 1 and occ[3, 3, 3] == 1
    assert torch.allclose(v[3:6, 0, 0, 0], torch.tensor([0.5, 0.0, 0.5]))
    assert torch.allclose(v[0:3, 0, 0, 0], torch.tensor([0.15, 0.075, 0.125]))
    assert torch.allclose(v[0:3, 3, 2, 1], torch.tensor([0.9, 0.6, 0.3]))
    assert torch.allclose(v[3:6, 3, 2, 1], torch.tensor([0.0, 1.0, 0.0]))
    # empty voxels hold zeros in the point channels but keep their index coordinates
    assert torch.all(v[:7, 1, 1, 1] == 0)
    assert torch.allclose(v[7:10, 1, 2, 3], torch.tensor([1 / 3, 2 / 3, 1.0]))


def test_voxelizer_anisotropic_box_and_empty_cloud():
    from lexibench_plugins.backbones.peract.network import voxelize

    box = ((-1.0, 0.0, 0.0), (1.0, 0.5, 0.25))
    v = voxelize(np.array([[0.1, 0.3, 0.2, 1, 1, 1]], np.float32), box, 4)
    # x: (0.1 + 1) / 2 * 4 = 2.2 -> 2; y: 0.3 / 0.5 * 4 = 2.4 -> 2; z: 0.2 / 0.25 * 4 = 3.2 -> 3
    assert v[6, 2, 2, 3] == 1 and int(v[6].sum()) == 1
    empty = voxelize(np.zeros((0, 6), np.float32), box, 4)
    assert int(empty[6].sum()) == 0 and float(empty[9].max()) == 1.0


def test_voxel_targets_round_trip_to_the_point():
    from lexibench_plugins.backbones.peract import target_voxels
    from lexibench_plugins.backbones.peract.network import voxel_centres

    box = ((-0.35, -0.45, -0.005), (0.35, 0.45, 0.6))
    g = 16
    pos = torch.tensor([[0.0, 0.0, 0.1], [0.3, -0.44, 0.59], [-0.2, 0.1, 0.0]])
    flat, off = target_voxels(pos, box, g)
    centres = torch.from_numpy(voxel_centres(box, g).reshape(-1, 3)).float()
    size = (torch.tensor(box[1]) - torch.tensor(box[0])) / g
    assert torch.allclose(centres[flat] + off * size, pos, atol=1e-5)
    assert torch.all(off.abs() <= 0.5)
    # a point outside the box lands in the nearest border voxel
    flat_out, _ = target_voxels(torch.tensor([[0.0, 0.0, 2.0]]), box, g)
    assert int(flat_out) % g == g - 1


def test_gaussian_voxel_targets_peak_at_the_point_and_sum_to_one():
    from lexibench_plugins.backbones.peract import gaussian_voxel_targets, target_voxels

    box = ((-0.35, -0.45, -0.005), (0.35, 0.45, 0.6))
    g = 16
    # (points off the voxel faces: on a face the two voxels tie)
    pos = torch.tensor([[0.01, 0.02, 0.1], [0.3, -0.44, 0.59], [0.01, 0.02, 2.0]])
    soft = gaussian_voxel_targets(pos, box, g, sigma=1.0)
    assert soft.shape == (3, g ** 3)
    assert torch.allclose(soft.sum(-1), torch.ones(3), atol=1e-5)
    flat, _ = target_voxels(pos, box, g)
    assert torch.equal(soft.argmax(-1), flat)  # the mode is the one-hot target's voxel
    # the mass falls off with the distance: the voxel two steps away along x holds less
    # than the neighbour one step away, and both less than the target voxel
    grid = soft[0].view(g, g, g)
    i, j, k = int(flat[0]) // (g * g), int(flat[0]) // g % g, int(flat[0]) % g
    assert grid[i, j, k] > grid[i + 1, j, k] > grid[i + 2, j, k] > 0
    # a narrow Gaussian is (almost) the one-hot target
    assert float(gaussian_voxel_targets(pos[:1], box, g, sigma=0.05)[0, flat[0]]) > 0.999


def test_trans_sigma_zero_is_perActs_one_hot_loss_and_negative_is_refused(synthetic, lang_table):
    import torch.nn.functional as F

    from lexibench_plugins.backbones.peract import target_voxels

    cfg = _tiny(trans_sigma=0.0)
    m = _model(cfg)
    b = _batch(synthetic, lang_table, cfg)
    out = m(b)
    _, parts = m.compute_loss(b, out)
    flat, _ = target_voxels(b["target_pos"], cfg.voxel_bounds, cfg.grid)
    assert parts["trans"] == pytest.approx(float(F.cross_entropy(out["q"], flat)), rel=1e-6)
    with pytest.raises(ValueError, match="trans_sigma"):
        _tiny(trans_sigma=-1.0)


def test_tiny_forward_backward_and_predict(synthetic, lang_table):
    cfg = _tiny()
    m = _model(cfg)
    b = _batch(synthetic, lang_table, cfg, augment=True)
    out = m(b)
    assert out["q"].shape == (4, 8 ** 3) and out["rot_logits"].shape == (4, 3, 72)
    loss, parts = m.compute_loss(b, out)
    assert torch.isfinite(loss) and set(parts) == {"trans", "offset", "rot", "grip", "coll"}
    loss.backward()
    assert m.net.stem[0].weight.grad is not None and float(m.net.latents.grad.abs().sum()) > 0
    m.eval()
    pred = m.predict(_batch(synthetic, lang_table, cfg))
    assert pred["position"].shape == (4, 3) and pred["rot_bins"].dtype == torch.long
    lo, hi = torch.tensor(cfg.voxel_bounds[0]), torch.tensor(cfg.voxel_bounds[1])
    assert torch.all(pred["position"] >= lo - 1e-6) and torch.all(pred["position"] <= hi + 1e-6)


@pytest.mark.parametrize("sigma", [0.0, 1.0])
def test_training_finds_the_blob(synthetic, lang_table, sigma):
    """A few dozen steps on one fixed batch: the best voxel moves to the target's voxel
    (one-hot target), or next to it (the Gaussian target of one voxel, still broad then)."""
    from lexibench_plugins.backbones.peract import target_voxels

    cfg = _tiny(trans_sigma=sigma)
    m = _model(cfg)
    opt = torch.optim.AdamW(m.parameters(), lr=3e-3)
    b = _batch(synthetic, lang_table, cfg, idx=range(4))
    for _ in range(60):
        loss, _ = m.compute_loss(b, m(b))
        opt.zero_grad()
        loss.backward()
        opt.step()
    m.eval()
    with torch.no_grad():
        best = m(b)["q"].argmax(-1)
    flat, _ = target_voxels(b["target_pos"], cfg.voxel_bounds, cfg.grid)
    if sigma == 0:
        assert int((best == flat).sum()) >= 3
    else:
        g = cfg.grid
        ijk = lambda f: torch.stack([f // (g * g), f // g % g, f % g], -1)  # noqa: E731
        assert int((ijk(best) - ijk(flat)).abs().max()) <= 1


def test_injector_off_is_the_base_policy(synthetic, lang_table):
    from lexibench_plugins.backbones.injector import InjectorConfig

    cfg = _tiny()
    b = _batch(synthetic, lang_table, cfg)
    codes = {"subtask_lang": torch.randn(4, 384), "global_code": torch.randn(4, 16),
             "detail_codes": torch.randn(4, 2, 16)}
    base = _model(cfg).eval()
    off = _model(cfg, InjectorConfig(code_dim=16, num_detail=2, enabled=False)).eval()
    on = _model(cfg, InjectorConfig(code_dim=16, num_detail=2)).eval()
    with torch.no_grad():
        ref = base(b)
        assert all(torch.equal(ref[k], off({**b, **codes})[k]) for k in ref)
        assert all(torch.equal(ref[k], on(b)[k]) for k in ref)  # no codes in the batch
        assert all(torch.equal(ref[k], on({**b, **codes})[k]) for k in ref)  # codes, at initialisation
        on.injector.cross_gate.fill_(0.5)
        assert not torch.equal(ref["q"], on({**b, **codes})["q"])


def test_checkpoint_round_trip(tmp_path, synthetic, lang_table):
    from lexibench.errors import LexibenchError
    from lexibench_plugins.backbones.training import load_checkpoint, save_checkpoint

    cfg = _tiny()
    m = _model(cfg).eval()
    b = _batch(synthetic, lang_table, cfg)
    ref = m.predict(b)
    save_checkpoint(tmp_path, m, None, {"backbone": "peract", "config": cfg.to_dict(), "injector": None, "train": {}})
    loaded, _ = load_checkpoint(tmp_path)
    assert loaded.config == cfg
    pred = loaded.predict(b)
    assert all(torch.equal(pred[k], ref[k]) for k in ref)
    (tmp_path / "model.safetensors").write_bytes(b"not safetensors")
    with pytest.raises(LexibenchError, match="corrupt backbone checkpoint"):
        load_checkpoint(tmp_path)


def test_local_readout_reads_the_translation_voxel(synthetic, lang_table):
    """``rot_readout="local"``: the discrete heads read the voxel they are given (the target
    voxel when training), the best voxel when predicting; "global" ignores the voxel."""
    from lexibench_plugins.backbones.bridgevla import text_tokens
    from lexibench_plugins.backbones.peract import target_voxels

    cfg = _tiny(rot_readout="local")
    m = _model(cfg).eval()
    b = _batch(synthetic, lang_table, cfg)
    text, pad = text_tokens(b, cfg.max_text_tokens, cfg.text)
    run = lambda cfg_m, point: cfg_m.net(cfg_m._voxels(b), text, pad, b["proprio"].float(), point_index=point)  # noqa: E731
    with torch.no_grad():
        free = run(m, None)
        best = free["q"].argmax(-1)
        assert torch.equal(run(m, best)["rot"], free["rot"])
        assert not torch.equal(run(m, (best + 77) % cfg.grid ** 3)["rot"], free["rot"])
        flat, _ = target_voxels(b["target_pos"], cfg.voxel_bounds, cfg.grid)
        assert torch.equal(m(b)["rot_logits"], run(m, flat)["rot"])          # teacher forcing
        assert torch.equal(m.predict(b)["rot_bins"], free["rot"].argmax(-1))  # the best voxel
        glob = _model(_tiny()).eval()
        assert torch.equal(run(glob, None)["rot"], run(glob, (best + 77) % cfg.grid ** 3)["rot"])
    with pytest.raises(ValueError, match="rot_readout"):
        _tiny(rot_readout="centre")

"""RVT-2: coarse-to-fine zoom and autoregressive rotation."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lexibench_plugins.backbones.rvt2 import RVT2, RVT2Config
from lexibench_plugins.backbones.samples import make_batch
from lexibench_plugins.backbones.training import TrainOptions, load_checkpoint, train


@pytest.fixture
def tiny_rvt2_config():
    return RVT2Config(resolution=16, patch=4, fine_resolution=16, fine_patch=4, d_model=32, heads=2, view_layers=1,
                      cross_layers=1, feat_channels=8, head_hidden=32, bin_embed=8, num_points=256)


def test_rotation_is_autoregressive(tiny_rvt2_config):
    torch.manual_seed(0)
    m = RVT2(tiny_rvt2_config).eval()
    h = torch.randn(2, tiny_rvt2_config.head_hidden)
    a = torch.tensor([[3, 10, 20], [3, 10, 20]])
    b = torch.tensor([[40, 10, 20], [3, 50, 20]])
    la, lb = m._rotation(h, a), m._rotation(h, b)
    assert torch.equal(la[:, 0], lb[:, 0])  # x depends on no other axis
    assert not torch.allclose(la[0, 1], lb[0, 1])  # y | x
    assert torch.allclose(la[1, 1], lb[1, 1])  # same x -> same y logits
    assert not torch.allclose(la[1, 2], lb[1, 2])  # z | x, y
    greedy = m._rotation(h, None)
    forced = m._rotation(h, greedy.argmax(-1))
    assert torch.allclose(greedy, forced)  # greedy decoding = teacher forcing on its own choices


def test_stage_two_zooms_on_the_stage_one_point(tiny_rvt2_config, synthetic, lang_table):
    torch.manual_seed(0)
    m = RVT2(tiny_rvt2_config).eval()
    batch = make_batch(synthetic, np.arange(3), tiny_rvt2_config, lang_table)
    inputs = {k: v for k, v in batch.items() if not k.startswith("target_")}
    out = m(inputs)
    assert torch.allclose(out["half2"], out["half"] / tiny_rvt2_config.zoom)
    assert (out["point"] - out["centre2"]).abs().max() <= out["half2"].max() + 1e-6  # final point inside the zoom cube
    m.train()
    out_t = m(batch)  # training: zoom cube around the true point (plus bounded noise)
    assert (out_t["centre2"] - batch["target_pos"]).abs().max() <= tiny_rvt2_config.train_noise + 1e-6


def test_rvt2_trains_and_round_trips(tmp_path, tiny_rvt2_config, synthetic, lang_table):
    meta = train("rvt2", synthetic, tiny_rvt2_config, tmp_path / "c", TrainOptions(steps=3, batch_size=4, save_every=0),
                 lang=lang_table, progress=False, log=lambda s: None)
    assert meta["train"]["finished"] and set(meta["train"]["last_metrics"]) == {"coarse", "fine", "rot", "grip", "coll"}
    m1, _ = load_checkpoint(tmp_path / "c")
    m2, _ = load_checkpoint(tmp_path / "c")
    batch = make_batch(synthetic, np.arange(2), tiny_rvt2_config, lang_table)
    p1, p2 = m1.predict(batch), m2.predict(batch)
    assert all(torch.equal(p1[k], p2[k]) for k in p1)

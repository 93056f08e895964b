"""Small backbone configs and synthetic samples shared by the backbone tests."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(autouse=True)
def _one_thread():
    import torch

    torch.set_num_threads(1)


@pytest.fixture
def tiny_rvt_config():
    from lexibench_plugins.backbones.rvt import RVTConfig

    return RVTConfig(resolution=16, patch=4, d_model=32, heads=2, view_layers=1, cross_layers=1, feat_channels=8, head_hidden=32, num_points=256)


@pytest.fixture
def synthetic():
    from lexibench_plugins.backbones.samples import synthetic_samples

    return synthetic_samples(8, 256, seed=0)


@pytest.fixture
def lang_table():
    return np.random.default_rng(0).normal(size=(1, 384)).astype(np.float32)

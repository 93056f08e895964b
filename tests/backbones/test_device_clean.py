"""The GPU path without a GPU: the training forward and inference of the zoo's backbones run
with the model and batch on PyTorch's ``meta`` device, which refuses any tensor a module
creates on the CPU (the mismatch a CUDA run would hit first)."""

from __future__ import annotations

import numpy as np
import pytest
import torch


@pytest.fixture(autouse=True)
def _meta_nonzero():
    # the renderer gathers the z-buffer's winners with nonzero(), whose size meta cannot know
    import torch.fx.experimental._config as fx_config

    with fx_config.patch(meta_nonzero_assume_all_nonzero=True):
        yield


SMALL = {
    "bridgevla": dict(image_size=16, image_encoder="random", dim=32, depth=1, heads=2, max_text_tokens=8),
    "rvt": dict(resolution=16, patch=4, d_model=32, heads=2, view_layers=1, cross_layers=1, feat_channels=8,
                head_hidden=32),
    "rvt2": dict(resolution=16, patch=4, fine_resolution=16, fine_patch=4, d_model=32, heads=2, view_layers=1,
                 cross_layers=1, feat_channels=8, head_hidden=32, bin_embed=8),
    "peract": dict(grid=8, stem_channels=4, patch=4, dim=32, num_latents=8, latent_layers=1, heads=2,
                   max_text_tokens=8, voxel_bounds=((-0.4, -0.4, 0.0), (0.4, 0.4, 0.4))),
}


@pytest.mark.parametrize("name,injector", [("bridgevla", False), ("bridgevla", True), ("rvt", True), ("rvt2", False),
                                           ("peract", True)])
def test_forward_and_predict_keep_every_tensor_on_the_batchs_device(name, injector, synthetic, lang_table):
    from lexibench_plugins.backbones.injector import InjectorConfig
    from lexibench_plugins.backbones.registry import model_class
    from lexibench_plugins.backbones.samples import Conditioning, history_indices, make_batch
    from lexibench_plugins.backbones.training import _to_device

    cls = model_class(name)
    cfg = cls.config_cls(**SMALL[name], num_points=256)
    inj = InjectorConfig(code_dim=8, num_detail=2) if injector else None
    model = cls(cfg, inj).to("meta")
    cond = None
    if injector:
        rng = np.random.default_rng(0)
        cond = Conditioning(subtask_embeddings=rng.normal(size=(2, 384)).astype(np.float32),
                            global_codes=rng.normal(size=(len(synthetic), 8)).astype(np.float32),
                            detail_codes=rng.normal(size=(len(synthetic), 2, 8)).astype(np.float32))
    batch = make_batch(synthetic, np.arange(4), cfg, lang_table, np.random.default_rng(0), cond,
                       history_indices(synthetic, 25) if injector else None)
    batch = _to_device(batch, "meta")
    out = model(batch)
    assert all(v.device.type == "meta" for v in out.values())
    with torch.no_grad():
        pred = model.predict(batch)
    assert all(v.device.type == "meta" for v in pred.values())

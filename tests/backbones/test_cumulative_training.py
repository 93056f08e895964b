"""Cumulative training: one schedule over the planned steps, resumed bit for bit across stints."""

from __future__ import annotations

import json

import pytest
import torch

from lexibench.errors import LexibenchError
from lexibench_plugins.backbones.training import TrainOptions, load_checkpoint, resolve_device, train


def _tiny_bridgevla():
    from lexibench_plugins.backbones.bridgevla.network import BridgeVLAConfig

    return BridgeVLAConfig(image_size=16, image_encoder="random", dim=32, depth=1, heads=2, max_text_tokens=8,
                           num_points=256)


def _weights(path):
    model, meta = load_checkpoint(path)
    return model.state_dict(), meta


def _six_steps_and_three(tmp_path, synthetic, lang_table):
    """6 steps in one go into ``one``; 3 of the same run into ``two``; returns the resume call."""
    cfg = _tiny_bridgevla()
    opts = dict(steps=6, batch_size=4, save_every=0, warmup_steps=2, lr=1e-3)
    quiet = dict(lang=lang_table, progress=False, log=lambda s: None)
    train("bridgevla", synthetic, cfg, tmp_path / "one", TrainOptions(**opts), **quiet)
    train("bridgevla", synthetic, cfg, tmp_path / "two", TrainOptions(**opts), stop_after=3, **quiet)
    return lambda: train("bridgevla", synthetic, cfg, tmp_path / "two", TrainOptions(**opts), resume=True, **quiet)


def test_n_steps_equal_two_resumed_halves_bit_for_bit(tmp_path, synthetic, lang_table):
    # bridgevla draws its stage-2 noise from torch's generator: the checkpoint carries its state
    resume = _six_steps_and_three(tmp_path, synthetic, lang_table)
    torch.manual_seed(12345)  # whatever ran in between must not matter
    torch.rand(7)
    resume()
    a, meta_a = _weights(tmp_path / "one")
    b, meta_b = _weights(tmp_path / "two")
    assert meta_b["train"]["step"] == 6 and meta_b["train"]["finished"]
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_resume_without_the_rng_state_would_differ(tmp_path, synthetic, lang_table):
    # the test above can fail: dropping the saved generator state changes the weights
    from safetensors.torch import load_file, save_file

    from lexibench_plugins.backbones.training import RNG_KEY

    resume = _six_steps_and_three(tmp_path, synthetic, lang_table)
    f = tmp_path / "two" / "optimizer.safetensors"
    tensors = load_file(str(f))
    assert RNG_KEY in tensors
    del tensors[RNG_KEY]
    save_file(tensors, str(f))
    torch.manual_seed(999)
    resume()
    a, _ = _weights(tmp_path / "one")
    b, _ = _weights(tmp_path / "two")
    assert not all(torch.equal(a[k], b[k]) for k in a)


def test_stop_after_minutes_saves_an_unfinished_checkpoint(tmp_path, tiny_rvt_config, synthetic, lang_table):
    meta = train("rvt", synthetic, tiny_rvt_config, tmp_path / "c", TrainOptions(steps=10_000, batch_size=4, save_every=0),
                 lang=lang_table, progress=False, log=lambda s: None, stop_after_minutes=0.0001)
    assert 1 <= meta["train"]["step"] < 10_000 and not meta["train"]["finished"]
    saved = json.loads((tmp_path / "c" / "checkpoint.json").read_text())
    assert saved["train"]["step"] == meta["train"]["step"] and saved["train"]["steps_budget"] == 10_000


def test_device_choice():
    assert resolve_device("cpu") == "cpu"
    assert resolve_device("auto") == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(LexibenchError, match="auto, cpu or cuda"):
        resolve_device("tpu")
    if not torch.cuda.is_available():
        with pytest.raises(LexibenchError, match="no CUDA"):
            resolve_device("cuda")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs CUDA")
def test_cuda_training_step_runs_and_saves_cpu_tensors(tmp_path, synthetic, lang_table):
    meta = train("bridgevla", synthetic, _tiny_bridgevla(), tmp_path / "g",
                 TrainOptions(steps=2, batch_size=4, save_every=0, device="cuda"),
                 lang=lang_table, progress=False, log=lambda s: None)
    assert meta["train"]["step"] == 2
    model, _ = load_checkpoint(tmp_path / "g")
    assert all(p.device.type == "cpu" for p in model.parameters())


def test_init_from_a_base_checkpoint_starts_as_the_base(tmp_path, synthetic, lang_table):
    # the code-conditioned arm fine-tunes from the base: at its step 0 it acts exactly as the base
    import numpy as np

    from lexibench_plugins.backbones.injector import InjectorConfig
    from lexibench_plugins.backbones.samples import Conditioning, history_indices, make_batch
    from lexibench_plugins.backbones.training import build_model, load_base_weights

    cfg = _tiny_bridgevla()
    quiet = dict(lang=lang_table, progress=False, log=lambda s: None)
    train("bridgevla", synthetic, cfg, tmp_path / "base", TrainOptions(steps=3, batch_size=4, save_every=0), **quiet)
    base, _ = load_checkpoint(tmp_path / "base")
    inj = InjectorConfig(code_dim=8, num_detail=2)
    model = build_model("bridgevla", cfg, inj).eval()
    assert load_base_weights(model, tmp_path / "base") == 3
    rng = np.random.default_rng(0)
    cond = Conditioning(subtask_embeddings=rng.normal(size=(2, 384)).astype(np.float32),
                        global_codes=rng.normal(size=(len(synthetic), 8)).astype(np.float32),
                        detail_codes=rng.normal(size=(len(synthetic), 2, 8)).astype(np.float32))
    plain = make_batch(synthetic, np.arange(4), cfg, lang_table)
    coded = make_batch(synthetic, np.arange(4), cfg, lang_table, conditioning=cond,
                       history=history_indices(synthetic, 25))
    ref, out = base.predict(plain), model.predict(coded)
    assert all(torch.equal(ref[k], out[k]) for k in ref)
    # and a fine-tuning run records where it started, also after a resume
    meta = train("bridgevla", synthetic, cfg, tmp_path / "arm", TrainOptions(steps=4, batch_size=4, save_every=0),
                 injector=inj, conditioning=cond, init_from=tmp_path / "base", stop_after=2, **quiet)
    assert meta["train"]["init_from"]["step"] == 3
    meta = train("bridgevla", synthetic, cfg, tmp_path / "arm", TrainOptions(steps=4, batch_size=4, save_every=0),
                 injector=inj, conditioning=cond, resume=True, **quiet)
    assert meta["train"]["step"] == 4 and meta["train"]["init_from"]["checkpoint"] == str(tmp_path / "base")
    other = _tiny_bridgevla()
    other.dim = 64
    with pytest.raises(LexibenchError, match="another bridgevla config"):
        load_base_weights(build_model("bridgevla", other, inj), tmp_path / "base")


def test_bridgevla_pp_starts_from_a_bridgevla_checkpoint(tmp_path, synthetic, lang_table, tiny_rvt_config):
    # BridgeVLA++ extends BridgeVLA: from a BridgeVLA base every shared weight loads, the
    # memory starts fresh and the model acts as the base until a step has trained the memory
    import numpy as np

    from lexibench_plugins.backbones.bridgevla_pp.model import BridgeVLAPPBackbone
    from lexibench_plugins.backbones.samples import make_batch
    from lexibench_plugins.backbones.training import build_model, load_base_weights

    cfg = _tiny_bridgevla()
    quiet = dict(lang=lang_table, progress=False, log=lambda s: None)
    train("bridgevla", synthetic, cfg, tmp_path / "base", TrainOptions(steps=3, batch_size=4, save_every=0), **quiet)
    base, _ = load_checkpoint(tmp_path / "base")
    pp_cfg = BridgeVLAPPBackbone.config_from_base(cfg.to_dict())
    assert pp_cfg.memory_size == 4 and pp_cfg.dim == cfg.dim
    model = build_model("bridgevla_pp", pp_cfg, None).eval()
    assert load_base_weights(model, tmp_path / "base") == 3
    shared = base.state_dict()
    assert all(torch.equal(v, model.state_dict()[k]) for k, v in shared.items())
    batch = make_batch(synthetic, np.arange(4), cfg, lang_table)
    ref, out = base.predict(batch), model.predict(batch)
    assert all(torch.equal(ref[k], out[k]) for k in ref)
    meta = train("bridgevla_pp", synthetic, pp_cfg, tmp_path / "pp", TrainOptions(steps=4, batch_size=4, save_every=0),
                 init_from=tmp_path / "base", **quiet)
    assert meta["train"]["init_from"]["step"] == 3
    trained, _ = load_checkpoint(tmp_path / "pp")
    assert int(trained.memory_steps) > 0  # the memory took part in training
    # the other way round, or from an unrelated backbone, is refused in one line
    with pytest.raises(LexibenchError, match="'bridgevla_pp' backbone, not 'bridgevla'"):
        load_base_weights(build_model("bridgevla", cfg, None), tmp_path / "pp")
    with pytest.raises(LexibenchError, match="'bridgevla' backbone, not 'rvt'"):
        load_base_weights(build_model("rvt", tiny_rvt_config, None), tmp_path / "base")


def test_a_zoo_base_is_named_as_a_zoo_entry(tmp_path, monkeypatch):
    from lexibench_plugins.backbones.training import checkpoint_label

    monkeypatch.setenv("LEXIBENCH_ZOO", str(tmp_path / "zoo"))
    assert checkpoint_label(tmp_path / "zoo" / "bridgevla-seen") == "zoo:bridgevla-seen"
    assert checkpoint_label(tmp_path / "other") == str(tmp_path / "other")

"""The code injector: exactly the base policy when absent or disabled, effective when on."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from lexibench_plugins.backbones.injector import InjectorConfig
from lexibench_plugins.backbones.rvt import RVT
from lexibench_plugins.backbones.samples import Conditioning, history_indices, make_batch


def _codes(n, dim=8, nd=2, seed=0):
    rng = np.random.default_rng(seed)
    return Conditioning(subtask_embeddings=rng.normal(size=(2, 384)).astype(np.float32),
                        global_codes=rng.normal(size=(n, dim)).astype(np.float32),
                        detail_codes=rng.normal(size=(n, nd, dim)).astype(np.float32))


def _models(cfg, enabled=True):
    torch.manual_seed(0)
    base = RVT(cfg)
    torch.manual_seed(0)
    inj = RVT(cfg, InjectorConfig(code_dim=8, num_detail=2, enabled=enabled))
    return base.eval(), inj.eval()


def test_base_parameters_identical_with_and_without_injector(tiny_rvt_config):
    base, inj = _models(tiny_rvt_config)
    sb = base.state_dict()
    si = inj.state_dict()
    assert set(sb) < set(si)
    assert all(torch.equal(sb[k], si[k]) for k in sb)


def test_injector_off_is_bit_for_bit_the_base(tiny_rvt_config, synthetic, lang_table):
    cfg = tiny_rvt_config
    base, inj = _models(cfg)
    cond = _codes(len(synthetic))
    hist = history_indices(synthetic, 25)
    plain = make_batch(synthetic, np.arange(4), cfg, lang_table)
    coded = make_batch(synthetic, np.arange(4), cfg, lang_table, conditioning=cond, history=hist)
    ref = base(plain)
    # 1) injector present, batch without codes
    out = inj(plain)
    # 2) injector present but disabled, batch with codes
    inj.injector.config = dataclasses.replace(inj.injector.config, enabled=False)
    out2 = inj(coded)
    for k in ("heatmap", "rot_logits", "grip_logits", "coll_logits"):
        assert torch.equal(ref[k], out[k]), k
        assert torch.equal(ref[k], out2[k]), k
    p_ref, p2 = base.predict(plain), inj.predict(coded)
    assert all(torch.equal(p_ref[k], p2[k]) for k in p_ref)


def test_injector_on_changes_the_output(tiny_rvt_config, synthetic, lang_table):
    cfg = tiny_rvt_config
    _, inj = _models(cfg)
    cond = _codes(len(synthetic))
    coded = make_batch(synthetic, np.arange(4), cfg, lang_table, conditioning=cond,
                       history=history_indices(synthetic, 25))
    assert coded["code_history_mask"].any()  # later keyframes see earlier codes
    plain = make_batch(synthetic, np.arange(4), cfg, lang_table)
    a = inj(plain)["rot_logits"]
    assert torch.equal(a, inj(coded)["rot_logits"])  # a fresh injector is the identity
    with torch.no_grad():
        inj.injector.cross_gate.fill_(0.5)
    b = inj(coded)["rot_logits"]
    assert not torch.allclose(a, b)  # once the gate opens, the detail/subtask tokens act
    # FiLM from the global code: once its last layer is non-zero, changing only the global code matters
    torch.nn.init.normal_(inj.injector.film[-1].weight, std=0.1)
    coded2 = dict(coded)
    coded2["global_code"] = coded["global_code"] + 1.0
    assert not torch.allclose(inj(coded)["rot_logits"], inj(coded2)["rot_logits"])


def test_history_is_causal(synthetic):
    h = history_indices(synthetic, 25)
    for i in range(len(synthetic)):
        prev = h[i][h[i] >= 0]
        assert np.all(synthetic.demo_id[prev] == synthetic.demo_id[i])
        assert np.all(synthetic.keyframe[prev] < synthetic.keyframe[i])
        assert len(prev) == synthetic.keyframe[i]


def test_training_with_codes_and_a_lexicon_conditioned_policy(tmp_path, tiny_rvt_config, synthetic, lang_table,
                                                             monkeypatch):
    import lexibench_plugins.backbones.language as language
    from lexibench.interfaces import Observation
    from lexibench_plugins.backbones.policy import BackbonePolicy
    from lexibench_plugins.backbones.training import TrainOptions, load_checkpoint, train

    monkeypatch.setattr(language, "encode",
                        lambda texts, cache_file=None: np.repeat(lang_table, len(list(texts)), 0))
    cond = _codes(len(synthetic))
    inj = InjectorConfig(code_dim=8, num_detail=2)
    meta = train("rvt", synthetic, tiny_rvt_config, tmp_path / "c", TrainOptions(steps=2, batch_size=4, save_every=0),
                 injector=inj, conditioning=cond, lang=lang_table, progress=False, log=lambda s: None)
    assert meta["injector"]["code_dim"] == 8
    model, meta = load_checkpoint(tmp_path / "c")
    assert model.injector is not None
    pol = BackbonePolicy(model, meta, check_cameras=False)

    def obs(code):
        return Observation(instruction="x", keyframe_index=0, point_cloud=synthetic.points[0].astype(np.float32),
                           extras={"lexicon": {"subtask_instruction": "grasp the blob", "global_code": code,
                                               "detail_codes": np.zeros((2, 8), np.float32)}})

    a = pol.act(obs(np.zeros(8, np.float32)))
    pol.act(obs(np.ones(8, np.float32)))  # a new subtask: the first code joins the history
    assert len(pol._history[0]) == 1 and np.array_equal(pol._history[0][0], np.zeros(8))
    plain = pol.act(Observation(instruction="x", keyframe_index=0, point_cloud=synthetic.points[0].astype(np.float32)))
    assert a.position.shape == (3,) and plain.position.shape == (3,)


def test_lexicon_codes_come_from_each_keyframe_segment(monkeypatch, tmp_path):
    """The VQAA input of sample (demo, k) is the 39-D featurization of frames phase_starts[k]..keyframe_ends[k]."""
    from types import SimpleNamespace

    import lexibench_plugins.lexicon.vqaa.api as api
    import lexibench_plugins.maniskill.demos as demos_mod
    from lexibench_plugins.lexicon import codes
    from lexibench_plugins.backbones.samples import Conditioning, synthetic_samples
    from lexibench_plugins.lexicon.dataset.normalize import FIELD_METHODS, FIELD_OUT_DIMS

    rng = np.random.default_rng(0)
    dims = {"tcp_position": 3, "tcp_quaternion": 4, "joint_positions": 7, "joint_velocities": 7,
            "joint_torques": 7, "finger_positions": 2, "gripper_contact_forces": 6, "gripper_closed": 1}
    T = 30
    state = {k: rng.normal(size=(T, d)).astype(np.float32) for k, d in dims.items()}
    state["tcp_quaternion"] = np.tile([1.0, 0.0, 0.0, 0.0], (T, 1)).astype(np.float32)
    demo = SimpleNamespace(state=state, keyframe_ends=np.array([9, 19, 29]), phase_starts=np.array([0, 10, 20]))
    stats = {"eps": 1e-6, "fields": {}}
    for name, method in FIELD_METHODS.items():
        n = FIELD_OUT_DIMS[name] if method != "rot6d" else 4
        if method == "quantile":
            stats["fields"][name] = {"method": method, "q01": [-1.0] * n, "q99": [1.0] * n}
        elif method == "zscore":
            stats["fields"][name] = {"method": method, "mean": [0.0] * n, "std": [1.0] * n}
        else:
            stats["fields"][name] = {"method": method}
    seen = []

    class StubLexicon:
        normalization = stats

        @classmethod
        def load(cls, path):
            return cls()

        def encode(self, batch):
            seen.append(batch["mask"].sum(1).tolist())
            x = torch.as_tensor(batch["x"])
            g = x.sum(1)[:, :4]  # a deterministic function of the segment
            return None, None, g, g[:, None, :].repeat(1, 2, 1)

    monkeypatch.setattr(api, "FrozenLexicon", StubLexicon)
    monkeypatch.setattr(demos_mod, "load_demos", lambda f: [demo])
    s = synthetic_samples(3, 16)
    s.demo_id[:] = 0
    s.keyframe[:] = [0, 1, 2]
    s.meta["files"] = ["demo.h5"]
    cond = codes.lexicon_conditioning(s, tmp_path, Conditioning())
    assert seen == [[10, 10, 10]]
    assert cond.global_codes.shape == (3, 4) and cond.detail_codes.shape == (3, 2, 4)
    x1 = codes.segment_inputs(demo, 1, codes._normalizer(StubLexicon()))
    assert x1.shape == (10, 39)
    assert np.allclose(cond.global_codes[1], x1.sum(0)[:4], atol=1e-5)


def test_codes_file_with_either_codebook(tmp_path, synthetic):
    from lexibench.errors import LexibenchError
    from lexibench_plugins.lexicon.codes import load_codes_file
    from lexibench_plugins.backbones.samples import Conditioning

    n = len(synthetic)
    only_detail = tmp_path / "d.npz"
    np.savez(only_detail, detail_codes=np.ones((n, 3, 4)))
    cond = load_codes_file(only_detail, synthetic, Conditioning())
    assert cond.global_codes is None and cond.detail_codes.shape == (n, 3, 4)
    only_global = tmp_path / "g.npz"
    np.savez(only_global, global_codes=np.ones((n, 4)))
    cond = load_codes_file(only_global, synthetic, Conditioning())
    assert cond.detail_codes is None and cond.global_codes.shape == (n, 4)
    for name, arrays, match in (("none.npz", {"other": np.ones(2)}, "neither"),
                                ("rows.npz", {"global_codes": np.ones((n + 1, 4))}, "rows"),
                                ("key.npz", {"global_codes": np.ones((n, 4)), "key": np.array("other")}, "training set")):
        np.savez(tmp_path / name, **arrays)
        with pytest.raises(LexibenchError, match=match):
            load_codes_file(tmp_path / name, synthetic, Conditioning())


@pytest.mark.parametrize("name", ["rvt", "rvt2", "peract", "bridgevla", "bridgevla_pp"])
def test_a_fresh_injector_acts_exactly_as_the_base(name, synthetic, lang_table):
    # gated mode (the default): FiLM and cross-attention gate start at zero, so with codes in
    # the batch the code-conditioned model still predicts bit for bit what its base predicts
    from lexibench_plugins.backbones.registry import model_class

    cls = model_class(name)
    bridge = dict(image_size=16, image_encoder="random", dim=32, depth=1, heads=2, max_text_tokens=8)
    small = {"rvt": dict(resolution=16, patch=4, d_model=32, heads=2, view_layers=1, cross_layers=1,
                         feat_channels=8, head_hidden=32),
             "rvt2": dict(resolution=16, patch=4, fine_resolution=16, fine_patch=4, d_model=32, heads=2,
                          view_layers=1, cross_layers=1, feat_channels=8, head_hidden=32, bin_embed=8),
             "peract": dict(grid=8, stem_channels=4, patch=4, dim=32, num_latents=8, latent_layers=1, heads=2,
                            max_text_tokens=8, voxel_bounds=((-0.4, -0.4, 0.0), (0.4, 0.4, 0.4))),
             "bridgevla": bridge, "bridgevla_pp": bridge}[name]
    cfg = cls.config_cls(**small, num_points=256)
    torch.manual_seed(0)
    base = cls(cfg).eval()
    torch.manual_seed(0)
    coded_model = cls(cfg, InjectorConfig(code_dim=8, num_detail=2)).eval()
    missing = coded_model.load_state_dict(base.state_dict(), strict=False).missing_keys
    assert missing and all(k.startswith("injector.") for k in missing)
    batch = make_batch(synthetic, np.arange(4), cfg, lang_table)
    cond = _codes(len(synthetic))
    coded = make_batch(synthetic, np.arange(4), cfg, lang_table, conditioning=cond,
                       history=history_indices(synthetic, 25))
    assert coded["code_history_mask"].any()
    torch.manual_seed(5)
    ref = base.predict(batch)
    torch.manual_seed(5)
    out = coded_model.predict(coded)
    for k in ref:
        assert torch.equal(ref[k], out[k]), k


def test_append_mode_of_old_checkpoints_is_kept():
    assert InjectorConfig.from_dict({"code_dim": 8}).mode == "append"
    assert InjectorConfig.from_dict({"code_dim": 8, "mode": "gated"}).mode == "gated"
    with pytest.raises(ValueError, match="gated"):
        InjectorConfig(mode="film")


class _NoInjector(RVT):
    """A model that forgets to build the injector."""

    def build_injector(self, d_model):
        pass


class _IgnoresCodes(RVT):
    """A model that builds the injector but never passes its tokens through it."""

    def inject_tokens(self, tokens, batch):
        return tokens, 0


@pytest.mark.parametrize("cls, match", [(_NoInjector, "never calls self.build_injector"),
                                        (_IgnoresCodes, "never calls self.inject_tokens")])
def test_a_model_that_ignores_its_codes_is_refused(cls, match, tiny_rvt_config, synthetic, lang_table, tmp_path,
                                                   monkeypatch):
    from lexibench.errors import LexibenchError
    from lexibench_plugins.backbones import registry, training

    monkeypatch.setattr(registry, "model_class", lambda name: cls)
    options = training.TrainOptions(steps=2, batch_size=2, seed=0)
    with pytest.raises(LexibenchError, match=match):
        training.train("mine", synthetic, tiny_rvt_config, tmp_path / "ckpt", options,
                       injector=InjectorConfig(code_dim=8, num_detail=2), conditioning=_codes(len(synthetic)),
                       lang=lang_table, progress=False, log=lambda _: None)
    # without codes it trains as before
    training.train("mine", synthetic, tiny_rvt_config, tmp_path / "plain", options, lang=lang_table, progress=False,
                   log=lambda _: None)

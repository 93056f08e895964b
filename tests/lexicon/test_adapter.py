"""The scene-aware adapter: attention rules, loss, training on cached encodings, checkpoints, retrieval."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from lexibench.errors import LexibenchError
from lexibench_plugins.lexicon.adapter import (AdapterConfig, AdapterSample, CodeRetriever, SceneAwareAdapter,
                                               adapter_loss, attention_mask, encode_samples, load_adapter,
                                               save_adapter, split_by_group, train_adapter)

SMALL = dict(dim=32, layers=1, heads=2, tokens_per_camera=4, text_positions=6, visual_dim=8, text_dim=5,
             global_codebook_size=4, detail_codebook_size=6, num_detail_codes=3, batch_size=16, epochs=40,
             warmup_epochs=1, dropout=0.0, lr=3e-3)


class FakeImages(torch.nn.Module):
    """Visual tokens = mean colour of each image quadrant, tiled to 8 channels (deterministic)."""

    def forward(self, images):
        q = F.adaptive_avg_pool2d(images, 2).flatten(2).transpose(1, 2)  # (B, 4, 3)
        return torch.cat([q, q, q[..., :2]], -1)


class FakeText(torch.nn.Module):
    """One token per word: a fixed pseudo-random 5-d vector per word; mask marks the words."""

    positions = 6

    def forward(self, texts):
        out = torch.zeros(len(texts), self.positions, 5)
        mask = torch.zeros(len(texts), self.positions, dtype=torch.bool)
        for i, t in enumerate(texts):
            for j, w in enumerate(t.split()[:self.positions]):
                g = torch.Generator().manual_seed(sum(map(ord, w)))
                out[i, j] = torch.randn(5, generator=g)
                mask[i, j] = True
        return out, mask


def test_sequence_is_215_tokens_with_paper_sizes():
    assert AdapterConfig().sequence_length == 215
    assert AdapterConfig.paper().dim == 512 and AdapterConfig.paper().layers == 4 and AdapterConfig.paper().heads == 8


def test_attention_rules():
    cfg = AdapterConfig(**SMALL)
    valid = torch.tensor([[True, True, False, False, False, False]])
    m = attention_mask(cfg, valid)[0]
    n_vis, n_obs = 8, 14
    g = n_obs
    # observations attend to valid observations only, never to the queries
    assert m[0, :n_vis].all() and m[0, n_vis:n_vis + 2].all() and not m[0, n_vis + 2:n_obs].any()
    assert not m[:n_obs, g:].any()
    # the global query: observations and itself, not the detail queries
    assert m[g, :n_vis].all() and m[g, g] and not m[g, g + 1:].any()
    # detail queries: every valid token, including the global query and each other
    assert m[g + 1:, g:].all() and m[g + 1:, :n_vis].all() and not m[g + 1:, n_vis + 2:n_obs].any()


def test_padding_does_not_change_the_outputs():
    """A padded text position is invisible: changing its content leaves the logits alone."""
    torch.manual_seed(0)
    cfg = AdapterConfig(**SMALL)
    model = SceneAwareAdapter(cfg).eval()
    vis = torch.randn(1, 2, 4, 8)
    txt = torch.randn(1, 6, 5)
    valid = torch.tensor([[True, True, True, False, False, False]])
    g1, d1 = model(vis, txt, valid)
    txt2 = txt.clone()
    txt2[0, 4] = 100.0
    g2, d2 = model(vis, txt2, valid)
    assert torch.allclose(g1, g2, atol=1e-5) and torch.allclose(d1, d2, atol=1e-5)


def test_global_query_ignores_detail_queries():
    torch.manual_seed(0)
    cfg = AdapterConfig(**SMALL)
    model = SceneAwareAdapter(cfg).eval()
    args = torch.randn(1, 2, 4, 8), torch.randn(1, 6, 5), torch.ones(1, 6, dtype=torch.bool)
    g1, d1 = model(*args)
    with torch.no_grad():
        model.detail_queries.add_(1.0)
    g2, d2 = model(*args)
    assert torch.allclose(g1, g2, atol=1e-6)
    assert not torch.allclose(d1, d2)


def test_loss_matches_the_formula():
    cfg = AdapterConfig(**SMALL)
    gl, dl = torch.randn(2, 4), torch.randn(2, 3, 6)
    kg, kd = torch.tensor([1, 3]), torch.tensor([[0, 1, 2], [5, 4, 3]])
    eta = 0.05
    def ce(logits, k):
        logp = torch.log_softmax(logits, -1)
        target = torch.full_like(logp, eta / logits.shape[-1])
        target[torch.arange(len(k)), k] += 1 - eta
        return -(target * logp).sum(-1).mean()
    expect = ce(gl, kg) + sum(ce(dl[:, n], kd[:, n]) for n in range(3)) / 3
    assert torch.allclose(adapter_loss(cfg, gl, dl, kg, kd), expect, atol=1e-5)


def _samples(n_episodes=16):
    """Segments whose code indices are a function of the scene colour and the instruction verb."""
    rng = np.random.RandomState(0)
    verbs = ["open", "push", "grasp", "lift"]
    out = []
    for e in range(n_episodes):
        for p, verb in enumerate(verbs):
            colour = (e + p) % 2
            img = np.zeros((3, 16, 16), dtype=np.float32)
            img[colour] = 0.8 + 0.1 * rng.rand()
            out.append(AdapterSample(images={"front": img, "wrist": img[::-1].copy()},
                                     instructions=[f"{verb} the thing", f"now {verb} it"],
                                     global_index=p, detail_indices=[p, (p + colour) % 6, 2 * colour],
                                     group=f"ep{e}", task="toy", label=verb))
    return out


def test_training_learns_the_labels_and_round_trips(tmp_path):
    cfg = AdapterConfig(**SMALL)
    enc = encode_samples(_samples(), cfg, image_tokenizer=FakeImages(), text_tokenizer=FakeText())
    assert enc.visual.shape == (64, 2, 4, 8) and enc.text.shape[1:] == (6, 5)
    model, report = train_adapter(enc, cfg, out_dir=tmp_path / "ada", meta={"lexicon": "toy"})
    assert report["val"]["segments"] > 0
    assert report["val"]["global_top1"] > report["global_top1_majority"] + 0.3
    assert report["val"]["detail_top1"] > report["detail_top1_majority"] + 0.2
    loaded, meta = load_adapter(tmp_path / "ada")
    assert meta["lexicon"] == "toy" and "report" in meta
    v, t, tv = enc.visual[:5].float(), enc.text[:5].float(), enc.text_valid[:5]
    model.eval()
    for a, b in zip(model(v, t, tv), loaded(v, t, tv)):
        assert torch.equal(a, b)


def test_split_keeps_episodes_together_and_is_deterministic():
    groups = [f"e{i // 3}" for i in range(30)]
    tr, va = split_by_group(groups, 0.2, seed=1)
    assert len(va) == 6 and not {groups[i] for i in tr} & {groups[i] for i in va}
    tr2, va2 = split_by_group(groups, 0.2, seed=1)
    assert (va == va2).all()


def test_missing_and_corrupt_checkpoints(tmp_path):
    with pytest.raises(LexibenchError, match="no adapter checkpoint"):
        load_adapter(tmp_path / "none")
    cfg = AdapterConfig(**SMALL)
    save_adapter(tmp_path / "a", SceneAwareAdapter(cfg), {})
    (tmp_path / "a" / "adapter.safetensors").write_bytes(b"garbage")
    with pytest.raises(LexibenchError, match="corrupt adapter checkpoint"):
        load_adapter(tmp_path / "a")


def test_missing_camera_is_one_clear_error():
    cfg = AdapterConfig(**SMALL)
    s = _samples(1)[0]
    del s.images["wrist"]
    with pytest.raises(LexibenchError, match="wrist"):
        encode_samples([s], cfg, image_tokenizer=FakeImages(), text_tokenizer=FakeText())


class FakeLexicon:
    def lookup(self, g, d):
        gb, db = torch.eye(4), torch.eye(6)
        return (None if g is None else gb[g]), (None if d is None else db[d])


def test_retriever_returns_indices_and_codebook_vectors():
    torch.manual_seed(0)
    cfg = AdapterConfig(**SMALL)
    r = CodeRetriever(SceneAwareAdapter(cfg), FakeLexicon(), image_tokenizer=FakeImages(), text_tokenizer=FakeText())
    img = (np.random.RandomState(0).rand(16, 16, 3) * 255).astype(np.uint8)
    g, d, gc, dc = r({"front": img, "wrist": img}, "open the drawer")
    assert isinstance(g, int) and len(d) == 3
    assert torch.equal(gc, torch.eye(4)[g]) and torch.equal(dc, torch.eye(6)[d])
    with pytest.raises(LexibenchError, match="wrist"):
        r({"front": img}, "open the drawer")


def test_real_frozen_encoders_shapes():
    """The offline encoders load and give the paper's token counts (64 per camera, 77 text positions)."""
    from lexibench_plugins.lexicon.encoders import FrozenImageTokenizer, FrozenTextTokenizer

    img = FrozenImageTokenizer()
    out = img(torch.rand(2, 3, 128, 128))
    assert out.shape == (2, 64, AdapterConfig().visual_dim)
    txt = FrozenTextTokenizer()
    tok, mask = txt(["open the top drawer", "push the red button"])
    assert tok.shape == (2, 77, 384) and mask.shape == (2, 77)
    assert mask[0].sum() >= 5 and not mask[:, 20:].any()


def test_batched_retrieval_equals_one_observation_at_a_time():
    """``indices`` over a batch (what policy training retrieves with) gives each observation
    the codes that a single call (what evaluation does) gives it."""
    torch.manual_seed(0)
    cfg = AdapterConfig(**SMALL)
    r = CodeRetriever(SceneAwareAdapter(cfg), FakeLexicon(), image_tokenizer=FakeImages(), text_tokenizer=FakeText())
    rs = np.random.RandomState(1)
    obs = [{"front": (rs.rand(16, 16, 3) * 255).astype(np.uint8), "wrist": (rs.rand(16, 16, 3) * 255).astype(np.uint8)}
           for _ in range(5)]
    texts = ["open the drawer", "grasp the handle", "open the drawer", "push the red button", "lift it"]
    g, d = r.indices(r.visual_tokens(obs), texts)
    for i, (o, t) in enumerate(zip(obs, texts)):
        gi, di, _, _ = r(o, t)
        assert gi == int(g[i]) and di == d[i].tolist()

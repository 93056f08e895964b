"""Policy conditioning as the paper trains it: subtask instructions in the planner's wording
and codes retrieved by the frozen adapter at each subtask boundary (``lexicon.codes``),
drawn per sample in an augmented batch (``samples.make_batch``)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import torch

from lexibench_plugins.lexicon import codes
from lexibench_plugins.backbones.samples import Conditioning, history_indices, make_batch, synthetic_samples
from lexibench_plugins.lexicon.dataset.describe import STYLES
from lexibench_plugins.planners.reference import phrase_plan

PHASES, OBJECTS = ["approach", "grasp", "pull"], ["drawer_handle", "drawer_handle", "drawer"]
INSTRUCTION = "open the top drawer"


def _demo(seed: int):
    rng = np.random.default_rng(seed)
    rgb = (rng.random((3, 8, 8, 3)) * 255).astype(np.uint8)  # one image per keyframe
    return SimpleNamespace(task="open_drawer", phases=PHASES, objects=OBJECTS,
                           observations={"front": {"rgb": rgb}, "wrist": {"rgb": rgb[:, ::-1].copy()}})


@pytest.fixture
def two_demos(monkeypatch):
    """Six samples: two demos of three keyframes, the demo files stubbed."""
    demos = [_demo(0), _demo(1)]
    monkeypatch.setattr(codes, "sample_demos", lambda samples: demos)
    s = synthetic_samples(6, 64)
    s.instructions = [INSTRUCTION]
    s.demo_id[:] = [0, 0, 0, 1, 1, 1]
    s.keyframe[:] = [0, 1, 2, 0, 1, 2]
    return s, demos


def test_planner_wording_is_the_reference_planners_plan_in_every_style(two_demos):
    s, _ = two_demos
    cond = codes.planner_wording(s, Conditioning())
    assert STYLES[0] == "short" and cond.subtask_choice.shape == (6, len(STYLES))
    for j, style in enumerate(STYLES):
        plan = phrase_plan(PHASES, OBJECTS, "open_drawer", INSTRUCTION, style=style)
        assert [cond.subtask_texts[i] for i in cond.subtask_choice[:3, j]] == plan
    assert cond.subtask_embeddings.shape == (len(cond.subtask_texts), 384)
    assert len(set(cond.subtask_texts)) == len(cond.subtask_texts)


class StubRetriever:
    """Global index = the image's first pixel (red) mod 4 + 4 x (the text is the short style's);
    detail indices = word count, so a test can tell which image and which text were used."""

    calls: list = []

    def __init__(self, model, lexicon):
        self.short = None

    def visual_tokens(self, images):
        return torch.tensor([float(im["front"][0, 0, 0]) for im in images])

    def indices(self, visual, texts):
        StubRetriever.calls.append(list(texts))
        g = torch.tensor([int(v) % 4 + 4 * (t in self.short) for v, t in zip(visual.tolist(), texts)])
        d = torch.tensor([[len(t.split()) % 6] * 3 for t in texts])
        return g, d


def test_codes_are_retrieved_from_the_subtask_boundary_observation_and_its_instruction(two_demos, monkeypatch, tmp_path):
    import lexibench_plugins.lexicon.adapter as adapter_mod
    import lexibench_plugins.lexicon.vqaa.api as api

    s, demos = two_demos
    cfg = SimpleNamespace(use_global=True, use_detail=True, num_detail_codes=3, cameras=("front", "wrist"))
    monkeypatch.setattr(adapter_mod, "load_adapter", lambda path: (SimpleNamespace(config=cfg), {"lexicon": "lex"}))
    book_g, book_d = torch.arange(8 * 2, dtype=torch.float32).reshape(8, 2), torch.arange(12.0).reshape(6, 2)
    monkeypatch.setattr(api.FrozenLexicon, "load", classmethod(lambda cls, p: SimpleNamespace(
        codebooks=lambda: (book_g, book_d))))
    cond = codes.planner_wording(s, Conditioning())
    short = {cond.subtask_texts[i] for i in cond.subtask_choice[:, 0]}

    class Stub(StubRetriever):
        def __init__(self, model, lexicon):
            self.short = short

    monkeypatch.setattr(adapter_mod, "CodeRetriever", Stub)
    (tmp_path / "adapter").mkdir()
    cond = codes.retrieved_conditioning(s, tmp_path / "adapter", cond)
    for row in range(6):
        pixel = int(demos[s.demo_id[row]].observations["front"]["rgb"][s.keyframe[row], 0, 0, 0])
        for j in range(len(STYLES)):
            text = cond.subtask_texts[cond.subtask_choice[row, j]]
            assert cond.global_index[row, j] == pixel % 4 + 4 * (text in short), (row, j)
            assert list(cond.detail_index[row, j]) == [len(text.split()) % 6] * 3
    # column 0 (the planner's default style) materialized for the injector's shape and provenance
    assert np.array_equal(cond.global_codes, book_g.numpy()[cond.global_index[:, 0]])
    assert np.array_equal(cond.detail_codes, book_d.numpy()[cond.detail_index[:, 0]])

    # with a cache, a second retrieval of the same samples, weights and texts reads the file
    cache = tmp_path / "cache"
    first = codes.retrieved_conditioning(s, tmp_path / "adapter", codes.planner_wording(s, Conditioning()),
                                         cache_dir=cache)
    StubRetriever.calls.clear()
    again = codes.retrieved_conditioning(s, tmp_path / "adapter", codes.planner_wording(s, Conditioning()),
                                         cache_dir=cache)
    assert StubRetriever.calls == [] and len(list(cache.glob("retrieved-*.npz"))) == 1
    for a, b in ((first.global_index, again.global_index), (first.detail_index, again.detail_index),
                 (cond.global_index, again.global_index), (first.detail_codes, again.detail_codes)):
        assert np.array_equal(a, b)
    # other adapter weights are another key; a damaged cache file is retrieved again
    (tmp_path / "adapter" / "adapter.safetensors").write_bytes(b"other weights")
    codes.retrieved_conditioning(s, tmp_path / "adapter", codes.planner_wording(s, Conditioning()), cache_dir=cache)
    assert StubRetriever.calls and len(list(cache.glob("retrieved-*.npz"))) == 2
    for f in cache.glob("retrieved-*.npz"):
        f.write_bytes(b"\x00broken")
    StubRetriever.calls.clear()
    repaired = codes.retrieved_conditioning(s, tmp_path / "adapter", codes.planner_wording(s, Conditioning()),
                                            cache_dir=cache)
    assert StubRetriever.calls and np.array_equal(repaired.global_index, cond.global_index)


def _alternatives(s):
    """Two styles per sample with distinguishable embeddings and codes."""
    k, n = 2, len(s)
    emb = np.zeros((n * k, 384), np.float32)
    emb[np.arange(n * k), np.arange(n * k)] = 1.0
    return Conditioning(subtask_embeddings=emb, subtask_choice=np.arange(n * k).reshape(n, k),
                        global_index=np.arange(n * k).reshape(n, k), global_codebook=np.eye(n * k, dtype=np.float32),
                        detail_index=np.arange(n * k).reshape(n, k, 1).repeat(2, -1),
                        detail_codebook=np.eye(n * k, dtype=np.float32),
                        global_codes=np.eye(n * k, dtype=np.float32)[0::k],
                        detail_codes=np.eye(n * k, dtype=np.float32)[0::k, None].repeat(2, 1))


def test_batches_draw_one_style_per_sample_and_keep_history_in_that_style(tiny_rvt_config, lang_table):
    s = synthetic_samples(12, 64)
    cond = _alternatives(s)
    hist = history_indices(s, 25)
    idx = np.arange(12)
    plain = make_batch(s, idx, tiny_rvt_config, lang_table, None, cond, hist)
    assert plain["subtask_lang"].argmax(1).tolist() == (idx * 2).tolist()  # no augmentation: style 0
    b = make_batch(s, idx, tiny_rvt_config, lang_table, np.random.default_rng(3), cond, hist)
    col = b["subtask_lang"].argmax(1).numpy() - idx * 2
    assert set(col) == {0, 1}
    assert np.array_equal(b["global_code"].argmax(1).numpy(), idx * 2 + col)
    assert np.array_equal(b["detail_codes"][:, 0].argmax(1).numpy(), idx * 2 + col)
    for i in idx:
        prev = hist[i][hist[i] >= 0]
        got = b["code_history"][i][b["code_history_mask"][i]].argmax(1).numpy()
        assert np.array_equal(got, prev * 2 + col[i])
    # the augmentation of a batch does not depend on the conditioning
    unconditioned = make_batch(s, idx, tiny_rvt_config, lang_table, np.random.default_rng(3))
    assert torch.equal(unconditioned["points"], b["points"])
